//! The `[leg]` table: the built-in illustrative MST-M3F leg, `limits.source = "leg"`, URDF legs
//! relative to the profile file, and located errors.

use ftfof_kin::LegModel;
use ftfof_kin::nalgebra::Vector3;
use ftfof_profile::{LegSource, Profile, ProfileOrigin, builtin, builtin_text};
use std::path::PathBuf;

fn m3f_text() -> String {
    builtin_text("mst-m3f").unwrap().to_string()
}

/// The built-in MST-M3F text with `[limits]` switched to the leg.
fn leg_limits_text() -> String {
    let t = m3f_text();
    let mut out = String::new();
    for line in t.lines() {
        if line.starts_with("position_m")
            || line.starts_with("velocity_mps")
            || line.starts_with("raw_position_m")
            || line.starts_with("raw_velocity_mps")
        {
            continue;
        }
        out.push_str(&line.replace("source = \"given\"", "source = \"leg\""));
        out.push('\n');
    }
    assert!(out.contains("source = \"leg\""));
    out
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ftfof-profile-leg-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn err(text: &str) -> (String, Option<String>) {
    let e = Profile::from_toml(text, ProfileOrigin::File("x.toml".into())).unwrap_err();
    let at = e.span.clone().map(|r| text[r].to_string());
    (e.message, at)
}

#[test]
fn builtin_m3f_keeps_the_paper_limits_and_carries_the_illustrative_leg() {
    let p = builtin("mst-m3f").unwrap();
    assert_eq!(p.limits.position_m, [0.160, 0.064]);
    assert_eq!(p.limits.velocity_mps, [0.80, 0.77]);
    let leg = p.leg.as_ref().expect("[leg]");
    assert!(leg.label.contains("illustrative") && leg.label.contains("not the real MST-M3F"));
    assert_eq!(leg.source, LegSource::Dh);
    assert_eq!(
        leg.chain.joint_names(),
        ["hip_yaw", "hip_pitch", "knee_pitch"]
    );
    assert!(leg.computed_limits.is_none());
    // The stance configuration puts the foot on P0.
    let p0 = leg.chain.forward(&leg.stance_joints).unwrap();
    assert!((p0 - Vector3::from(leg.frame.stance_foot_m)).norm() < 1e-9);
    // The paper's velocity configuration gives the paper's raw V_pl within 5 %.
    let j = leg
        .chain
        .kinematics(&[-0.506, 1.573, -2.412])
        .unwrap()
        .jacobian;
    let v = j * ftfof_kin::nalgebra::DVector::from_column_slice(&[7.3, 6.8, 6.8]);
    assert!((v[0] / 1.012 - 1.0).abs() < 0.05 && (v[2] / 0.961 - 1.0).abs() < 0.05);
    // MST-Q has no leg.
    assert!(builtin("mst-q").unwrap().leg.is_none());
}

#[test]
fn limits_from_the_leg_feed_the_constraint_policy() {
    let text = leg_limits_text();
    let p = Profile::from_toml(&text, ProfileOrigin::File("m3f-leg.toml".into())).unwrap();
    let leg = p.leg.as_ref().unwrap();
    let r = leg.computed_limits.as_ref().expect("computed at load");
    assert_eq!(p.limits.position_m, r.position_m());
    assert_eq!(p.limits.velocity_mps, r.velocity_mps());
    assert_eq!(p.limits.raw_position_m, Some(r.raw_position_m()));
    assert_eq!(p.limits.position_m[0], r.position_x.raw * 0.85);
    assert_eq!(p.limits.velocity_mps[1], r.velocity_z.raw * 0.80);
    // Full forward stretch is feasible: raw P_pl,x = 0.215 + 0.096 m.
    assert!((r.position_x.raw - 0.311).abs() < 1e-9);
    // V_pl of the order of the paper's raw (1.012, 0.961) m/s, and at least it.
    assert!(r.velocity_x.raw >= 1.012 * 0.95 && r.velocity_x.raw < 4.0);
    assert!(r.velocity_z.raw >= 0.961 * 0.95 && r.velocity_z.raw < 4.0);
    // The policy reads the computed P_pl: P5x's upper bound is P_pl_x.
    let u = [1.0; 12];
    let dv = p.policy.decode(&u).unwrap();
    assert!((dv.0[2] - p.limits.position_m[0]).abs() < 1e-12);
    // Safety factors come from [limits].
    let t2 = text.replace("position_safety = 0.85", "position_safety = 0.5");
    let p2 = Profile::from_toml(&t2, ProfileOrigin::File("m3f-leg.toml".into())).unwrap();
    assert_eq!(p2.limits.position_m[0], r.position_x.raw * 0.5);
}

#[test]
fn urdf_leg_relative_to_the_profile_file() {
    let dir = temp_dir("urdf");
    std::fs::write(dir.join("leg.urdf"), ftfof_kin::illustrative::URDF).unwrap();
    let dh_part_start = m3f_text().find("dh = [").unwrap();
    let dh_part_end = m3f_text()[dh_part_start..].find("]\n").unwrap() + dh_part_start + 2;
    let mut text = m3f_text();
    text.replace_range(
        dh_part_start..dh_part_end,
        "urdf = \"leg.urdf\"\nfoot = \"foot\"\nbase = \"base_link\"\n",
    );
    let path = dir.join("robot.toml");
    std::fs::write(&path, &text).unwrap();
    let p = Profile::from_toml(&text, ProfileOrigin::File(path.display().to_string())).unwrap();
    let leg = p.leg.as_ref().unwrap();
    assert!(matches!(&leg.source, LegSource::Urdf { foot, .. } if foot == "foot"));
    let dh = builtin("mst-m3f").unwrap().leg.unwrap();
    assert_eq!(leg.chain.joints(), dh.chain.joints());
    for q in [[0.1, 0.2, -0.3], [2.0, 1.0, -2.0]] {
        let a = leg.chain.forward(&q).unwrap();
        let b = dh.chain.forward(&q).unwrap();
        assert!((a - b).amax() < 1e-12);
    }
    // Overrides by joint name replace the URDF's limits.
    let t2 = text.replace(
        "base = \"base_link\"\n",
        "base = \"base_link\"\noverrides = { knee_pitch = { vmax = 5.0 } }\n",
    );
    let p2 = Profile::from_toml(&t2, ProfileOrigin::File(path.display().to_string())).unwrap();
    assert_eq!(p2.leg.unwrap().chain.joints()[2].max_rate, 5.0);
    // Wrong foot link: the message lists the links and points at `foot`.
    let t3 = text.replace("foot = \"foot\"", "foot = \"toe\"");
    let e = Profile::from_toml(&t3, ProfileOrigin::File(path.display().to_string())).unwrap_err();
    assert!(
        e.message.contains("base_link, coxa, femur, tibia, foot"),
        "{}",
        e.message
    );
    assert_eq!(&t3[e.span.unwrap()], "\"toe\"");
    // Unknown override joint: named, located at the override.
    let t4 = t2.replace("knee_pitch = { vmax", "ankle = { vmax");
    let e = Profile::from_toml(&t4, ProfileOrigin::File(path.display().to_string())).unwrap_err();
    assert!(e.message.contains("no joint `ankle`"), "{}", e.message);
    assert_eq!(&t4[e.span.unwrap()], "{ vmax = 5.0 }");
    // A missing file is named.
    let e = Profile::from_toml(&text, ProfileOrigin::File("/nonexistent/robot.toml".into()))
        .unwrap_err();
    assert!(e.message.contains("/nonexistent/leg.urdf"), "{}", e.message);
    // A built-in profile cannot resolve a relative URDF path.
    let e = Profile::from_toml(&text, ProfileOrigin::Builtin("mine".into())).unwrap_err();
    assert!(e.message.contains("relative"), "{}", e.message);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn leg_errors_name_the_field_and_point_at_it() {
    let t = m3f_text();
    // Inverted limits on one DH row: the row is named and located.
    let bad = t.replace("lower = -2.9, upper = 0.0", "lower = 0.5, upper = 0.0");
    let (m, at) = err(&bad);
    assert!(m.contains("knee_pitch") && m.contains("lower limit"), "{m}");
    assert!(at.unwrap().contains("name = \"knee_pitch\""));
    // Unknown key in a DH row.
    let bad = t.replace(
        "alpha = 0.0,                lower = -2.9",
        "alfa = 0.0, lower = -2.9",
    );
    let (m, _) = err(&bad);
    assert!(m.contains("alfa"), "{m}");
    // A missing rate limit.
    let bad = t.replace(", upper = 0.0, vmax = 6.8 }", ", upper = 0.0 }");
    let (m, _) = err(&bad);
    assert!(m.contains("vmax"), "{m}");
    // Unreachable stance foot.
    let bad = t.replace(
        "stance_foot_m = [-0.096, 0.110, -0.055]",
        "stance_foot_m = [0.5, 0.0, 0.0]",
    );
    let (m, at) = err(&bad);
    assert!(m.contains("not reachable"), "{m}");
    assert_eq!(at.unwrap(), "[0.5, 0.0, 0.0]");
    // Both a DH table and a URDF.
    let bad = t.replace("[leg]\n", "[leg]\nurdf = \"leg.urdf\"\n");
    let (m, _) = err(&bad);
    assert!(m.contains("exactly one of `dh`, `links` or `urdf`"), "{m}");
    // source = "leg" without a [leg] table.
    let no_leg_start = leg_limits_text().find("[leg]").unwrap();
    let no_leg_end = leg_limits_text().find("[foot]").unwrap();
    let mut bad = leg_limits_text();
    bad.replace_range(no_leg_start..no_leg_end, "");
    let (m, at) = err(&bad);
    assert!(m.contains("needs a [leg] table"), "{m}");
    assert_eq!(at.unwrap(), "\"leg\"");
    // source = "given" without numbers.
    let bad = leg_limits_text().replace("source = \"leg\"", "source = \"given\"");
    let (m, _) = err(&bad);
    assert!(m.contains("needs position_m"), "{m}");
    // Wrong stance_joints length.
    let bad = t.replace(
        "stance_joints = [2.29, 0.70, -1.77]",
        "stance_joints = [2.29]",
    );
    let (m, at) = err(&bad);
    assert!(m.contains("expected 3 joint values"), "{m}");
    assert_eq!(at.unwrap(), "[2.29]");
}

#[test]
fn link_table_leg() {
    let t = m3f_text();
    let start = t.find("dh = [").unwrap();
    let end = t[start..].find("]\n").unwrap() + start + 2;
    let mut text = t.clone();
    text.replace_range(
        start..end,
        r#"links = [
  { name = "hip_yaw", axis = [0.0, 0.0, 1.0], lower = -0.8, upper = 2.6, vmax = 7.3 },
  { name = "hip_pitch", xyz = [0.05, 0.0, 0.0], axis = [0.0, -1.0, 0.0], lower = -0.5, upper = 2.4, vmax = 6.8 },
  { name = "knee_pitch", xyz = [0.059, 0.0, 0.0], axis = [0.0, -1.0, 0.0], lower = -2.9, upper = 0.0, vmax = 6.8 },
]
foot_offset_m = [0.106, 0.0, 0.0]
"#,
    );
    let p = Profile::from_toml(&text, ProfileOrigin::File("x.toml".into())).unwrap();
    let leg = p.leg.unwrap();
    assert_eq!(leg.source, LegSource::Links);
    let dh = builtin("mst-m3f").unwrap().leg.unwrap();
    let q = [0.3, 1.2, -0.7];
    assert!((leg.chain.forward(&q).unwrap() - dh.chain.forward(&q).unwrap()).amax() < 1e-12);
}
