//! Times the `joint_limits` curve constraint on MST-M3F against decoding and sampling a curve:
//! `cargo run --release -p ftfof-profile --example joint_limits_timing [ROUNDS]`.
//!
//! Both IK paths are timed on the same 2000 seeded unit-cube curves, alternately, ROUNDS
//! times (default 5), and the medians printed: the closed-form IK the constraint uses for the
//! yaw–pitch–pitch leg (`limit_peaks_closed_form`) and the general IK continuation
//! (`limit_peaks`) it uses for other legs.

use ftfof_core::{FootCurve, N_DECISION, Samples};
use ftfof_kin::{TrackScratch, YawPitchPitch, limit_peaks, limit_peaks_closed_form};
use ftfof_profile::builtin;
use rand::{RngExt, SeedableRng};
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .map_or(5, |s| s.parse().expect("ROUNDS is a number"));
    let p = builtin("mst-m3f").expect("built-in profile");
    let check = p
        .constraints
        .joint_limits
        .clone()
        .expect("the built-in has a leg");
    let leg = p.leg.as_ref().expect("the built-in has a leg");
    let ik = YawPitchPitch::of(&leg.chain).expect("the illustrative leg is yaw-pitch-pitch");
    assert!(check.closed_form(), "the constraint uses the closed form");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let units: Vec<[f64; N_DECISION]> = (0..2000)
        .map(|_| std::array::from_fn(|_| rng.random::<f64>()))
        .collect();
    let mut all: Vec<Samples> = Vec::new();
    let t0 = Instant::now();
    for u in &units {
        let (_, tr) = p.decode_trajectory(u).expect("decode");
        let mut s = Samples::default();
        tr.sample_into(p.samples, &mut s).expect("sample");
        all.push(s);
    }
    let decode_sample = t0.elapsed().as_secs_f64() / all.len() as f64;
    let it = |s: &Samples| {
        s.t.iter()
            .zip(&s.position)
            .zip(&s.velocity)
            .map(|((t, p), v)| (*t, [p.x, p.y, p.z], [v.x, v.y, v.z]))
            .collect::<Vec<_>>()
    };
    let inputs: Vec<_> = all.iter().map(it).collect();
    let mut scratch = TrackScratch::default();
    let (mut closed, mut cont) = (Vec::new(), Vec::new());
    let (mut lost_closed, mut lost_cont, mut iterations) = (0usize, 0usize, 0usize);
    let mut worst_diff = 0.0f64;
    for round in 0..rounds {
        let t0 = Instant::now();
        let a: Vec<_> = inputs
            .iter()
            .map(|s| {
                limit_peaks_closed_form(
                    &ik,
                    &leg.frame,
                    &leg.stance_joints,
                    s.iter().copied(),
                    &mut scratch,
                )
            })
            .collect();
        closed.push(t0.elapsed().as_secs_f64() / inputs.len() as f64);
        let t0 = Instant::now();
        let b: Vec<_> = inputs
            .iter()
            .map(|s| {
                limit_peaks(
                    &leg.chain,
                    &leg.frame,
                    &leg.stance_joints,
                    s.iter().copied(),
                    &mut scratch,
                )
            })
            .collect();
        cont.push(t0.elapsed().as_secs_f64() / inputs.len() as f64);
        if round == 0 {
            for (x, y) in a.iter().zip(&b) {
                match (x, y) {
                    (Ok(x), Ok(y)) => {
                        iterations += y.iterations;
                        worst_diff = worst_diff
                            .max((x.position - y.position).abs())
                            .max((x.rate_ratio - y.rate_ratio).abs());
                    }
                    (Err(_), Ok(_)) => lost_closed += 1,
                    (Ok(_), Err(_)) => lost_cont += 1,
                    (Err(_), Err(_)) => {
                        lost_closed += 1;
                        lost_cont += 1;
                    }
                }
            }
        }
    }
    let (c, k) = (median(&mut closed), median(&mut cont));
    println!(
        "{} random unit-cube MST-M3F curves, n = {}, {rounds} alternating rounds (medians):",
        all.len(),
        p.samples
    );
    println!(
        "  decode + sample:                   {:.2} µs per curve",
        decode_sample * 1e6
    );
    println!(
        "  joint_limits, closed-form IK:      {:.2} µs per curve ({lost_closed} lost)",
        c * 1e6
    );
    println!(
        "  joint_limits, IK continuation:     {:.2} µs per curve ({lost_cont} lost, {:.2} Newton iterations per sample)",
        k * 1e6,
        iterations as f64 / (all.len() * p.samples) as f64
    );
    println!(
        "  speed-up {:.1}x; largest difference of the two paths' figures {worst_diff:.2e}",
        k / c
    );
}
