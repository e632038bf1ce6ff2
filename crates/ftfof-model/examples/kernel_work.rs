//! A fixed amount of GRU work for side-by-side timing of two builds under `perf stat` (whose
//! task-clock counts only the time on a CPU, so other load on a shared machine matters less
//! than in wall-clock timings), or by the best-of-N wall time it prints.
//!
//! `cargo run --release -p ftfof-model --example kernel_work -- WHAT REPS [B H T]`, WHAT one of
//! `forward` (inference forward), `train` (training forward + backward), `backward` (backward
//! only, after one training forward); defaults B = 200 (32 for train/backward), H = 64,
//! T = 100, five input features.

use ftfof_model::{Gru, GruTape, GruWorkspace};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let what = args.first().map(String::as_str).unwrap_or("forward");
    let arg = |i: usize, d: usize| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let reps = arg(1, 50);
    let b = arg(2, if what == "forward" { 200 } else { 32 });
    let (h, t, f) = (arg(3, 64), arg(4, 100), 5);
    let model = Gru::init(f, h, 1).expect("model");
    let x: Vec<f32> = (0..b * t * f).map(|k| ((k as f32) * 0.37).sin()).collect();
    let dy: Vec<f32> = (0..b * t)
        .map(|k| ((k as f32) * 0.11).cos() * 1e-3)
        .collect();
    let mut out = vec![0.0; b * t];
    let mut ws = GruWorkspace::new();
    let mut tape = GruTape::new();
    let mut grads = Gru::zeros(f, h).expect("grads");
    model
        .forward_train(&x, b, t, &mut out, &mut tape)
        .expect("forward_train");
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t0 = Instant::now();
        match what {
            "forward" => model.forward(&x, b, t, &mut out, &mut ws).expect("forward"),
            "train" => {
                model
                    .forward_train(&x, b, t, &mut out, &mut tape)
                    .expect("forward_train");
                model
                    .backward(&x, &dy, &mut tape, &mut grads)
                    .expect("backward");
            }
            "backward" => model
                .backward(&x, &dy, &mut tape, &mut grads)
                .expect("backward"),
            other => panic!("unknown WHAT `{other}` (forward, train, backward)"),
        }
        best = best.min(t0.elapsed().as_secs_f64());
    }
    // FNV-1a over the bits of the outputs and gradients: equal digests mean equal bits.
    let mut digest = 0xcbf2_9ce4_8422_2325u64;
    for v in out.iter().chain(grads.tensors().into_iter().flatten()) {
        digest = (digest ^ u64::from(v.to_bits())).wrapping_mul(0x100_0000_01b3);
    }
    println!(
        "{what} B={b} H={h} T={t} reps={reps}: best {:.3} ms (bits {digest:016x}, kernel {})",
        best * 1e3,
        ftfof_model::gru::gemm_kernel()
    );
}
