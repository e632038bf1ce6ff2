//! The paper's Table 2 trajectories (its optimum, the polynomial and the cycloid at a fixed lift
//! and duration) on the virtual platform, with optional `[platform]` overrides, and the spread of
//! a random climbable set: the exploration tool behind the calibration of issue 16.
//!
//! `cargo run --release -p ftfof-platform --example table2 -- [--robot mst-m3f|mst-q]
//!  [--surface painted] [--lift 0.064] [--duration 1.0] [--set N] [--release snap|ligament] [--seed S] [--noise-free] [--place FD_N,JITTER_MPS2] [--foot PRESET] [--trace NAME] [key=value …]`
use ftfof_core::{Baseline, BaselineKind, FootCurve, SegmentDurations};
use ftfof_platform::{PlatformParams, calibrate, reference, simulate};

struct Row {
    /// The pad let go after the commanded apex.
    late: bool,
    fd: f64,
    fp: f64,
    jit: f64,
    jit_det: f64,
    jit_land: f64,
    snap: f64,
    valid: bool,
    flags: String,
}

fn measure(curve: &dyn FootCurve, p: &PlatformParams, seed: u64) -> Row {
    let s = simulate(curve, p, seed).unwrap();
    let tare = s.draws.tare_n[2];
    let tsw = s.events.t_switch.unwrap_or(f64::INFINITY);
    let tpr = s.events.t_plate_ready.unwrap_or(f64::INFINITY);
    let (mut fd, mut fp, mut jd, mut jl, mut j) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..s.t_s.len() {
        let f = s.fz_n[i] - tare;
        let a = s.accel_mps2[2][i].abs();
        j = j.max(a);
        if s.t_s[i] <= tsw + 0.05 {
            fd = fd.max(f);
            jd = jd.max(a);
        }
        if s.t_s[i] >= tpr {
            fp = fp.max(-f);
            jl = jl.max(a);
        }
    }
    let apex_t = (0..s.t_s.len())
        .max_by(|&a, &b| s.z_cmd_m[a].total_cmp(&s.z_cmd_m[b]))
        .map(|i| s.t_s[i])
        .unwrap_or(0.0);
    Row {
        late: s.events.t_detach.is_some_and(|t| t > apex_t),
        fd,
        fp,
        jit: j,
        jit_det: jd,
        jit_land: jl,
        snap: s.diagnostics.release_tension_n.unwrap_or(f64::NAN),
        valid: !s.flags.invalidates_measurement(),
        flags: format!(
            "{:?} z_detach {:?} mm, t_detach {:?}",
            s.flags.names(),
            s.events
                .t_detach
                .map(|t| s.z_cmd_m[(t / s.dt_s).round() as usize] * 1e3),
            s.events.t_detach
        ),
    }
}

fn pct(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let mut robot = "mst-m3f".to_string();
    let mut surface = "painted".to_string();
    let mut lift = None;
    let mut duration = 1.0;
    let mut set = 0usize;
    let mut trace: Option<String> = None;
    let mut overrides = Vec::new();
    let mut release: Option<String> = None;
    let mut seed = 0u64;
    let mut noise_free = false;
    let mut foot: Option<String> = None;
    let mut place: Option<(f64, f64)> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--robot" => robot = args.next().unwrap(),
            "--surface" => surface = args.next().unwrap(),
            "--lift" => lift = Some(args.next().unwrap().parse::<f64>().unwrap()),
            "--duration" => duration = args.next().unwrap().parse().unwrap(),
            "--set" => set = args.next().unwrap().parse().unwrap(),
            "--trace" => trace = args.next(),
            "--release" => release = Some(args.next().unwrap()),
            "--seed" => seed = args.next().unwrap().parse().unwrap(),
            "--noise-free" => noise_free = true,
            "--foot" => foot = Some(args.next().unwrap()),
            "--place" => {
                let v = args.next().unwrap();
                let (f, j) = v.split_once(',').expect("--place FD_N,JITTER_MPS2");
                place = Some((f.parse::<f64>().unwrap(), j.parse::<f64>().unwrap()));
            }
            kv => {
                let (k, v) = kv.split_once('=').expect("key=value");
                overrides.push((calibrate::canonical_key(k), v.parse::<f64>().unwrap()));
            }
        }
    }
    let mut prof = ftfof_profile::builtin(&robot).unwrap();
    prof.durations = SegmentDurations::equal(duration);
    if let Some(f) = &foot {
        ftfof_platform::params::set_foot_preset(&mut prof, f);
    }
    let mut p = PlatformParams::from_profile(&prof, &surface).unwrap();
    for (k, v) in &overrides {
        calibrate::set_value(&mut p, k, *v).unwrap();
    }
    if noise_free {
        p = calibrate::noise_free(&p);
    }
    match release.as_deref() {
        None => {}
        Some("snap") => p.foot.release = ftfof_platform::ReleaseModel::Snap,
        Some("ligament") => p.foot.release = ftfof_platform::ReleaseModel::Ligament,
        Some(other) => panic!("--release snap|ligament, got {other}"),
    }
    let mm = if robot == "mst-q" {
        reference::PAPER_OPTIMUM_Q_MM
    } else {
        reference::PAPER_OPTIMUM_M3F_MM
    };
    let opt = reference::paper_optimum(&prof, mm).unwrap();
    let apex = opt.sample(2001).unwrap().max_z() - prof.start.z;
    let h = lift.unwrap_or(apex);
    println!(
        "{robot} {surface} T={duration} s, baselines' lift {:.1} mm",
        h * 1e3
    );
    let mut curves: Vec<(&str, Box<dyn FootCurve>)> = vec![("optimum", Box::new(opt))];
    for (name, kind) in [
        ("polynomial", BaselineKind::Polynomial),
        ("cycloid", BaselineKind::Cycloid),
        ("mit", BaselineKind::MitCheetah),
        ("low-impact", BaselineKind::LowImpactCycloid),
    ] {
        curves.push((
            name,
            Box::new(Baseline::new(kind, prof.start, prof.landing, h, duration).unwrap()),
        ));
    }
    println!(
        "{:12} {:>6} {:>5} {:>6} {:>6} {:>6} {:>5}",
        "", "Fd", "Fp", "jit", "j_det", "j_land", "snap"
    );
    for (name, c) in &curves {
        let r = measure(c.as_ref(), &p, seed);
        if trace.as_deref() == Some(*name) {
            let s = simulate(c.as_ref(), &p, seed).unwrap();
            for i in (0..s.t_s.len()).step_by(5) {
                println!(
                    "  t {:.3} x {:6.1} z {:5.1} fz {:6.2} fx {:6.2} a {:5.1} th {:5.1} acc {:7.1}",
                    s.t_s[i],
                    s.x_cmd_m[i] * 1e3,
                    s.z_cmd_m[i] * 1e3,
                    s.fz_true_n[i],
                    s.fx_true_n[i],
                    s.peel_front_m[i] * 1e3,
                    s.peel_angle_rad[i].to_degrees(),
                    s.accel_true_mps2[i]
                );
            }
        }
        println!(
            "{name:12} {:6.2} {:5.2} {:6.1} {:6.1} {:6.1} {:5.2} {}",
            r.fd, r.fp, r.jit, r.jit_det, r.jit_land, r.snap, r.flags
        );
    }
    if set > 0 {
        let cs = ftfof_profile::sample_climbable(&prof, set, 1, 100 * set).unwrap();
        let (mut fd, mut jit, mut jd, mut jl) = (vec![], vec![], vec![], vec![]);
        let mut bad = 0;
        let mut late = 0;
        let mut why = std::collections::BTreeMap::<String, usize>::new();
        for t in &cs.trajectories {
            let tr = prof.trajectory(&t.decision).unwrap();
            let r = measure(&tr, &p, seed);
            late += usize::from(r.late);
            if r.valid {
                fd.push(r.fd);
                jit.push(r.jit);
                jd.push(r.jit_det);
                jl.push(r.jit_land);
            } else {
                bad += 1;
                *why.entry(r.flags.clone()).or_default() += 1;
            }
        }
        println!("released after the apex: {late} of {set}");
        println!(
            "climbable set {set}: {bad} invalid; Fd 10/50/90 {:.2}/{:.2}/{:.2}; jit {:.0}/{:.0}/{:.0}; j_det {:.0}/{:.0}/{:.0}; j_land {:.0}/{:.0}/{:.0}",
            pct(&mut fd, 0.1),
            pct(&mut fd, 0.5),
            pct(&mut fd, 0.9),
            pct(&mut jit, 0.1),
            pct(&mut jit, 0.5),
            pct(&mut jit, 0.9),
            pct(&mut jd, 0.1),
            pct(&mut jd, 0.5),
            pct(&mut jd, 0.9),
            pct(&mut jl, 0.1),
            pct(&mut jl, 0.5),
            pct(&mut jl, 0.9),
        );
        for (k, v) in &why {
            println!("  {v:4} {k}");
        }
        if let Some((f, j)) = place {
            let below =
                |v: &[f64], x: f64| v.iter().filter(|&&y| y < x).count() as f64 / v.len() as f64;
            println!(
                "placed: max F_d {f} N above {:.1} % of the valid set; max jitter {j} m/s² above {:.1} %",
                100.0 * below(&fd, f),
                100.0 * below(&jit, j)
            );
        }
    }
}
