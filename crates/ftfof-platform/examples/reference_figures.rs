//! Prints the physics-model.md §3.10 reference table as this implementation computes it.
use ftfof_core::{Baseline, BaselineKind, DecisionVector, FootCurve};
use ftfof_platform::{PlatformParams, simulate};

fn stats(curve: &dyn FootCurve, p: &PlatformParams, seed: u64) -> (f64, f64, f64, f64, String) {
    let s = simulate(curve, p, seed).unwrap();
    let tare = s.draws.tare_n[2];
    let tsw = s.events.t_switch.unwrap_or(f64::INFINITY);
    let tpr = s.events.t_plate_ready.unwrap_or(f64::INFINITY);
    let mut fd: f64 = f64::NEG_INFINITY;
    let mut fp: f64 = f64::NEG_INFINITY;
    for i in 0..s.t_s.len() {
        let f = s.fz_n[i] - tare;
        if s.t_s[i] <= tsw + 0.05 {
            fd = fd.max(f);
        }
        if s.t_s[i] >= tpr {
            fp = fp.max(-f);
        }
    }
    let j = s.accel_mps2[2].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (
        fd,
        fp,
        j,
        s.diagnostics.release_tension_n.unwrap_or(f64::NAN),
        format!(
            "R_film {:.2} mm {:?} peel_start {:?} detach {:?} sw {:?} td {:?}",
            s.diagnostics
                .min_film_bend_radius_m
                .unwrap_or(f64::INFINITY)
                * 1e3,
            s.flags.names(),
            s.events.t_peel_start,
            s.events.t_detach,
            s.events.t_switch,
            s.events.t_touchdown
        ),
    )
}

fn main() {
    let prof = ftfof_profile::builtin("mst-m3f").unwrap();
    let opt = DecisionVector::from_mm([
        2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
    ]);
    let q = ftfof_profile::builtin("mst-q").unwrap();
    for surface in ["glass", "painted"] {
        let p = PlatformParams::from_profile(&q, surface).unwrap();
        let c = ftfof_platform::reference::paper_optimum(
            &q,
            ftfof_platform::reference::PAPER_OPTIMUM_Q_MM,
        )
        .unwrap();
        println!(
            "MST-Q {surface} {:?} {:?}",
            stats(&c, &p, 0),
            ftfof_core::FootCurve::sample(&c, 2001).unwrap().max_z()
        );
        let mut pm = PlatformParams::from_profile(&q, surface).unwrap();
        pm.foot = ftfof_platform::FootParams::mst_m3f();
        println!("MST-Q traj, M3F foot {surface} {:?}", stats(&c, &pm, 0));
    }
    for (surface, t) in [
        ("painted", 1.0),
        ("painted", 0.6),
        ("glass", 1.0),
        ("rough", 1.0),
    ] {
        let mut pr = prof.clone();
        pr.durations = ftfof_core::SegmentDurations::equal(t);
        let p = PlatformParams::from_profile(&pr, surface).unwrap();
        let curves: Vec<(&str, Box<dyn FootCurve>)> = vec![
            ("optimum", Box::new(pr.trajectory(&opt).unwrap())),
            (
                "polynomial",
                Box::new(
                    Baseline::new(BaselineKind::Polynomial, pr.start, pr.landing, 0.064, t)
                        .unwrap(),
                ),
            ),
            (
                "cycloid",
                Box::new(
                    Baseline::new(BaselineKind::Cycloid, pr.start, pr.landing, 0.064, t).unwrap(),
                ),
            ),
            (
                "mit",
                Box::new(
                    Baseline::new(BaselineKind::MitCheetah, pr.start, pr.landing, 0.064, t)
                        .unwrap(),
                ),
            ),
            (
                "vertical30",
                Box::new(ftfof_platform::reference::VerticalLift::reference(&pr)),
            ),
            (
                "flat30",
                Box::new(ftfof_platform::reference::VerticalLift::for_profile(
                    &pr, 0.030, 0.030,
                )),
            ),
        ];
        for (name, c) in &curves {
            let (fd, fp, j, snap, info) = stats(c.as_ref(), &p, 0);
            println!(
                "{surface:8} T={t:.1} {name:12} Fd {fd:6.2} Fp {fp:5.2} jit {j:6.1} snap {snap:6.2}  {info}"
            );
        }
    }
}
