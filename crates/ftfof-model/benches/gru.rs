//! Criterion benchmarks of the hot paths: batched GRU forward, DILATE value + gradient, and one
//! training epoch.
//!
//! The default run is a subset: forward at H = 64, n = 100 for batches 1, 32, 200, 1000 (one and
//! two threads for batch 200), H = 32 / 128 and n = 200 at batch 200, DILATE per sample at
//! n = 50 / 100 / 200, one MSE training step (batch 32, H = 64, n = 100), and one DILATE training epoch (850 trajectories, n = 100, H = 64, batch 32,
//! 2 threads). Set `FTFOF_BENCH_FULL=1` for the full grid H ∈ {32, 64, 128} × n ∈ {100, 200} ×
//! batch ∈ {1, 32, 200, 1000}.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use ftfof_model::adam::{Adam, AdamConfig};
use ftfof_model::dilate::{DilateConfig, DilateWorkspace, GradientForm, dilate_loss};
use ftfof_model::train::{Dataset, LossKind, TrainConfig, Trainer};
use ftfof_model::{Gru, GruTape, GruWorkspace};
use std::hint::black_box;

const FEATURES: usize = 5;

fn inputs(batch: usize, steps: usize) -> Vec<f32> {
    (0..batch * steps * FEATURES)
        .map(|k| ((k as f32) * 0.37).sin())
        .collect()
}

fn forward(c: &mut Criterion) {
    let full = std::env::var_os("FTFOF_BENCH_FULL").is_some();
    let mut cases: Vec<(usize, usize, usize)> = Vec::new();
    if full {
        for h in [32, 64, 128] {
            for n in [100, 200] {
                for b in [1, 32, 200, 1000] {
                    cases.push((h, n, b));
                }
            }
        }
    } else {
        for b in [1, 32, 200, 1000] {
            cases.push((64, 100, b));
        }
        cases.extend([(32, 100, 200), (128, 100, 200), (64, 200, 200)]);
    }
    let mut g = c.benchmark_group("gru_forward");
    for (h, n, b) in cases {
        let model = Gru::init(FEATURES, h, 1).unwrap();
        let x = inputs(b, n);
        let mut out = vec![0.0; b * n];
        let mut ws = GruWorkspace::with_capacity(b, n, h, FEATURES);
        g.throughput(Throughput::Elements(b as u64));
        g.bench_function(BenchmarkId::new(format!("H{h}_n{n}_1thread"), b), |bench| {
            bench.iter(|| {
                model
                    .forward(black_box(&x), b, n, &mut out, &mut ws)
                    .unwrap()
            })
        });
        if b >= 200 {
            let mut wss = vec![GruWorkspace::new(), GruWorkspace::new()];
            g.bench_function(
                BenchmarkId::new(format!("H{h}_n{n}_2threads"), b),
                |bench| {
                    bench.iter(|| {
                        model
                            .forward_parallel(black_box(&x), b, n, &mut out, &mut wss)
                            .unwrap()
                    })
                },
            );
        }
    }
    g.finish();
}

fn dilate(c: &mut Criterion) {
    let mut g = c.benchmark_group("dilate_value_grad_per_sample");
    for n in [50, 100, 200] {
        let target: Vec<f64> = (0..n).map(|k| (k as f64 * 0.1).sin()).collect();
        let pred: Vec<f64> = (0..n).map(|k| (k as f64 * 0.1 + 0.2).sin() * 0.9).collect();
        let mut grad = vec![0.0; n];
        let mut ws = [DilateWorkspace::new(n)];
        g.bench_function(BenchmarkId::from_parameter(n), |bench| {
            bench.iter(|| {
                dilate_loss(
                    black_box(&pred),
                    &target,
                    1,
                    n,
                    DilateConfig::default(),
                    Some((&mut grad, GradientForm::True)),
                    &mut ws,
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

/// One MSE training step as in dilate.md §2 (b): forward + MSE + backward + Adam, batch 32,
/// H = 64, n = 100 (two input features there; five here).
fn training_step(c: &mut Criterion) {
    let (b, n, h) = (32, 100, 64);
    let mut model = Gru::init(FEATURES, h, 1).unwrap();
    let x = inputs(b, n);
    let target: Vec<f32> = (0..b * n).map(|k| (k as f32 * 0.01).cos()).collect();
    let mut out = vec![0.0; b * n];
    let mut dy = vec![0.0; b * n];
    let mut tape = GruTape::new();
    let mut grads = Gru::zeros(FEATURES, h).unwrap();
    let mut adam = Adam::new(AdamConfig::default(), model.num_params()).unwrap();
    c.bench_function("train_step_mse_b32_H64_n100", |bench| {
        bench.iter(|| {
            model.forward_train(&x, b, n, &mut out, &mut tape).unwrap();
            let scale = 2.0 / (b * n) as f32;
            for ((d, o), t) in dy.iter_mut().zip(&out).zip(&target) {
                *d = scale * (o - t);
            }
            model.backward(&x, &dy, &mut tape, &mut grads).unwrap();
            adam.step_gru(&mut model, &grads).unwrap();
        })
    });
}

fn training_epoch(c: &mut Criterion) {
    let (n_samples, steps) = (850usize, 100usize);
    let x = inputs(n_samples, steps);
    let y: Vec<f32> = (0..n_samples * steps)
        .map(|k| ((k % steps) as f32 * 0.05 + (k / steps) as f32 * 0.01).sin())
        .collect();
    // The split keeps 85 % for training, so use 1000 samples to train on ~850 per epoch.
    let n_total = 1000;
    let x: Vec<f32> = x
        .iter()
        .cycle()
        .take(n_total * steps * FEATURES)
        .copied()
        .collect();
    let y: Vec<f32> = y.iter().cycle().take(n_total * steps).copied().collect();
    let data = Dataset::new(x, y, n_total, steps, FEATURES).unwrap();
    let cfg = TrainConfig {
        hidden_size: 64,
        loss: LossKind::default(),
        batch_size: 32,
        max_epochs: usize::MAX,
        patience: usize::MAX,
        threads: 2,
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::new(&data, cfg).unwrap();
    let mut g = c.benchmark_group("training_epoch");
    g.sample_size(10);
    g.bench_function("dilate_850x100_H64_b32_2threads", |bench| {
        bench.iter(|| trainer.run_epoch(&mut ()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, forward, dilate, training_step, training_epoch);
criterion_main!(benches);
