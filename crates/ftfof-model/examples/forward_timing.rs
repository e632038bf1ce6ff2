//! Quick timing of the optimiser's hot call: batched forward, H = 64, n = 100, batch 200, five
//! features. Prints the minimum over repetitions (robust to other load on the machine), for one
//! and two threads. Run with `cargo run --release -p ftfof-model --example forward_timing`.

use ftfof_model::{Gru, GruWorkspace};
use std::time::Instant;

fn main() {
    let (h, n, b, f) = (64, 100, 200, 5);
    let model = Gru::init(f, h, 1).expect("model");
    let x: Vec<f32> = (0..b * n * f).map(|k| ((k as f32) * 0.37).sin()).collect();
    let mut out = vec![0.0; b * n];
    for threads in [1usize, 2] {
        let mut wss: Vec<GruWorkspace> = (0..threads).map(|_| GruWorkspace::new()).collect();
        let mut best = f64::INFINITY;
        for _ in 0..40 {
            let t0 = Instant::now();
            model
                .forward_parallel(&x, b, n, &mut out, &mut wss)
                .expect("forward");
            best = best.min(t0.elapsed().as_secs_f64());
        }
        println!(
            "H={h} n={n} batch={b} threads={threads}: min {:.2} ms per forward",
            best * 1e3
        );
    }
}
