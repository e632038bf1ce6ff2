//! One NSGA-II generation's evaluation of the FTFOF problem: 200 offspring decoded, sampled,
//! constrained and scored through two GRU surrogates (H = 64, n = 100), one and two threads.

use criterion::{Criterion, criterion_group, criterion_main};
use ftfof_model::Gru;
use ftfof_model::io::ModelManifest;
use ftfof_model::surrogate::Surrogate;
use ftfof_model::train::{LossKind, Normalisation};
use ftfof_moo::{Evaluation, Matrix, Problem};
use ftfof_optimize::{FtfofProblem, SurrogateForces};
use ftfof_profile::builtin;
use std::hint::black_box;

fn surrogate(seed: u64, hidden: usize) -> Surrogate {
    let manifest = ModelManifest::for_trajectory_features(
        "bench",
        hidden,
        100,
        Normalisation {
            input_mean: vec![0.05, 0.02, 0.0, 0.0, 0.5],
            input_std: vec![0.04, 0.02, 0.3, 0.3, 0.3],
            output_mean: 3.0,
            output_std: 2.0,
        },
        LossKind::Mse,
    );
    Surrogate::new(&Gru::init(5, hidden, seed).unwrap(), manifest).unwrap()
}

fn bench(c: &mut Criterion) {
    let p = builtin("mst-m3f").unwrap();
    let rows: Vec<Vec<f64>> = (0..200)
        .map(|r| {
            (0..12)
                .map(|k| ((r * 12 + k) as f64 * 0.618_033_988_7).fract())
                .collect()
        })
        .collect();
    let x = Matrix::from_rows(&rows).unwrap();
    for threads in [1, 2] {
        let forces =
            SurrogateForces::new(surrogate(1, 64), surrogate(2, 64), 100, threads).unwrap();
        let problem = FtfofProblem::new(&p, &forces).unwrap();
        let mut ev = Evaluation::for_problem(&problem, 200);
        c.bench_function(
            &format!("ftfof problem evaluate 200 rows, H=64, {threads} thread(s)"),
            |b| b.iter(|| problem.evaluate(black_box(&x), &mut ev).unwrap()),
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
