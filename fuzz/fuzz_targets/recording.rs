//! One trial folder from outside (`meta.json`, `traj.csv`, `force.csv`, optional `imu.csv`),
//! read and validated by `ftfof_platform::import::read_recording`, then derived onto a
//! 100-step grid as `ftfof import` does. The input is the files separated by `\0` bytes in that
//! order; the fuzz target writes them into one temporary folder, reused between inputs.
#![no_main]

use ftfof_platform::import::{derive, read_recording};
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

const FILES: [&str; 4] = ["meta.json", "traj.csv", "force.csv", "imu.csv"];

fn dir() -> &'static std::path::Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| tempfile::tempdir().expect("temporary folder"))
        .path()
}

fuzz_target!(|data: &[u8]| {
    let d = dir();
    let mut parts = data.splitn(4, |&b| b == 0);
    for name in FILES {
        let path = d.join(name);
        match parts.next() {
            Some(bytes) => std::fs::write(&path, bytes).expect("write"),
            None => {
                let _ = std::fs::remove_file(&path);
            }
        }
    }
    if let Ok(rec) = read_recording(d) {
        let _ = derive(&rec, 100, 3.0);
    }
});
