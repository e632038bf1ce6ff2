//! Records the git revision the binary is built from (for run manifests), when git and a
//! repository are available; otherwise the manifest says `null`.

fn main() {
    let rev = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=FTFOF_GIT_REVISION={rev}");
    // Rebuild when HEAD moves (the file exists only in a checkout).
    for p in ["../../.git/HEAD", "../../.git/refs/heads"] {
        if std::path::Path::new(p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
}
