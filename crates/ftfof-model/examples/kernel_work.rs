//! A fixed amount of GRU work for side-by-side timing of two builds under `perf stat` (whose
//! task-clock counts only the time on a CPU, so other load on a shared machine matters less
//! than in wall-clock timings), or by the best-of-N wall time it prints.
//!
//! `cargo run --release -p ftfof-model --example kernel_work -- WHAT REPS [B H T SEED]`, WHAT
//! one of `forward` (inference forward), `train` (training forward + backward), `backward`
//! (backward only, after one training forward), `epoch-mse` / `epoch-dilate` (REPS training
//! epochs of a one-thread trainer seeded with SEED, default 42, on 1000 synthetic trajectories,
//! 850 trained on, batch B); defaults B = 200 for `forward`, else 32, H = 64, T = 100, five
//! input features.

use ftfof_model::train::{Dataset, LossKind, TrainConfig, Trainer};
use ftfof_model::{Gru, GruTape, GruWorkspace};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let what = args.first().map(String::as_str).unwrap_or("forward");
    let arg = |i: usize, d: usize| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let reps = arg(1, 50);
    let b = arg(2, if what == "forward" { 200 } else { 32 });
    let (h, t, f) = (arg(3, 64), arg(4, 100), 5);
    if let Some(kind) = what.strip_prefix("epoch-") {
        return epochs(kind, reps, b, h, t, f, arg(5, 42) as u64);
    }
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

/// `reps` epochs of a fresh one-thread trainer seeded with `seed`; prints the best epoch time,
/// the final and the best validation loss (equal losses to the last digit mean the same
/// training).
fn epochs(kind: &str, reps: usize, b: usize, h: usize, t: usize, f: usize, seed: u64) {
    let n = 1000;
    let x: Vec<f32> = (0..n * t * f)
        .map(|k| ((k as f32) * 0.37).sin() + ((k / (t * f)) as f32 * 0.013).cos())
        .collect();
    let y: Vec<f32> = (0..n * t)
        .map(|k| ((k % t) as f32 * 0.05 + (k / t) as f32 * 0.01).sin())
        .collect();
    let data = Dataset::new(x, y, n, t, f).expect("data");
    let loss = match kind {
        "mse" => LossKind::Mse,
        "dilate" => LossKind::default(),
        other => panic!("unknown epoch kind `{other}` (mse, dilate)"),
    };
    let cfg = TrainConfig {
        hidden_size: h,
        loss,
        batch_size: b,
        max_epochs: usize::MAX,
        patience: usize::MAX,
        threads: 1,
        seed,
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::new(&data, cfg).expect("trainer");
    let mut best = f64::INFINITY;
    let mut val = f64::NAN;
    for _ in 0..reps {
        let t0 = Instant::now();
        let rec = trainer.run_epoch(&mut ()).expect("epoch");
        best = best.min(t0.elapsed().as_secs_f64());
        val = rec.val_loss;
    }
    println!(
        "epoch-{kind} B={b} H={h} T={t} seed={seed} epochs={reps}: best {:.1} ms, final val loss {val:.9e}, best {:.9e} (kernel {})",
        best * 1e3,
        trainer.best_val_loss(),
        ftfof_model::gru::gemm_kernel()
    );
}
