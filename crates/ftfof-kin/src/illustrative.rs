//! The illustrative MST-M3F leg of physics-model.md §5: a yaw-pitch-pitch chain with
//! L = [0.050, 0.059, 0.106] m. **Illustrative, reproduces the paper's velocity number only;
//! not the real MST-M3F** (no MST-M3F dimensions are published). At θ = [−0.506, 1.573,
//! −2.412] rad and θ̇ = [7.3, 6.8, 6.8] rad/s its foot moves at ≈ (1.012, 0.961) m/s, the
//! paper's raw V_pl; it does not reproduce the paper's P_pl. The joint position limits are
//! invented for illustration; the rate limits are the paper's optimal joint rates.
//!
//! Base frame: x forward along the wall, y lateral, z out of the wall. The stance foot is
//! placed so that the hip sits at (+0.096, +0.055) m from P0 in x–z, as §5 derives, with
//! 0.110 m of lateral sprawl.

use crate::chain::DhRow;
use crate::model::JointKind;

/// Link lengths L1 (yaw to pitch axis), L2 (femur), L3 (tibia), m.
pub const LINK_LENGTHS_M: [f64; 3] = [0.050, 0.059, 0.106];

/// Stance foot position at the start of detachment in the base frame, m.
pub const STANCE_FOOT_M: [f64; 3] = [-0.096, 0.110, -0.055];

/// The same leg as a 3-joint URDF (base_link → foot).
#[cfg(feature = "urdf")]
pub const URDF: &str = include_str!("../examples/mst_m3f_leg.urdf");

/// Standard DH rows of the leg: hip yaw about the wall normal, then two pitch joints.
pub fn dh_rows() -> Vec<DhRow> {
    let row = |name: &str, a: f64, alpha: f64, lower: f64, upper: f64, vmax: f64| DhRow {
        name: name.to_string(),
        kind: JointKind::Revolute,
        a,
        alpha,
        d: 0.0,
        offset: 0.0,
        lower,
        upper,
        vmax,
    };
    vec![
        row(
            "hip_yaw",
            LINK_LENGTHS_M[0],
            std::f64::consts::FRAC_PI_2,
            -0.8,
            2.6,
            7.3,
        ),
        row("hip_pitch", LINK_LENGTHS_M[1], 0.0, -0.5, 2.4, 6.8),
        row("knee_pitch", LINK_LENGTHS_M[2], 0.0, -2.9, 0.0, 6.8),
    ]
}
