//! Decode + sample cost per trajectory (target: well under 5 µs on one core at n = 100).

use criterion::{Criterion, criterion_group, criterion_main};
use ftfof_core::{FootCurve, Samples};
use ftfof_profile::{Evaluator, builtin};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    for name in ["mst-m3f", "mst-q"] {
        let p = builtin(name).unwrap();
        let us: Vec<[f64; 12]> = (0..64)
            .map(|k| std::array::from_fn(|i| ((k * 12 + i) as f64 * 0.618_033_988_7).fract()))
            .collect();
        let mut env = Vec::new();
        let mut samples = Samples::default();
        let mut k = 0;
        c.bench_function(&format!("{name}/decode+sample n=100"), |b| {
            b.iter(|| {
                k = (k + 1) % us.len();
                let dv = p
                    .policy
                    .decode_with(black_box(&us[k]), &mut env, None)
                    .unwrap();
                let tr = p.trajectory(&dv).unwrap();
                tr.sample_into(100, &mut samples).unwrap();
                black_box(&samples);
            })
        });
        c.bench_function(&format!("{name}/decode only"), |b| {
            b.iter(|| {
                k = (k + 1) % us.len();
                black_box(
                    p.policy
                        .decode_with(black_box(&us[k]), &mut env, None)
                        .unwrap(),
                );
            })
        });
        let dv = p.policy.decode(&us[0]).unwrap();
        let tr = p.trajectory(&dv).unwrap();
        c.bench_function(&format!("{name}/sample only n=100"), |b| {
            b.iter(|| {
                black_box(&tr).sample_into(100, &mut samples).unwrap();
                black_box(&samples);
            })
        });
        let mut ev = Evaluator::default();
        c.bench_function(&format!("{name}/decode+sample+constraints n=100"), |b| {
            b.iter(|| {
                k = (k + 1) % us.len();
                black_box(ev.evaluate(&p, black_box(&us[k])).unwrap());
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
