//! Times the `joint_limits` curve constraint on MST-M3F against the rest of the curve
//! constraints: `cargo run --release -p ftfof-profile --example joint_limits_timing`.

use ftfof_core::{FootCurve, N_DECISION, Samples};
use ftfof_profile::builtin;
use rand::{RngExt, SeedableRng};
use std::time::Instant;

fn main() {
    let p = builtin("mst-m3f").expect("built-in profile");
    let check = p
        .constraints
        .joint_limits
        .clone()
        .expect("the built-in has a leg");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut all: Vec<Samples> = Vec::new();
    for _ in 0..2000 {
        let u: [f64; N_DECISION] = std::array::from_fn(|_| rng.random::<f64>());
        let (_, tr) = p.decode_trajectory(&u).expect("decode");
        let mut s = Samples::default();
        tr.sample_into(p.samples, &mut s).expect("sample");
        all.push(s);
    }
    let mut iterations = 0usize;
    let mut failed = 0usize;
    let t0 = Instant::now();
    for s in &all {
        match check.peaks(s) {
            Ok(pk) => iterations += pk.iterations,
            Err(_) => failed += 1,
        }
    }
    let dt = t0.elapsed().as_secs_f64() / all.len() as f64;
    println!(
        "joint_limits on {} random unit-cube curves (n = {}): {:.2} µs per curve, {:.2} Newton iterations per sample, {failed} lost",
        all.len(),
        p.samples,
        dt * 1e6,
        iterations as f64 / (all.len() * p.samples) as f64
    );
}
