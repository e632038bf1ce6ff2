//! Speed of the virtual platform: one 1-s trajectory at 1 kHz (target < 1 ms on one core) and
//! a 1000-trajectory data set built on 2 threads (simulation + CSV/JSON + SHA-256 + atomic
//! writes).

use criterion::{Criterion, criterion_group, criterion_main};
use ftfof_platform::reference::{PAPER_OPTIMUM_M3F_MM, paper_optimum};
use ftfof_platform::{
    BuildOptions, PlatformParams, RobotInfo, TrajectoryType, TrialSpec, build_dataset, simulate,
};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let p = ftfof_profile::builtin("mst-m3f").unwrap();
    let params = PlatformParams::from_profile(&p, "painted").unwrap();
    let opt = paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap();
    c.bench_function("simulate 1 s trajectory at 1 kHz (painted)", |b| {
        let mut seed = 0;
        b.iter(|| {
            seed += 1;
            black_box(simulate(&opt, &params, seed).unwrap())
        })
    });

    let set = ftfof_profile::sample_climbable(&p, 1000, 1, 2_000_000).unwrap();
    let specs: Vec<TrialSpec> = set
        .trajectories
        .iter()
        .map(|t| {
            TrialSpec::bezier(
                format!("sample-{:05}", t.id),
                p.trajectory(&t.decision).unwrap(),
                Some(t.decision),
                TrajectoryType::RandomBezier,
            )
        })
        .collect();
    let robot = RobotInfo::from_profile(&p);
    let mut g = c.benchmark_group("data set");
    g.sample_size(10);
    g.bench_function("build 1000 trajectories on 2 threads", |b| {
        b.iter(|| {
            let d = tempfile::tempdir().unwrap();
            black_box(
                build_dataset(
                    d.path(),
                    &specs,
                    &params,
                    &robot,
                    BuildOptions {
                        master_seed: 7,
                        threads: 2,
                    },
                    &|_, _| {},
                )
                .unwrap(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
