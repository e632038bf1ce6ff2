//! Training epochs that `benches/gru.rs` does not cover: an epoch with the MSE loss (the paper's
//! comparison model), and DILATE epochs on one thread and at n = 200, all on ~850 training
//! samples (1000 with the 15 % validation split), H = 64, batch 32.
//!
//! `cargo bench -p ftfof-model --bench epoch`

use criterion::{Criterion, criterion_group, criterion_main};
use ftfof_model::train::{Dataset, LossKind, TrainConfig, Trainer};

const FEATURES: usize = 5;

fn data(n_total: usize, steps: usize) -> Dataset {
    let x: Vec<f32> = (0..n_total * steps * FEATURES)
        .map(|k| ((k as f32) * 0.37).sin())
        .collect();
    let y: Vec<f32> = (0..n_total * steps)
        .map(|k| ((k % steps) as f32 * 0.05 + (k / steps) as f32 * 0.01).sin())
        .collect();
    Dataset::new(x, y, n_total, steps, FEATURES).unwrap()
}

fn epochs(c: &mut Criterion) {
    let mut g = c.benchmark_group("training_epoch");
    g.sample_size(10);
    let cases = [
        ("mse_850x100_H64_b32", LossKind::Mse, 100, 1),
        (
            "dilate_850x100_H64_b32_1thread",
            LossKind::default(),
            100,
            1,
        ),
        (
            "dilate_850x200_H64_b32_2threads",
            LossKind::default(),
            200,
            2,
        ),
    ];
    for (name, loss, steps, threads) in cases {
        let d = data(1000, steps);
        let cfg = TrainConfig {
            hidden_size: 64,
            loss,
            batch_size: 32,
            max_epochs: usize::MAX,
            patience: usize::MAX,
            threads,
            ..TrainConfig::default()
        };
        let mut trainer = Trainer::new(&d, cfg).unwrap();
        g.bench_function(name, |bench| {
            bench.iter(|| trainer.run_epoch(&mut ()).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, epochs);
criterion_main!(benches);
