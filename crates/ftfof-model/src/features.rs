//! Input features of the models, per time step of a sampled foot trajectory.
//!
//! **Choice (documented for the whole project):** five features per sample `k` of a trajectory
//! sampled at `n` instants, in this column order ([`FEATURE_NAMES`]):
//!
//! | column | name | value |
//! |---|---|---|
//! | 0 | `x` | foot position along the wall, m |
//! | 1 | `z` | foot position out of the wall (lift), m |
//! | 2 | `vx` | foot velocity along the wall, m/s |
//! | 3 | `vz` | foot velocity out of the wall, m/s |
//! | 4 | `phase` | time fraction `k / (n − 1)` in [0, 1] (0 when `n = 1`) |
//!
//! The values are written in SI units; the normalisation (z-score per feature, mean and standard
//! deviation fitted on the training split, see [`crate::train::Normalisation`]) is part of the
//! model and stored in its sidecar, so callers never normalise by hand. The phase feature lets the
//! GRU know where it is in the motion even when the foot stands still.
//!
//! The function takes plain slices so that it does not depend on the trajectory crate.

use crate::error::{Result, check_finite_f64, check_len, invalid};

/// Names of the feature columns written by [`trajectory_features`].
pub const FEATURE_NAMES: [&str; 5] = ["x", "z", "vx", "vz", "phase"];

/// Number of features per time step.
pub const N_FEATURES: usize = FEATURE_NAMES.len();

/// Writes the `[n, 5]` feature matrix of one trajectory into `out` (row-major, f32).
///
/// `positions[k] = [x, z]` and `velocities[k] = [vx, vz]` at sample `k`; both must have the same
/// length `n ≥ 1` and contain only finite values.
pub fn trajectory_features(
    positions: &[[f64; 2]],
    velocities: &[[f64; 2]],
    out: &mut [f32],
) -> Result<()> {
    let n = positions.len();
    if n == 0 {
        return Err(invalid(
            "positions",
            "a trajectory needs at least one sample",
        ));
    }
    check_len("velocities", &[n], velocities.len())?;
    check_len("features out [n, 5]", &[n, N_FEATURES], out.len())?;
    check_finite_f64("positions", positions.as_flattened(), 2)?;
    check_finite_f64("velocities", velocities.as_flattened(), 2)?;
    let denom = if n > 1 { (n - 1) as f64 } else { 1.0 };
    for (k, ((p, v), row)) in positions
        .iter()
        .zip(velocities)
        .zip(out.chunks_exact_mut(N_FEATURES))
        .enumerate()
    {
        row[0] = p[0] as f32;
        row[1] = p[1] as f32;
        row[2] = v[0] as f32;
        row[3] = v[1] as f32;
        row[4] = (k as f64 / denom) as f32;
    }
    Ok(())
}

/// Allocating variant of [`trajectory_features`].
pub fn trajectory_features_vec(
    positions: &[[f64; 2]],
    velocities: &[[f64; 2]],
) -> Result<Vec<f32>> {
    let mut out = vec![0.0; positions.len() * N_FEATURES];
    trajectory_features(positions, velocities, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_and_phase() {
        let p = [[0.0, 0.0], [0.05, 0.01], [0.12, 0.0]];
        let v = [[1.0, 0.5], [0.5, 0.0], [0.0, -0.5]];
        let f = trajectory_features_vec(&p, &v).unwrap();
        assert_eq!(f.len(), 15);
        assert_eq!(&f[5..10], &[0.05, 0.01, 0.5, 0.0, 0.5]);
        assert_eq!(f[14], 1.0);
        assert_eq!(f[4], 0.0);
    }

    #[test]
    fn bad_input_is_an_error() {
        let p = [[0.0, f64::NAN]];
        let v = [[0.0, 0.0]];
        let e = trajectory_features_vec(&p, &v).unwrap_err().to_string();
        assert!(e.contains("positions") && e.contains("row 0"), "{e}");
        assert!(trajectory_features_vec(&[[0.0, 0.0]], &[]).is_err());
        assert!(trajectory_features_vec(&[], &[]).is_err());
    }
}
