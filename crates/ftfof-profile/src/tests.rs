//! Tests of profile loading, the constraint policy and the climbable set against the paper.

use crate::*;
use ftfof_core::{DecisionVector, FootCurve, N_DECISION};
use proptest::prelude::*;

const M3F_OPT_MM: [f64; 12] = [
    2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
];
const MSTQ_OPT_MM: [f64; 12] = [
    0.0, 0.0, 0.0, 65.0, 65.0, 65.0, 10.0, 15.0, 19.0, 15.0, 1.0, -38.34,
];

fn m3f() -> Profile {
    builtin("mst-m3f").unwrap()
}
fn mstq() -> Profile {
    builtin("MST_Q").unwrap()
}

/// Line and column (1-based) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = offset - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    (line, col)
}

#[test]
fn builtin_profiles_load_with_the_papers_numbers() {
    let p = m3f();
    assert_eq!(p.name, "MST-M3F");
    assert_eq!(p.limits.position_m, [0.160, 0.064]);
    assert_eq!(p.limits.velocity_mps, [0.80, 0.77]);
    assert_eq!(
        p.objectives.iter().map(|o| o.code()).collect::<Vec<_>>(),
        ["f_s1", "f_s3", "f_s7", "f_s2", "f_s5"]
    );
    assert_eq!(
        (p.optimizer.population, p.optimizer.generations),
        (200, 2000)
    );
    assert_eq!((p.rhs_alpha, p.rhs_beta), (0.9, 0.9));
    assert_eq!(p.free_variables().len(), 12);
    let q = mstq();
    assert_eq!(
        q.objectives.iter().map(|o| o.code()).collect::<Vec<_>>(),
        ["f_s1", "f_s3", "f_s7", "f_s2", "f_s4"]
    );
    // P3x, P4x, P5x, P10x fixed; P11x, P12x tied.
    assert_eq!(q.free_variables(), vec![6, 7, 8, 9, 10, 11]);
    assert!(
        builtin("mst-x")
            .unwrap_err()
            .message
            .contains("mst-m3f, mst-q")
    );
}

#[test]
fn paper_optima_meet_every_rule_of_their_profiles() {
    for (p, mm) in [(m3f(), M3F_OPT_MM), (mstq(), MSTQ_OPT_MM)] {
        let dv = DecisionVector::from_mm(mm);
        let u = p
            .policy
            .encode(&dv, 1e-12)
            .unwrap_or_else(|e| panic!("{}: {e}", p.name));
        let back = p.policy.decode(&u).unwrap();
        for i in 0..N_DECISION {
            assert!((back.0[i] - dv.0[i]).abs() < 1e-12, "{} var {i}", p.name);
        }
        let tr = p.trajectory(&dv).unwrap();
        let (_, cv) = p.check(&tr).unwrap();
        assert!(
            cv.is_feasible(),
            "{}: {:?} {:?}",
            p.name,
            p.constraints.inequality_names(),
            cv
        );
    }
}

#[test]
fn mstq_optimum_presses_in_to_the_bound_and_reverses() {
    let p = mstq();
    let tr = p.trajectory(&DecisionVector::from_mm(MSTQ_OPT_MM)).unwrap();
    let s = tr.sample(100).unwrap();
    // Whole-curve bending is positive (the press-in reversal), which is why the profile limits
    // f_s6 to detachment and swing.
    assert!(ftfof_core::objectives::bending(&s.position).unwrap() > 1.0);
    let (_, cv) = p.check(&tr).unwrap();
    assert_eq!(cv.h, vec![0.0]);
}

#[test]
fn encode_names_the_broken_rule() {
    let p = m3f();
    let mut mm = M3F_OPT_MM;
    mm[6] = 1.0; // P3z below the chord: s·P3x = 2.12 mm
    let e = p
        .policy
        .encode(&DecisionVector::from_mm(mm), 1e-12)
        .unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("P3z") && msg.contains("chord"), "{msg}");
    let q = mstq();
    let mut mm = MSTQ_OPT_MM;
    mm[4] = 60.0; // P11x not tied to P10x
    assert!(
        q.policy
            .encode(&DecisionVector::from_mm(mm), 1e-12)
            .unwrap_err()
            .to_string()
            .contains("P11x")
    );
}

/// The rules of SPEC §2 written out independently of the profile's expressions.
fn check_m3f_rules(p: &Profile, v: &[f64; 12]) -> Result<(), String> {
    let [
        p3x,
        p4x,
        p5x,
        p10x,
        p11x,
        p12x,
        p3z,
        p4z,
        p5z,
        p10z,
        p11z,
        p12z,
    ] = *v;
    let (ppx, ppz) = (p.limits.position_m[0], p.limits.position_m[1]);
    let (l_f, h_s, l_d, h_d) = (
        p.foot.pad_length_m,
        p.foot.droop_height_m,
        p.foot.detachment_length_m,
        p.foot.detachment_height_m,
    );
    let s = p5z / p5x;
    let e = 1e-12;
    let rules = [
        ("l_d <= P5x <= P_pl,x", l_d - e <= p5x && p5x <= ppx + e),
        ("h_d <= P5z <= P_pl,z", h_d - e <= p5z && p5z <= ppz + e),
        ("0 <= P3x <= P5x", -e <= p3x && p3x <= p5x + e),
        ("s P3x <= P3z <= P5z", s * p3x - e <= p3z && p3z <= p5z + e),
        ("P3x <= P4x <= P5x", p3x - e <= p4x && p4x <= p5x + e),
        ("s P4x <= P4z <= P5z", s * p4x - e <= p4z && p4z <= p5z + e),
        (
            "max(P5x, l_f) <= P10x <= P_pl,x",
            p5x.max(l_f) - e <= p10x && p10x <= ppx + e,
        ),
        (
            "P10z circle/droop",
            h_s.max((l_f * l_f - (p10x - l_f).powi(2)).max(0.0).sqrt()) - e <= p10z
                && p10z <= ppz + e,
        ),
        (
            "P15x <= P11x, P12x <= P_pl,x",
            0.12 - e <= p11x.min(p12x) && p11x.max(p12x) <= ppx + e,
        ),
        (
            "P15z <= P11z, P12z <= P_pl,z",
            -e <= p11z.min(p12z) && p11z.max(p12z) <= ppz + e,
        ),
    ];
    for (name, ok) in rules {
        if !ok {
            return Err(format!("{name} broken by {v:?}"));
        }
    }
    Ok(())
}

fn check_mstq_rules(p: &Profile, v: &[f64; 12]) -> Result<(), String> {
    let [
        p3x,
        p4x,
        p5x,
        p10x,
        p11x,
        p12x,
        p3z,
        p4z,
        p5z,
        p10z,
        p11z,
        p12z,
    ] = *v;
    let ppz = p.limits.position_m[1];
    let e = 1e-12;
    let rules = [
        (
            "vertical detachment",
            p3x == 0.0 && p4x == 0.0 && p5x == 0.0,
        ),
        (
            "P10x = P11x = P12x = P15x",
            p10x == 0.065 && p11x == p10x && p12x == p10x,
        ),
        ("h_d <= P5z <= P_pl,z", 0.019 - e <= p5z && p5z <= ppz + e),
        (
            "0 <= P3z <= P4z <= P5z",
            -e <= p3z && p3z <= p4z + e && p4z <= p5z + e,
        ),
        (
            "h_s <= P10z <= P_pl,z",
            0.010 - e <= p10z && p10z <= ppz + e,
        ),
        (
            "floor <= P12z <= P11z <= P10z",
            -0.05 - e <= p12z && p12z <= p11z + e && p11z <= p10z + e,
        ),
    ];
    for (name, ok) in rules {
        if !ok {
            return Err(format!("{name} broken by {v:?}"));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn every_unit_cube_point_decodes_within_the_rules(u in proptest::array::uniform12(0.0f64..=1.0)) {
        let p = m3f();
        let dv = p.policy.decode(&u).unwrap();
        prop_assert!(check_m3f_rules(&p, &dv.0).is_ok(), "{:?}", check_m3f_rules(&p, &dv.0));
        let q = mstq();
        let dv = q.policy.decode(&u).unwrap();
        prop_assert!(check_mstq_rules(&q, &dv.0).is_ok(), "{:?}", check_mstq_rules(&q, &dv.0));
    }

    #[test]
    fn decoding_is_monotone_in_each_free_coordinate(u in proptest::array::uniform12(0.0f64..=1.0), k in 0usize..12, bump in 0.0f64..=1.0) {
        for p in [m3f(), mstq()] {
            let mut hi = u;
            hi[k] = u[k] + (1.0 - u[k]) * bump;
            let a = p.policy.decode(&u).unwrap();
            let b = p.policy.decode(&hi).unwrap();
            // Its own variable never decreases; fixed ones do not move.
            prop_assert!(b.0[k] >= a.0[k], "{}: var {} {} -> {}", p.name, k, a.0[k], b.0[k]);
            if !p.policy.variable(k).is_free() {
                prop_assert_eq!(a.0[k], b.0[k]);
            }
        }
    }
}

#[test]
fn unit_cube_corners_hit_the_bounds() {
    let p = m3f();
    let lo = p.policy.decode(&[0.0; 12]).unwrap();
    let hi = p.policy.decode(&[1.0; 12]).unwrap();
    assert_eq!(lo.0[2], 0.0045); // P5x = l_d
    assert_eq!(hi.0[2], 0.160); // P5x = P_pl,x
    assert_eq!(hi.0[9], 0.064); // P10z = P_pl,z
    assert!(p.policy.decode(&[1.5; 12]).is_err());
    let mut nan = [0.5; 12];
    nan[3] = f64::NAN;
    assert!(matches!(
        p.policy.decode(&nan),
        Err(e) if matches!(e.kind(), DecodeErrorKind::OutOfUnitCube { name: "P10x", .. })
    ));
}

fn m3f_text() -> String {
    builtin_text("mst-m3f").unwrap().to_string()
}

#[test]
fn toml_syntax_error_has_line_and_column() {
    let text = m3f_text().replace("duration_s = 1.0", "duration_s = = 1.0");
    let e = Profile::from_toml(&text, ProfileOrigin::File("bad.toml".into())).unwrap_err();
    let (line, _) = line_col(&text, e.span.clone().unwrap().start);
    let expect = text
        .lines()
        .position(|l| l.contains("duration_s = ="))
        .unwrap()
        + 1;
    assert_eq!(line, expect, "{e:?}");
}

#[test]
fn unknown_key_is_named() {
    let text = m3f_text().replace("samples = 100", "samples = 100\nsampels = 3");
    let e = Profile::from_toml(&text, ProfileOrigin::File("bad.toml".into())).unwrap_err();
    assert!(e.message.contains("sampels"), "{}", e.message);
    let (line, _) = line_col(&text, e.span.unwrap().start);
    assert!(
        text.lines()
            .nth(line - 1)
            .unwrap()
            .starts_with("sampels = 3")
    );
}

#[test]
fn infeasible_profile_names_the_rule_and_the_numbers() {
    // h_d >= P_pl,z leaves P5z no room.
    let text = m3f_text().replace("detachment_height_m = 0.009", "detachment_height_m = 0.07");
    let e = Profile::from_toml(&text, ProfileOrigin::File("bad.toml".into())).unwrap_err();
    assert!(
        e.message.contains("P5z")
            && e.message.contains("h_d")
            && e.message.contains("0.07")
            && e.message.contains("0.064"),
        "{}",
        e.message
    );
    let span = e.span.unwrap();
    assert!(text[span].starts_with("{ lower = \"h_d\""));
}

#[test]
fn expression_errors_point_into_the_expression() {
    let text = m3f_text().replace("lower = \"max(P5x, l_f)\"", "lower = \"max(P5x, l_ff)\"");
    let e = Profile::from_toml(&text, ProfileOrigin::File("bad.toml".into())).unwrap_err();
    assert!(
        e.message.contains("variables.P10x.lower") && e.message.contains("l_ff"),
        "{}",
        e.message
    );
    assert_eq!(&text[e.span.unwrap()], "l_ff");
}

#[test]
fn structural_policy_errors() {
    let missing = m3f_text().replace("P12z = { lower = \"P15z\", upper = \"P_pl_z\", rule = \"arc adhesion: P15z < P12z < P_pl,z\" }\n", "");
    let e = Profile::from_toml(&missing, ProfileOrigin::File("x".into())).unwrap_err();
    assert!(
        e.message.contains("P12z") && e.message.contains("missing"),
        "{}",
        e.message
    );

    let cyc = m3f_text().replace("P5x = { lower = \"l_d\"", "P5x = { lower = \"P3x\"");
    let e = Profile::from_toml(&cyc, ProfileOrigin::File("x".into())).unwrap_err();
    assert!(
        e.message.contains("cycle") && e.message.contains("P3x") && e.message.contains("P5x"),
        "{}",
        e.message
    );

    let both = m3f_text().replace(
        "P12z = { lower = \"P15z\"",
        "P12z = { fixed = 0.0, lower = \"P15z\"",
    );
    assert!(
        Profile::from_toml(&both, ProfileOrigin::File("x".into()))
            .unwrap_err()
            .message
            .contains("exactly one")
    );

    let alpha = m3f_text().replace("alpha = 0.9", "alpha = 1.0");
    assert!(
        Profile::from_toml(&alpha, ProfileOrigin::File("x".into()))
            .unwrap_err()
            .message
            .contains("(0, 1)")
    );

    let obj = m3f_text().replace("\"f_s5\"]", "\"f_s9\"]");
    assert!(
        Profile::from_toml(&obj, ProfileOrigin::File("x".into()))
            .unwrap_err()
            .message
            .contains("f_s9")
    );

    let leg = m3f_text().replace("source = \"given\"", "source = \"leg\"");
    assert!(
        Profile::from_toml(&leg, ProfileOrigin::File("x".into()))
            .unwrap_err()
            .message
            .contains("leg model")
    );

    let nan = m3f_text().replace("duration_s = 1.0", "duration_s = nan");
    assert!(Profile::from_toml(&nan, ProfileOrigin::File("x".into())).is_err());
}

#[test]
fn constants_can_build_on_each_other() {
    let text = m3f_text()
        .replace(
            "[variables]",
            "[constants]\nmargin = \"2 * half\"\nhalf = 0.001\n\n[variables]",
        )
        .replace(
            "P5x = { lower = \"l_d\"",
            "P5x = { lower = \"l_d + margin\"",
        );
    let p = Profile::from_toml(&text, ProfileOrigin::File("x".into())).unwrap();
    assert_eq!(p.policy.constant("margin"), Some(0.002));
    assert!((p.policy.decode(&[0.0; 12]).unwrap().0[2] - 0.0065).abs() < 1e-15);
}

#[test]
fn climbable_set_is_seeded_feasible_and_reports_rejections() {
    let p = m3f();
    let a = sample_climbable(&p, 50, 7, 100_000).unwrap();
    let b = sample_climbable(&p, 50, 7, 100_000).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.trajectories.len(), 50);
    assert_eq!(a.draws, a.rejected + 50);
    let c = sample_climbable(&p, 50, 8, 100_000).unwrap();
    assert_ne!(a.trajectories[0].decision, c.trajectories[0].decision);
    for t in &a.trajectories {
        let tr = p.trajectory(&t.decision).unwrap();
        let (_, cv) = p.check(&tr).unwrap();
        assert!(cv.is_feasible());
    }
    let total_violations: usize = a.rejections_by_rule.iter().map(|(_, c)| c).sum();
    assert!(total_violations >= a.rejected);
    // MST-Q too.
    let q = sample_climbable(&mstq(), 20, 1, 100_000).unwrap();
    assert_eq!(q.trajectories.len(), 20);
}

#[test]
fn exhausted_budget_is_an_error_naming_the_top_rule() {
    let text = m3f_text().replace("velocity_mps = [0.80, 0.77]", "velocity_mps = [0.01, 0.01]");
    let p = Profile::from_toml(&text, ProfileOrigin::File("x".into())).unwrap();
    let e = sample_climbable(&p, 5, 1, 200).unwrap_err();
    assert!(e.to_string().contains("velocity_limit"), "{e}");
}

#[test]
fn analytic_baselines_break_mstq_vertical_detachment_but_not_m3f_box() {
    use ftfof_core::{Baseline, BaselineKind};
    let q = mstq();
    let m = m3f();
    for kind in BaselineKind::ALL {
        let b = Baseline::new(kind, q.start, q.landing, 0.03, 1.0).unwrap();
        let s = b.sample(q.samples).unwrap();
        let mut cv = ConstraintValues::default();
        q.constraints
            .evaluate_samples_into(&s, None, &mut cv)
            .unwrap();
        let names = q.constraints.inequality_names();
        let k = names
            .iter()
            .position(|n| n == "detachment_corridor.x")
            .unwrap();
        assert!(cv.g[k] > 0.0, "{kind:?} should move forward below h_d");
        assert!(!cv.is_feasible());

        let b = Baseline::new(kind, m.start, m.landing, 0.05, 1.0).unwrap();
        let s = b.sample(m.samples).unwrap();
        m.constraints
            .evaluate_samples_into(&s, None, &mut cv)
            .unwrap();
        assert!(cv.is_feasible(), "{kind:?} on MST-M3F: {:?}", cv);
    }
}

#[test]
fn violated_names_the_broken_constraints() {
    let p = m3f();
    let names = p.constraints.names();
    assert_eq!(names.last().unwrap(), "no_bending");
    let mut cv = ConstraintValues {
        g: vec![-1.0; names.len() - 1],
        h: vec![0.0],
    };
    assert!(p.constraints.violated(&cv).is_empty());
    cv.g[3] = 1e-9;
    cv.h[0] = 0.1;
    assert_eq!(
        p.constraints.violated(&cv),
        vec![names[3].clone(), "no_bending".to_string()]
    );
}

#[test]
fn a_bound_that_evaluates_to_nan_is_named_with_its_inputs() {
    let text = m3f_text().replace(
        "P3z = { lower = \"P5z / P5x * P3x\"",
        "P3z = { lower = \"sqrt(P5z - 1)\"",
    );
    let e = Profile::from_toml(&text, ProfileOrigin::File("x".into())).unwrap_err();
    assert!(
        e.message.contains("P3z")
            && e.message.contains("sqrt(P5z - 1)")
            && e.message.contains("NaN")
            && e.message.contains("P5z ="),
        "{}",
        e.message
    );
}

#[test]
fn a_sample_grid_too_large_for_memory_is_refused_at_load() {
    let text = builtin_text("mst-m3f").unwrap();
    let bad = text.replacen("samples = 100", "samples = 1000000000000", 1);
    assert_ne!(bad, text);
    let e = Profile::from_toml(&bad, ProfileOrigin::File("big.toml".into())).unwrap_err();
    assert!(
        e.message
            .contains("trajectory.samples must be at most 100000")
            && e.message.contains("got 1000000000000"),
        "{}",
        e.message
    );
    let span = e.span.clone().unwrap();
    assert_eq!(&bad[span], "1000000000000");
}

#[test]
fn uncertainty_section_defaults_and_checks() {
    let p = m3f();
    assert_eq!(p.uncertainty.kappa, 1.0);
    assert_eq!(p.uncertainty.max_data_distance_m, None);
    // The failure guard is on by default (where the data hold failures), off only when asked.
    assert_eq!(p.uncertainty.failure_guard, None);
    assert!(p.uncertainty.failure_guard_wanted());
    let text = m3f_text().replace(
        "kappa = 1.0",
        "kappa = 2.5\nmax_data_distance_m = 0.004\nfailure_guard = true",
    );
    let p = Profile::from_toml(&text, ProfileOrigin::File("u.toml".into())).unwrap();
    assert_eq!(p.uncertainty.failure_guard, Some(true));
    let off = m3f_text().replace("kappa = 1.0", "kappa = 1.0\nfailure_guard = false");
    let off = Profile::from_toml(&off, ProfileOrigin::File("u.toml".into())).unwrap();
    assert!(!off.uncertainty.failure_guard_wanted());
    assert_eq!(p.uncertainty.kappa, 2.5);
    assert_eq!(p.uncertainty.max_data_distance_m, Some(0.004));
    for (bad, needle) in [
        (
            "kappa = -1.0",
            "uncertainty.kappa must be finite and ≥ 0, got -1",
        ),
        (
            "kappa = nan",
            "uncertainty.kappa must be finite and ≥ 0, got NaN",
        ),
        (
            "max_data_distance_m = 0.0",
            "uncertainty.max_data_distance_m must be finite and > 0",
        ),
    ] {
        let text = m3f_text().replace("kappa = 1.0", bad);
        let e = Profile::from_toml(&text, ProfileOrigin::File("u.toml".into())).unwrap_err();
        assert!(e.message.contains(needle), "{}", e.message);
        let (line, _) = line_col(&text, e.span.unwrap().start);
        assert_eq!(text.lines().nth(line - 1).unwrap(), bad);
    }
}

/// The built-in profiles' fixed reference lift is the apex of the paper's optimum of that robot
/// (63.98 mm for MST-M3F, which the issue rounds to the paper's 64 mm; 22.88 mm for MST-Q,
/// computed by hand from its control points with the C2 swing points P6..P9).
#[test]
fn builtin_reference_lift_is_the_apex_of_the_papers_optimum() {
    for (p, mm, expected_m) in [(m3f(), M3F_OPT_MM, 0.064), (mstq(), MSTQ_OPT_MM, 0.0229)] {
        assert_eq!(p.compare.reference_lift_m, Some(expected_m), "{}", p.name);
        let t = p.trajectory(&DecisionVector::from_mm(mm)).unwrap();
        let apex = t.sample(20_001).unwrap().max_z() - p.start.z;
        assert!(
            (apex - expected_m).abs() < 0.1e-3,
            "{}: apex {apex} m vs reference lift {expected_m} m",
            p.name
        );
    }
}

#[test]
fn compare_section_is_optional_and_checked() {
    let text = m3f_text().replace("reference_lift_m = 0.064\n", "");
    let p = Profile::from_toml(&text, ProfileOrigin::File("c.toml".into())).unwrap();
    assert_eq!(p.compare.reference_lift_m, None);
    for bad in ["reference_lift_m = -0.01", "reference_lift_m = nan"] {
        let text = m3f_text().replace("reference_lift_m = 0.064", bad);
        let e = Profile::from_toml(&text, ProfileOrigin::File("c.toml".into())).unwrap_err();
        assert!(
            e.message
                .contains("compare.reference_lift_m must be finite and > 0 m"),
            "{}",
            e.message
        );
        let (line, _) = line_col(&text, e.span.unwrap().start);
        assert_eq!(text.lines().nth(line - 1).unwrap(), bad);
    }
    let text = m3f_text().replace("reference_lift_m = 0.064", "lift = 0.05");
    let e = Profile::from_toml(&text, ProfileOrigin::File("c.toml".into())).unwrap_err();
    assert!(e.message.contains("lift"), "{}", e.message);
}
