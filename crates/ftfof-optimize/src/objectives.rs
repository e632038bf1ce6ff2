//! The profile's objectives of one trajectory from its samples and force series.

use ftfof_core::objectives::{
    adhesion_path_length, bending, jitter, max_detachment_force, mean_detachment_force,
    mean_lift_height, prepressure_error,
};
use ftfof_core::{BezierTrajectory, CoreError, Objective, Samples};
use ftfof_profile::Profile;

/// Writes the values of `profile.objectives` (in priority order) into `out`.
///
/// f_s2 averages F_d over the whole series: a force model's output does not mark the instant of
/// complete detachment (SPEC §6, "the whole series when the window is unknown").
pub fn objective_values(
    profile: &Profile,
    trajectory: &BezierTrajectory,
    samples: &Samples,
    detachment_n: &[f64],
    prepressure_n: &[f64],
    out: &mut [f64],
) -> Result<(), CoreError> {
    for (o, slot) in profile.objectives.iter().zip(out.iter_mut()) {
        *slot = match o {
            Objective::MaxDetachmentForce => max_detachment_force(detachment_n)?,
            Objective::MeanDetachmentForce => mean_detachment_force(detachment_n, None)?,
            Objective::PrePressureError => {
                prepressure_error(prepressure_n, profile.optimal_prepressure_n)?
            }
            Objective::MeanLiftHeight => mean_lift_height(samples)?,
            Objective::AdhesionPathLength => adhesion_path_length(trajectory),
            Objective::Bending => bending(&samples.position)?,
            Objective::Jitter => jitter(detachment_n, profile.jitter_threshold_sigma)?,
        };
    }
    Ok(())
}
