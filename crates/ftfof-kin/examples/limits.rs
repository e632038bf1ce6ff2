//! Prints P_pl and V_pl of the illustrative MST-M3F leg and how long the search took.
//! `cargo run -p ftfof-kin --release --example limits`

use ftfof_kin::illustrative::{STANCE_FOOT_M, dh_rows};
use ftfof_kin::{LimitOptions, SerialChain, TrajectoryFrame, foot_limits};

fn main() -> Result<(), ftfof_kin::KinError> {
    let leg = SerialChain::from_dh(&dh_rows())?;
    let frame = TrajectoryFrame {
        stance_foot_m: STANCE_FOOT_M,
        start_m: [0.0; 3],
    };
    let t0 = std::time::Instant::now();
    let r = foot_limits(&leg, &frame, &LimitOptions::default())?;
    let dt = t0.elapsed();
    for (name, a) in [
        ("P_pl,x", &r.position_x),
        ("P_pl,z", &r.position_z),
        ("V_pl,x", &r.velocity_x),
        ("V_pl,z", &r.velocity_z),
    ] {
        println!(
            "{name}: raw {:.6}, limit {:.6}, joints {:?}, rates {:?}",
            a.raw, a.limit, a.joints, a.joint_rates
        );
    }
    println!(
        "{} evaluations in {:.1} ms ({})",
        r.evaluations,
        dt.as_secs_f64() * 1e3,
        r.method
    );
    Ok(())
}
