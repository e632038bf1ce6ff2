//! The gap to the hardware: a plain `matrixmultiply::sgemm` benchmark on the GRU's GEMM shapes
//! against the GEMM throughput the batched GRU forward achieves.
//!
//! `cargo run --release -p ftfof-model --example gemm_roofline`
//!
//! For each (batch B, hidden H) it times, single-threaded, the recurrent GEMM [B, H] × [H, 3H]
//! with the weight read transposed (as `Gru::forward` does) and the input projection
//! [B, 5] × [5, 3H]; with two threads, each thread runs the same GEMM on half the batch at the
//! same time (as `forward_parallel` splits the batch). Then it times the forward of a GRU of that
//! size over T = 100 steps and reports its GEMM FLOPs per second of forward time, which is the
//! fraction of the plain GEMM rate that the whole forward (GEMMs + gates + read-out) sustains.
//! Minimum over repetitions, to be robust to other load.

use ftfof_model::{Gru, GruWorkspace};
use std::time::Instant;

const T: usize = 100;
const F: usize = 5;

/// Best-of-`reps` seconds of `f`, after one warm-up call.
fn best<Fn_: FnMut()>(reps: usize, mut f: Fn_) -> f64 {
    f();
    let mut b = f64::INFINITY;
    for _ in 0..reps {
        let t0 = Instant::now();
        f();
        b = b.min(t0.elapsed().as_secs_f64());
    }
    b
}

/// One step's GEMMs of a [b, h] GRU: recurrent (weight transposed) then input projection.
fn step_gemms(
    b: usize,
    h: usize,
    hs: &[f32],
    w_hh: &[f32],
    xs: &[f32],
    w_ih: &[f32],
    c: &mut [f32],
) {
    let g = 3 * h;
    // SAFETY: all views lie inside the slices (sizes chosen by the caller below).
    unsafe {
        matrixmultiply::sgemm(
            b,
            h,
            g,
            1.0,
            hs.as_ptr(),
            h as isize,
            1,
            w_hh.as_ptr(),
            1,
            h as isize,
            0.0,
            c.as_mut_ptr(),
            g as isize,
            1,
        );
        matrixmultiply::sgemm(
            b,
            F,
            g,
            1.0,
            xs.as_ptr(),
            F as isize,
            1,
            w_ih.as_ptr(),
            1,
            F as isize,
            1.0,
            c.as_mut_ptr(),
            g as isize,
            1,
        );
    }
}

fn main() {
    println!(
        "| B | H | threads | plain sgemm GFLOP/s (both GEMMs of a step) | GRU forward ms (T = 100) | GRU GEMM GFLOP/s | share of plain |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (b, h) in [
        (200usize, 32usize),
        (200, 64),
        (200, 128),
        (1000, 64),
        (32, 64),
    ] {
        let g = 3 * h;
        let flops_step = 2.0 * (b * h * g + b * F * g) as f64;
        let w_hh: Vec<f32> = (0..g * h)
            .map(|k| ((k as f32) * 0.13).sin() * 0.1)
            .collect();
        let w_ih: Vec<f32> = (0..g * F)
            .map(|k| ((k as f32) * 0.29).cos() * 0.1)
            .collect();
        let hs: Vec<f32> = (0..b * h).map(|k| ((k as f32) * 0.07).sin()).collect();
        let xs: Vec<f32> = (0..b * F).map(|k| ((k as f32) * 0.11).cos()).collect();
        let model = Gru::init(F, h, 1).expect("model");
        let x: Vec<f32> = (0..b * T * F).map(|k| ((k as f32) * 0.37).sin()).collect();
        let mut out = vec![0.0; b * T];
        for threads in [1usize, 2] {
            let reps = 200;
            let gemm_s = if threads == 1 {
                let mut c = vec![0.0f32; b * g];
                best(reps, || {
                    for _ in 0..T {
                        step_gemms(b, h, &hs, &w_hh, &xs, &w_ih, &mut c);
                    }
                }) / T as f64
            } else {
                let half = b / 2;
                let mut c0 = vec![0.0f32; half * g];
                let mut c1 = vec![0.0f32; (b - half) * g];
                best(reps, || {
                    std::thread::scope(|s| {
                        s.spawn(|| {
                            for _ in 0..T {
                                step_gemms(half, h, &hs, &w_hh, &xs, &w_ih, &mut c0);
                            }
                        });
                        for _ in 0..T {
                            step_gemms(b - half, h, &hs, &w_hh, &xs, &w_ih, &mut c1);
                        }
                    });
                }) / T as f64
            };
            let mut wss: Vec<GruWorkspace> = (0..threads).map(|_| GruWorkspace::new()).collect();
            let fwd_s = best(20, || {
                model
                    .forward_parallel(&x, b, T, &mut out, &mut wss)
                    .expect("forward");
            });
            let plain = flops_step / gemm_s / 1e9;
            let achieved = flops_step * T as f64 / fwd_s / 1e9;
            println!(
                "| {b} | {h} | {threads} | {plain:.1} | {:.2} | {achieved:.1} | {:.0} % |",
                fwd_s * 1e3,
                100.0 * achieved / plain
            );
        }
    }
}
