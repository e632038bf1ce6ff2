//! Issue 23 evidence: the film's smallest bend radius over a climbable set, against the
//! superseded geometric fold-back radius. `cargo run --release -p ftfof-platform --example
//! film_radius -- [profile] [surface] [n] [seed]`.
use ftfof_platform::{PlatformParams, simulate};

fn pct(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q) as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("mst-m3f");
    let surface = args.get(2).map(String::as_str).unwrap_or("painted");
    let n: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let seed: u64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
    let prof = ftfof_profile::builtin(name).unwrap();
    let p = PlatformParams::from_profile(&prof, surface).unwrap();
    let set = ftfof_profile::sample_climbable(&prof, n, seed, 40_000_000).unwrap();
    let (mut geo, mut film) = (vec![], vec![]);
    let mut flagged = 0;
    for (i, t) in set.trajectories.iter().enumerate() {
        let tr = prof.trajectory(&t.decision).unwrap();
        let s = simulate(&tr, &p, ftfof_platform::trial_seed(seed, i as u64)).unwrap();
        flagged += usize::from(s.flags.pet_overbend);
        geo.push(
            s.diagnostics
                .min_fold_back_radius_m
                .unwrap_or(f64::INFINITY),
        );
        film.push(
            s.diagnostics
                .min_film_bend_radius_m
                .unwrap_or(f64::INFINITY),
        );
    }
    let fc = prof.foot.min_bend_radius_m;
    println!(
        "{name} {surface}, {n} climbable (seed {seed}), f_c = {} mm",
        fc * 1e3
    );
    for (label, v) in [
        ("R_geo (old flag)", &mut geo),
        ("R_film (new flag)", &mut film),
    ] {
        let below = v.iter().filter(|r| **r < fc).count();
        println!(
            "{label:18} p5 {:.3} p50 {:.3} p95 {:.3} max {:.3} mm; below f_c {below}/{}",
            pct(v, 0.05) * 1e3,
            pct(v, 0.5) * 1e3,
            pct(v, 0.95) * 1e3,
            pct(v, 1.0) * 1e3,
            v.len()
        );
    }
    println!("pet_overbend: {flagged}/{}", set.trajectories.len());
}
