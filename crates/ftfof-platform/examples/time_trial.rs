//! Times one 1-s trajectory through the virtual platform (for profiling: `perf record`).
use ftfof_platform::reference::{PAPER_OPTIMUM_M3F_MM, paper_optimum};
use ftfof_platform::{PlatformParams, simulate};

fn main() {
    let p = ftfof_profile::builtin("mst-m3f").unwrap();
    let params = PlatformParams::from_profile(&p, "painted").unwrap();
    let opt = paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap();
    let n = 3000;
    let t0 = std::time::Instant::now();
    let mut acc = 0.0;
    for seed in 0..n {
        acc += simulate(&opt, &params, seed)
            .unwrap()
            .diagnostics
            .max_fd_true_n;
    }
    let dt = t0.elapsed().as_secs_f64() / n as f64;
    println!("{:.1} µs per trial (checksum {acc:.3})", dt * 1e6);
}
