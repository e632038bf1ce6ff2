//! The `joint_limits` curve constraint: on by default with a `[leg]`, its names and values, the
//! sampler rejecting by it, and agreement with the export's joint-space mapping at 1 kHz.

use ftfof_core::{FootCurve, N_DECISION, Samples};
use ftfof_kin::{CartesianSample, IkOptions, to_joint_space};
use ftfof_profile::{
    JOINT_TRACK_FAILED_G, Profile, ProfileOrigin, builtin, builtin_text, sample_climbable,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn m3f_with(replace: &str, by: &str) -> String {
    let t = builtin_text("mst-m3f").unwrap();
    assert!(t.contains(replace), "`{replace}` is in the built-in text");
    t.replacen(replace, by, 1)
}

fn load(text: &str) -> Result<Profile, ftfof_profile::ProfileError> {
    Profile::from_toml(text, ProfileOrigin::File("x.toml".into()))
}

/// The export's check: the trajectory at `rate_hz` through `to_joint_space` from the stance.
fn export_violations(p: &Profile, tr: &impl FootCurve, rate_hz: f64) -> Option<usize> {
    let leg = p.leg.as_ref().unwrap();
    let n = (tr.duration() * rate_hz).round() as usize;
    let cart: Vec<CartesianSample> = (0..=n)
        .map(|k| {
            let t = tr.duration() * k as f64 / n as f64;
            let s = tr.state(t);
            CartesianSample {
                t,
                position: [s.position.x, s.position.y, s.position.z],
                velocity: [s.velocity.x, s.velocity.y, s.velocity.z],
                acceleration: [s.acceleration.x, s.acceleration.y, s.acceleration.z],
            }
        })
        .collect();
    to_joint_space(
        &leg.chain,
        &leg.frame,
        &cart,
        Some(&leg.stance_joints),
        &IkOptions::default(),
    )
    .ok()
    .map(|jt| jt.violations.len())
}

#[test]
fn a_profile_with_a_leg_has_the_joint_constraint_and_one_without_has_not() {
    let m3f = builtin("mst-m3f").unwrap();
    let names = m3f.constraints.inequality_names();
    assert!(
        names.ends_with(&["joint_limits.position".into(), "joint_limits.rate".into()]),
        "{names:?}"
    );
    let q = builtin("mst-q").unwrap();
    assert!(q.leg.is_none());
    assert!(q.constraints.joint_limits.is_none());
    assert!(
        !q.constraints
            .names()
            .iter()
            .any(|n| n.starts_with("joint_limits")),
    );
    // Switched off explicitly.
    let off = load(&m3f_with("joint_limits = true", "joint_limits = false")).unwrap();
    assert!(off.constraints.joint_limits.is_none());
    assert_eq!(off.constraints.inequality_names().len(), names.len() - 2);
    // The template sets it explicitly; without the key it is on all the same.
    let default = load(&m3f_with("joint_limits = true\n", "")).unwrap();
    assert_eq!(default.constraints, m3f.constraints);
}

#[test]
fn joint_limits_without_a_leg_or_not_a_bool_is_a_located_error() {
    let q = builtin_text("mst-q").unwrap();
    assert!(q.contains("[constraints]\n"));
    let text = q.replacen("[constraints]\n", "[constraints]\njoint_limits = true\n", 1);
    let e = load(&text).unwrap_err();
    assert!(
        e.message.contains("joint_limits = true needs a [leg]"),
        "{e:?}"
    );
    assert_eq!(e.span.map(|r| &text[r]), Some("true"));
    // Off without a leg is allowed (and changes nothing).
    let text = q.replacen(
        "[constraints]\n",
        "[constraints]\njoint_limits = false\n",
        1,
    );
    assert!(load(&text).unwrap().constraints.joint_limits.is_none());
    // A wrong type names the key at its place.
    let text = m3f_with("joint_limits = true", "joint_limits = 1");
    let e = load(&text).unwrap_err();
    assert!(e.span.is_some(), "{e:?}");
    let line = text[..e.span.clone().unwrap().start].lines().count();
    assert!(
        text.lines().nth(line - 1).unwrap().contains("joint_limits"),
        "{e:?} at line {line}"
    );
}

/// Draws from the unit cube until `want` trajectories meet every curve constraint except the
/// joint ones, and returns the joint values and the trajectory of each.
fn near_climbable(p: &Profile, want: usize, seed: u64) -> Vec<([f64; 2], impl FootCurve)> {
    let names = p.constraints.inequality_names();
    let jp = names
        .iter()
        .position(|n| n == "joint_limits.position")
        .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    let mut s = Samples::default();
    while out.len() < want {
        let u: [f64; N_DECISION] = std::array::from_fn(|_| rng.random::<f64>());
        let (_, tr) = p.decode_trajectory(&u).unwrap();
        tr.sample_into(p.samples, &mut s).unwrap();
        let cv = p.constraints.evaluate(&tr, &s).unwrap();
        let others_ok =
            cv.g.iter()
                .enumerate()
                .all(|(i, g)| i == jp || i == jp + 1 || *g <= 0.0)
                && cv.h.iter().all(|h| *h == 0.0);
        if others_ok {
            out.push(([cv.g[jp], cv.g[jp + 1]], tr));
        }
    }
    out
}

/// Feasible under the constraint ⇒ the export at 1 kHz (and 4 kHz) finds no violation; the
/// constraint fires on curves whose export fails.
fn check_agreement(p: &Profile, seed: u64) -> (usize, usize) {
    let (mut feasible, mut fired) = (0, 0);
    for (g, tr) in near_climbable(p, 30, seed) {
        let ok = g[0] <= 0.0 && g[1] <= 0.0;
        let v = export_violations(p, &tr, 1000.0);
        if ok {
            feasible += 1;
            assert_eq!(v, Some(0), "g = {g:?} but the export breaks limits");
            if feasible <= 3 {
                assert_eq!(export_violations(p, &tr, 4000.0), Some(0), "g = {g:?}");
            }
        } else if v.is_none_or(|n| n > 0) {
            fired += 1;
        }
        // Beyond the margins, the constraint and the export agree both ways.
        if g[1] > 0.01 && g[1] < JOINT_TRACK_FAILED_G {
            assert!(v.is_none_or(|n| n > 0), "g = {g:?} but the export is clean");
        }
    }
    (feasible, fired)
}

#[test]
fn a_curve_feasible_under_joint_limits_exports_and_the_constraint_fires_when_it_does_not() {
    let m3f = builtin("mst-m3f").unwrap();
    let (feasible, fired) = check_agreement(&m3f, 3);
    assert!(
        feasible > 5 && fired > 0,
        "feasible {feasible}, fired {fired}"
    );
    // The custom-leg case of issue 14: a 40 mm pad, and a slower knee.
    let custom = load(
        &m3f_with("pad_length_m = 0.050", "pad_length_m = 0.040").replacen(
            "label = ",
            "overrides.knee_pitch = { vmax = 5.5 }\nlabel = ",
            1,
        ),
    )
    .unwrap();
    let (feasible, fired) = check_agreement(&custom, 4);
    assert!(
        feasible > 2 && fired > 0,
        "feasible {feasible}, fired {fired}"
    );
}

#[test]
fn the_sampler_rejects_by_joint_limits() {
    // A slow hip makes the joint constraint bind often.
    let text = m3f_with("label = ", "overrides.hip_pitch = { vmax = 4.0 }\nlabel = ");
    let p = load(&text).unwrap();
    let set = sample_climbable(&p, 8, 1, 100_000).unwrap();
    let count = |rule: &str| {
        set.rejections_by_rule
            .iter()
            .find(|(n, _)| n == rule)
            .map(|(_, c)| *c)
            .unwrap()
    };
    assert!(
        count("joint_limits.rate") > 0,
        "{:?}",
        set.rejections_by_rule
    );
    let mut s = Samples::default();
    for t in &set.trajectories {
        let tr = p.trajectory(&t.decision).unwrap();
        tr.sample_into(p.samples, &mut s).unwrap();
        let check = p.constraints.joint_limits.as_ref().unwrap();
        let g = check.values(&s);
        assert!(g[0] <= 0.0 && g[1] <= 0.0, "{g:?}");
        assert_eq!(export_violations(&p, &tr, 1000.0), Some(0));
    }
}

#[test]
fn a_curve_out_of_the_legs_reach_gets_the_failure_value() {
    let p = builtin("mst-m3f").unwrap();
    let check = p.constraints.joint_limits.as_ref().unwrap();
    let (_, tr) = p.decode_trajectory(&[0.5; N_DECISION]).unwrap();
    let mut s = Samples::default();
    tr.sample_into(p.samples, &mut s).unwrap();
    // Lift the curve 0.3 m off the wall: beyond the 0.215 m leg.
    for q in &mut s.position[1..] {
        q.z += 0.3;
    }
    assert_eq!(check.values(&s), [JOINT_TRACK_FAILED_G; 2]);
}
