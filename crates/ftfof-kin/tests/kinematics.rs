//! FK, Jacobian, J̇q̇, IK, URDF parsing, limits and joint-space mapping of the illustrative
//! MST-M3F leg, built three ways (DH rows, link table, URDF) that must agree.

use ftfof_kin::illustrative::{self, LINK_LENGTHS_M, STANCE_FOOT_M};
use ftfof_kin::{
    CartesianSample, IkOptions, JointOverride, KinError, LegModel, LimitKind, LimitOptions,
    LinkRow, SerialChain, TrajectoryFrame, UrdfChainSpec, foot_limits, to_joint_space,
};
use nalgebra::Vector3;

/// Deterministic xorshift64* in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn in_box(&mut self, leg: &SerialChain) -> Vec<f64> {
        leg.joints()
            .iter()
            .map(|j| j.lower + self.next() * (j.upper - j.lower))
            .collect()
    }
}

fn dh() -> SerialChain {
    SerialChain::from_dh(&illustrative::dh_rows()).unwrap()
}

fn urdf() -> SerialChain {
    SerialChain::from_urdf_str(
        illustrative::URDF,
        "mst_m3f_leg.urdf",
        &UrdfChainSpec {
            foot: "foot",
            base: Some("base_link"),
            overrides: vec![],
        },
    )
    .unwrap()
}

fn links() -> SerialChain {
    let row = |name: &str, xyz: [f64; 3], axis: [f64; 3], lower, upper, vmax| LinkRow {
        name: name.into(),
        kind: ftfof_kin::JointKind::Revolute,
        xyz,
        rpy: [0.0; 3],
        axis,
        lower,
        upper,
        vmax,
    };
    SerialChain::from_links(
        &[
            row("hip_yaw", [0.0; 3], [0.0, 0.0, 1.0], -0.8, 2.6, 7.3),
            row(
                "hip_pitch",
                [0.05, 0.0, 0.0],
                [0.0, -1.0, 0.0],
                -0.5,
                2.4,
                6.8,
            ),
            row(
                "knee_pitch",
                [0.059, 0.0, 0.0],
                [0.0, -1.0, 0.0],
                -2.9,
                0.0,
                6.8,
            ),
        ],
        [0.106, 0.0, 0.0],
    )
    .unwrap()
}

/// The closed form of physics-model.md §5 (yaw-pitch-pitch, cumulative pitch, x = r cos θ1).
fn closed_form(q: &[f64]) -> Vector3<f64> {
    let [l1, l2, l3] = LINK_LENGTHS_M;
    let r = l1 + l2 * q[1].cos() + l3 * (q[1] + q[2]).cos();
    Vector3::new(
        r * q[0].cos(),
        r * q[0].sin(),
        l2 * q[1].sin() + l3 * (q[1] + q[2]).sin(),
    )
}

fn frame() -> TrajectoryFrame {
    TrajectoryFrame {
        stance_foot_m: STANCE_FOOT_M,
        start_m: [0.0; 3],
    }
}

#[test]
fn dh_urdf_and_link_table_agree_to_1e12_and_match_the_closed_form() {
    let (a, b, c) = (dh(), urdf(), links());
    assert_eq!(a.joint_names(), b.joint_names());
    assert_eq!(a.joints(), b.joints());
    let mut rng = Rng(0x1234_5678);
    for _ in 0..500 {
        let q = rng.in_box(&a);
        let qd: Vec<f64> = (0..3).map(|_| 20.0 * rng.next() - 10.0).collect();
        let (ka, kb, kc) = (
            a.kinematics(&q).unwrap(),
            b.kinematics(&q).unwrap(),
            c.kinematics(&q).unwrap(),
        );
        assert!((ka.position - kb.position).amax() < 1e-12, "{q:?}");
        assert!((ka.position - kc.position).amax() < 1e-12);
        assert!((ka.position - closed_form(&q)).amax() < 1e-12);
        assert!((&ka.jacobian - &kb.jacobian).amax() < 1e-12);
        assert!((&ka.jacobian - &kc.jacobian).amax() < 1e-12);
        let (ba, bb) = (
            a.jacobian_dot_times_rate(&q, &qd).unwrap(),
            b.jacobian_dot_times_rate(&q, &qd).unwrap(),
        );
        assert!((ba - bb).amax() < 1e-12);
    }
}

#[test]
fn jacobian_and_jdot_qdot_match_finite_differences() {
    let mut rng = Rng(42);
    for leg in [dh(), urdf()] {
        for _ in 0..200 {
            let q = rng.in_box(&leg);
            let k = leg.kinematics(&q).unwrap();
            let h = 1e-6;
            for i in 0..3 {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[i] += h;
                qm[i] -= h;
                let fd = (leg.forward(&qp).unwrap() - leg.forward(&qm).unwrap()) / (2.0 * h);
                let col = k.jacobian.column(i).into_owned();
                assert!(
                    (fd - col).amax() < 1e-9,
                    "column {i} at {q:?}: {fd} vs {col}"
                );
            }
            // J̇q̇ = d/ds [J(q + s q̇)] q̇ at s = 0.
            let qd: Vec<f64> = (0..3).map(|_| 14.0 * rng.next() - 7.0).collect();
            let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
            let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
            let jp = leg.kinematics(&qp).unwrap().jacobian;
            let jm = leg.kinematics(&qm).unwrap().jacobian;
            let qdv = nalgebra::DVector::from_column_slice(&qd);
            let fd = (jp - jm) / (2.0 * h) * qdv;
            let an = leg.jacobian_dot_times_rate(&q, &qd).unwrap();
            assert!(
                (Vector3::new(fd[0], fd[1], fd[2]) - an).amax() < 1e-6,
                "{fd} vs {an}"
            );
        }
    }
}

#[test]
fn paper_velocity_configuration_gives_the_paper_velocity() {
    let q = [-0.506, 1.573, -2.412];
    let qd = nalgebra::DVector::from_column_slice(&[7.3, 6.8, 6.8]);
    for leg in [dh(), urdf()] {
        let v = leg.kinematics(&q).unwrap().jacobian * &qd;
        assert!((v[0] / 1.012 - 1.0).abs() < 0.05, "v_x = {}", v[0]);
        assert!((v[2] / 0.961 - 1.0).abs() < 0.05, "v_z = {}", v[2]);
    }
}

#[test]
fn ik_round_trip_across_the_workspace() {
    let leg = dh();
    let mut rng = Rng(7);
    let opts = IkOptions::default();
    for _ in 0..300 {
        let q = rng.in_box(&leg);
        let p = leg.forward(&q).unwrap();
        let sol = leg.inverse(p, &[], &opts).unwrap();
        let back = leg.forward(&sol.joints).unwrap();
        assert!(
            (back - p).norm() < 1e-9,
            "{q:?}: residual {}",
            (back - p).norm()
        );
        for (j, v) in leg.joints().iter().zip(&sol.joints) {
            assert!(j.contains(*v, 0.0), "{} = {v} outside limits", j.name);
        }
    }
}

#[test]
fn ik_reports_an_unreachable_point_with_its_residual() {
    let leg = urdf();
    let err = leg
        .inverse(Vector3::new(0.5, 0.0, 0.0), &[], &IkOptions::default())
        .unwrap_err();
    let KinError::Unreachable {
        residual_m, seeds, ..
    } = &err
    else {
        panic!("expected Unreachable, got {err:?}");
    };
    // Full reach is 0.215 m, so the best is at least 0.285 m away.
    assert!(*residual_m > 0.28 && *residual_m < 0.29, "{residual_m}");
    assert_eq!(*seeds, 1 + 8 + 27);
    let msg = err.to_string();
    assert!(
        msg.contains("not reachable") && msg.contains("residual"),
        "{msg}"
    );
    // Reachable without the yaw limit but not with it: behind the leg at y = 0.
    let err = leg
        .inverse(Vector3::new(-0.15, 0.0, 0.0), &[], &IkOptions::default())
        .unwrap_err();
    assert!(matches!(err, KinError::Unreachable { .. }), "{err:?}");
}

#[test]
fn stance_foot_is_reachable() {
    let leg = dh();
    let sol = leg
        .inverse(Vector3::from(STANCE_FOOT_M), &[], &IkOptions::default())
        .unwrap();
    assert!(sol.residual_m < 1e-9);
}

fn urdf_err(text: &str, foot: &str, overrides: Vec<(&str, JointOverride)>) -> KinError {
    SerialChain::from_urdf_str(
        text,
        "leg.urdf",
        &UrdfChainSpec {
            foot,
            base: None,
            overrides,
        },
    )
    .unwrap_err()
}

#[test]
fn urdf_wrong_foot_or_base_lists_the_links() {
    let e = urdf_err(illustrative::URDF, "toe", vec![]);
    let msg = e.to_string();
    assert!(
        msg.contains("foot link `toe`") && msg.contains("base_link, coxa, femur, tibia, foot"),
        "{msg}"
    );
    let e = SerialChain::from_urdf_str(
        illustrative::URDF,
        "leg.urdf",
        &UrdfChainSpec {
            foot: "foot",
            base: Some("body"),
            overrides: vec![],
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("base link `body`"), "{e}");
    // A base below the foot.
    let e = SerialChain::from_urdf_str(
        illustrative::URDF,
        "leg.urdf",
        &UrdfChainSpec {
            foot: "coxa",
            base: Some("femur"),
            overrides: vec![],
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("not below base link `femur`"), "{e}");
}

#[test]
fn urdf_missing_limit_is_a_clear_error_and_an_override_fixes_it() {
    let text = illustrative::URDF.replace(
        r#"<limit lower="-2.9" upper="0.0" velocity="6.8" effort="1.0"/>"#,
        "",
    );
    assert_ne!(text, illustrative::URDF);
    let e = urdf_err(&text, "foot", vec![]);
    let msg = e.to_string();
    assert!(
        msg.contains("knee_pitch") && msg.contains("<limit lower/upper>"),
        "{msg}"
    );
    // Position limits overridden, velocity still missing.
    let pos = JointOverride {
        lower: Some(-2.9),
        upper: Some(0.0),
        vmax: None,
    };
    let e = urdf_err(&text, "foot", vec![("knee_pitch", pos)]);
    assert!(e.to_string().contains("<limit velocity>"), "{e}");
    let full = JointOverride {
        vmax: Some(6.8),
        ..pos
    };
    let leg = SerialChain::from_urdf_str(
        &text,
        "leg.urdf",
        &UrdfChainSpec {
            foot: "foot",
            base: None,
            overrides: vec![("knee_pitch", full)],
        },
    )
    .unwrap();
    assert_eq!(leg.joints(), dh().joints());
    // Unknown override name.
    let e = urdf_err(illustrative::URDF, "foot", vec![("ankle", full)]);
    assert!(
        e.to_string()
            .contains("no joint `ankle` in the chain; joints: hip_yaw, hip_pitch, knee_pitch"),
        "{e}"
    );
}

#[test]
fn urdf_unknown_or_unsupported_joint_type_is_a_clear_error() {
    let text = illustrative::URDF.replace(
        r#"<joint name="hip_pitch" type="revolute">"#,
        r#"<joint name="hip_pitch" type="rotary">"#,
    );
    let e = urdf_err(&text, "foot", vec![]);
    assert!(
        matches!(&e, KinError::UnsupportedJointType { joint, kind } if joint == "hip_pitch" && kind == "rotary"),
        "{e:?}"
    );
    let text = illustrative::URDF.replace(
        r#"<joint name="knee_pitch" type="revolute">"#,
        r#"<joint name="knee_pitch" type="floating">"#,
    );
    let e = urdf_err(&text, "foot", vec![]);
    assert!(e.to_string().contains("`floating`"), "{e}");
    // A continuous joint needs position limits from the profile.
    let text = illustrative::URDF.replace(
        r#"<joint name="hip_yaw" type="revolute">"#,
        r#"<joint name="hip_yaw" type="continuous">"#,
    );
    let e = urdf_err(&text, "foot", vec![]);
    assert!(
        e.to_string()
            .contains("continuous joint has no position limits"),
        "{e}"
    );
    // Not XML at all.
    let e = urdf_err("<robot", "foot", vec![]);
    assert!(matches!(e, KinError::Urdf { .. }), "{e:?}");
}

#[test]
fn limits_of_the_illustrative_leg() {
    let leg = dh();
    let r = foot_limits(&leg, &frame(), &LimitOptions::default()).unwrap();
    assert_eq!(r.grid_per_joint, 32);
    // The paper's velocity configuration is feasible (z <= x), so V_pl,x >= its |v_x|.
    let paper = [-0.506, 1.573, -2.412];
    let p = frame().to_trajectory(leg.forward(&paper).unwrap());
    assert!(p.z <= p.x);
    assert!(r.velocity_x.raw >= 1.012 * 0.95, "{}", r.velocity_x.raw);
    assert!(r.velocity_z.raw >= 0.961 * 0.95, "{}", r.velocity_z.raw);
    // Same order: at most the sum of |J| bounds with full reach (0.215 m) on every joint.
    assert!(r.velocity_x.raw < 0.215 * (7.3 + 6.8 + 6.8));
    // Safety factors and attaining configurations.
    assert_eq!(r.position_x.limit, r.position_x.raw * 0.85);
    assert_eq!(r.velocity_z.limit, r.velocity_z.raw * 0.80);
    for a in [&r.position_x, &r.position_z, &r.velocity_x, &r.velocity_z] {
        for (j, v) in leg.joints().iter().zip(&a.joints) {
            assert!(j.contains(*v, 0.0));
        }
        let p = frame().to_trajectory(leg.forward(&a.joints).unwrap());
        assert!(p.z - p.x <= 0.0);
        assert!((p - Vector3::from(a.foot_m)).amax() < 1e-15);
    }
    let jac = leg.kinematics(&r.velocity_x.joints).unwrap().jacobian;
    let qd = nalgebra::DVector::from_vec(r.velocity_x.joint_rates.clone().unwrap());
    assert!(((jac * qd)[0].abs() - r.velocity_x.raw).abs() < 1e-12);
    // Full stretch forward (r = 0.215 m at yaw 0, z = 0) is feasible: P_pl,x = 0.215 + 0.096.
    assert!(
        (r.position_x.raw - (0.215 + 0.096)).abs() < 1e-9,
        "{}",
        r.position_x.raw
    );
    // P_pl,z analytically: with yaw 0 the constraint z <= x reads w <= u + 0.091 for the planar
    // reach (u, w) of the two pitch links (radius <= 0.165 m); the maximum is where that line
    // meets the full-stretch circle (knee at its 0 rad limit).
    let (rr, c) = (0.165f64, 0.091f64);
    let u = (-c + (2.0 * rr * rr - c * c).sqrt()) / 2.0;
    let w_max = u + c;
    assert!(
        (r.position_z.raw - (w_max + 0.055)).abs() < 1e-7,
        "{} vs {}",
        r.position_z.raw,
        w_max + 0.055
    );
    // No random feasible configuration beats the reported maxima.
    let mut rng = Rng(99);
    for _ in 0..20_000 {
        let q = rng.in_box(&leg);
        let k = leg.kinematics(&q).unwrap();
        let p = frame().to_trajectory(k.position);
        if p.z > p.x {
            continue;
        }
        let rates = [7.3, 6.8, 6.8];
        let vx: f64 = (0..3).map(|i| k.jacobian[(0, i)].abs() * rates[i]).sum();
        let vz: f64 = (0..3).map(|i| k.jacobian[(2, i)].abs() * rates[i]).sum();
        assert!(p.x <= r.position_x.raw + 1e-12);
        assert!(p.z <= r.position_z.raw + 1e-12);
        assert!(
            vx <= r.velocity_x.raw + 1e-12,
            "{q:?}: {vx} > {}",
            r.velocity_x.raw
        );
        assert!(
            vz <= r.velocity_z.raw + 1e-12,
            "{q:?}: {vz} > {}",
            r.velocity_z.raw
        );
    }
}

#[test]
fn limits_fail_when_no_configuration_meets_z_le_x() {
    // A stance foot far ahead: every reachable point has x < 0 < z in the trajectory frame.
    let f = TrajectoryFrame {
        stance_foot_m: [1.0, 0.0, -1.0],
        start_m: [0.0; 3],
    };
    let e = foot_limits(&dh(), &f, &LimitOptions::default()).unwrap_err();
    assert!(
        matches!(e, KinError::NoFeasibleConfiguration { .. }),
        "{e:?}"
    );
}

#[test]
fn joint_space_is_consistent_with_the_foot_trajectory() {
    let leg = urdf();
    let f = frame();
    // A smooth arc from P0: p = (0.06 (1 − cos πt), 0, 0.03 sin πt), t in [0, 1].
    let pi = std::f64::consts::PI;
    let samples: Vec<CartesianSample> = (0..=200)
        .map(|i| {
            let t = i as f64 / 200.0;
            CartesianSample {
                t,
                position: [0.06 * (1.0 - (pi * t).cos()), 0.0, 0.03 * (pi * t).sin()],
                velocity: [0.06 * pi * (pi * t).sin(), 0.0, 0.03 * pi * (pi * t).cos()],
                acceleration: [
                    0.06 * pi * pi * (pi * t).cos(),
                    0.0,
                    -0.03 * pi * pi * (pi * t).sin(),
                ],
            }
        })
        .collect();
    let jt = to_joint_space(&leg, &f, &samples, None, &IkOptions::default()).unwrap();
    assert!(jt.violations.is_empty(), "{:?}", jt.violations);
    assert!(jt.max_ik_residual_m < 1e-9);
    for (s, j) in samples.iter().zip(&jt.samples) {
        let k = leg.kinematics(&j.positions).unwrap();
        let p = f.to_trajectory(k.position);
        assert!((p - Vector3::from(s.position)).amax() < 1e-9);
        let qd = nalgebra::DVector::from_column_slice(&j.velocities);
        let qdd = nalgebra::DVector::from_column_slice(&j.accelerations);
        let v = &k.jacobian * &qd;
        assert!((v - nalgebra::DVector::from_column_slice(&s.velocity)).amax() < 1e-9);
        let a = &k.jacobian * &qdd
            + leg
                .jacobian_dot_times_rate(&j.positions, &j.velocities)
                .unwrap();
        assert!((a - Vector3::from(s.acceleration)).amax() < 1e-9);
    }
    // Joint rates integrate to the joint positions (trapezoid, 200 steps).
    for i in 0..3 {
        let mut q = jt.samples[0].positions[i];
        for w in jt.samples.windows(2) {
            q += 0.5 * (w[0].velocities[i] + w[1].velocities[i]) * (w[1].t - w[0].t);
        }
        assert!((q - jt.samples[200].positions[i]).abs() < 1e-4, "joint {i}");
    }
    // The same arc ten times faster breaks the rate limits; the violation names the joint.
    let fast: Vec<CartesianSample> = samples
        .iter()
        .map(|s| CartesianSample {
            t: s.t / 10.0,
            velocity: s.velocity.map(|v| v * 10.0),
            acceleration: s.acceleration.map(|a| a * 100.0),
            ..*s
        })
        .collect();
    let jt = to_joint_space(&leg, &f, &fast, None, &IkOptions::default()).unwrap();
    let v = jt.violations.first().expect("rate violation");
    assert_eq!(v.kind, LimitKind::Rate);
    assert!(v.value.abs() > v.upper);
    assert!(v.to_string().contains(&format!("joint `{}` rate", v.joint)));
}

#[test]
fn joint_changes_the_rates_do_not_explain_are_reported() {
    let leg = dh();
    let f = frame();
    // Two samples 5 cm apart with zero velocity: the joints move, the rates say they should not.
    let s = |t: f64, x: f64| CartesianSample {
        t,
        position: [x, 0.0, 0.0],
        velocity: [0.0; 3],
        acceleration: [0.0; 3],
    };
    let e = to_joint_space(
        &leg,
        &f,
        &[s(0.0, 0.0), s(0.001, 0.05)],
        None,
        &IkOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e.source, KinError::BranchJump { .. }), "{e:?}");
    assert!(e.to_string().contains("at t = 0.001000 s"), "{e}");
}

#[test]
fn prismatic_and_tilted_joints_match_finite_differences() {
    use ftfof_kin::{DhRow, JointKind};
    let link = |name: &str, kind, xyz, rpy, axis: [f64; 3]| LinkRow {
        name: name.into(),
        kind,
        xyz,
        rpy,
        axis,
        lower: -1.0,
        upper: 1.0,
        vmax: 2.0,
    };
    let chain = SerialChain::from_links(
        &[
            link(
                "a",
                JointKind::Revolute,
                [0.0; 3],
                [0.1, -0.2, 0.3],
                [0.0, 0.0, 1.0],
            ),
            link(
                "b",
                JointKind::Prismatic,
                [0.05, 0.01, 0.0],
                [0.4, 0.0, -0.1],
                [1.0, 1.0, 0.0],
            ),
            link(
                "c",
                JointKind::Revolute,
                [0.02, 0.0, 0.03],
                [0.0, 0.5, 0.0],
                [0.0, 1.0, 0.2],
            ),
        ],
        [0.08, 0.0, -0.01],
    )
    .unwrap();
    let dh = SerialChain::from_dh(&[
        DhRow {
            name: "slide".into(),
            kind: JointKind::Prismatic,
            a: 0.03,
            alpha: 0.7,
            d: 0.02,
            offset: 0.01,
            lower: -0.1,
            upper: 0.1,
            vmax: 0.5,
        },
        DhRow {
            name: "turn".into(),
            kind: JointKind::Revolute,
            a: 0.1,
            alpha: -0.4,
            d: 0.01,
            offset: 0.3,
            lower: -2.0,
            upper: 2.0,
            vmax: 3.0,
        },
    ])
    .unwrap();
    // Standard DH by hand: p = (a1, 0, q1 + d1 + offset1) + Rx(α1)·(a2 cos θ, a2 sin θ, d2).
    for (q1, q2) in [(0.05f64, 0.4f64), (-0.07, -1.3)] {
        let th = q2 + 0.3;
        let v = [0.1 * th.cos(), 0.1 * th.sin(), 0.01];
        let (ca, sa) = (0.7f64.cos(), 0.7f64.sin());
        let want = Vector3::new(
            0.03 + v[0],
            v[1] * ca - v[2] * sa,
            q1 + 0.02 + 0.01 + v[1] * sa + v[2] * ca,
        );
        assert!((dh.forward(&[q1, q2]).unwrap() - want).amax() < 1e-15);
    }
    let mut rng = Rng(5);
    for leg in [chain, dh] {
        let n = leg.dof();
        for _ in 0..100 {
            let q = rng.in_box(&leg);
            let qd: Vec<f64> = (0..n).map(|_| 2.0 * rng.next() - 1.0).collect();
            let k = leg.kinematics(&q).unwrap();
            let h = 1e-6;
            for i in 0..n {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[i] += h;
                qm[i] -= h;
                let fd = (leg.forward(&qp).unwrap() - leg.forward(&qm).unwrap()) / (2.0 * h);
                assert!((fd - k.jacobian.column(i)).amax() < 1e-9);
            }
            let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
            let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
            let fd = (leg.kinematics(&qp).unwrap().jacobian
                - leg.kinematics(&qm).unwrap().jacobian)
                / (2.0 * h)
                * nalgebra::DVector::from_column_slice(&qd);
            let an = leg.jacobian_dot_times_rate(&q, &qd).unwrap();
            assert!(
                (Vector3::new(fd[0], fd[1], fd[2]) - an).amax() < 1e-7,
                "{fd} vs {an}"
            );
        }
    }
}

/// A URDF path that never ends (or a huge file) is refused after 16 MiB instead of exhausting
/// memory (found by the hostile-input corpus: `[leg] urdf = "/dev/zero"` got the process killed).
#[cfg(unix)]
#[test]
fn an_endless_urdf_file_is_refused_without_reading_it_whole() {
    let spec = UrdfChainSpec {
        foot: "foot",
        base: Some("base_link"),
        overrides: vec![],
    };
    let e = SerialChain::from_urdf_file(std::path::Path::new("/dev/zero"), &spec).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("/dev/zero") && msg.contains("larger than 16 MiB"),
        "{msg}"
    );
}
