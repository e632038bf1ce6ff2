//! The whole small study: `ftfof run --quick --force` of the release binary on a fresh
//! temporary folder (sample 200 trajectories, acquire them on the virtual platform, train the
//! DILATE and MSE pairs, optimise, compare, export).
//!
//! `cargo bench -p ftfof-cli --bench run_quick`
//!
//! The same measurement without criterion, e.g. with hyperfine:
//! `hyperfine -w 1 -r 5 'target/release/ftfof run --quick --force --quiet --out /tmp/ftfof-quick'`

use criterion::{Criterion, criterion_group, criterion_main};
use std::process::Command;

fn run_quick(c: &mut Criterion) {
    let exe = env!("CARGO_BIN_EXE_ftfof");
    let dir = tempfile::tempdir().expect("temporary folder");
    let out = dir.path().join("run");
    let mut g = c.benchmark_group("ftfof_run");
    g.sample_size(10);
    g.bench_function("quick", |b| {
        b.iter(|| {
            let status = Command::new(exe)
                .args(["run", "--quick", "--force", "--quiet", "--out"])
                .arg(&out)
                .stdout(std::process::Stdio::null())
                .status()
                .expect("run ftfof");
            assert!(status.success(), "ftfof run --quick failed");
        })
    });
    g.finish();
}

criterion_group!(benches, run_quick);
criterion_main!(benches);
