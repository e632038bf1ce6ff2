//! The profile's objectives of one trajectory from its samples and force series.

use crate::force::ForceSeries;
use ftfof_core::objectives::{
    adhesion_path_length_checked, bending, jitter, landing_body_acceleration,
    max_body_acceleration, max_detachment_force, mean_detachment_force, mean_lift_height,
    prepressure_error,
};
use ftfof_core::{BezierTrajectory, CoreError, Objective, Samples};
use ftfof_profile::Profile;

/// Writes the values of `profile.objectives` (in priority order) into `out`.
///
/// f_s2 averages F_d over the whole series: a force model's output does not mark the instant of
/// complete detachment (SPEC §6, "the whole series when the window is unknown"). f_b1 and f_b2
/// need `body_mps2`, the body-acceleration envelope on the samples' instants (m/s²); without it
/// they are an error, so a profile that lists them must come with a body model.
pub fn objective_values(
    profile: &Profile,
    trajectory: &BezierTrajectory,
    samples: &Samples,
    detachment_n: &[f64],
    prepressure_n: &[f64],
    body_mps2: Option<&[f64]>,
    out: &mut [f64],
) -> Result<(), CoreError> {
    let body = || {
        body_mps2.ok_or_else(|| CoreError::BadSeries {
            what: "body acceleration |a_body|",
            why: "f_b1 and f_b2 need a body-acceleration series (the fb model), none was given"
                .into(),
        })
    };
    for (o, slot) in profile.objectives.iter().zip(out.iter_mut()) {
        *slot = match o {
            Objective::MaxDetachmentForce => max_detachment_force(detachment_n)?,
            Objective::MeanDetachmentForce => mean_detachment_force(detachment_n, None)?,
            Objective::PrePressureError => {
                prepressure_error(prepressure_n, profile.optimal_prepressure_n)?
            }
            Objective::MeanLiftHeight => mean_lift_height(samples)?,
            Objective::AdhesionPathLength => adhesion_path_length_checked(trajectory)?,
            Objective::Bending => bending(&samples.position)?,
            Objective::Jitter => jitter(detachment_n, profile.jitter_threshold_sigma)?,
            Objective::MaxBodyAcceleration => max_body_acceleration(body()?)?,
            Objective::LandingBodyAcceleration => {
                landing_body_acceleration(body()?, &samples.t, trajectory.end_times()[1])?
            }
        };
    }
    Ok(())
}

/// Objective statistics of trajectory `i` of `forces` over its ensemble members: the mean and
/// the spread (sample standard deviation, 0 for a single member) of each of
/// `profile.objectives`, written into `mean` and `spread`.
///
/// The pessimistic estimate the optimiser minimises is `mean + κ·spread`: applied to the
/// objective values rather than to the force series, because for f_s3 (the distance of the
/// peak pre-pressure from its optimum) an upper band of the series is not the pessimistic case.
#[allow(clippy::too_many_arguments)]
pub fn ensemble_objective_values(
    profile: &Profile,
    trajectory: &BezierTrajectory,
    samples: &Samples,
    forces: &ForceSeries,
    i: usize,
    member_row: &mut [f64],
    mean: &mut [f64],
    spread: &mut [f64],
) -> Result<(), CoreError> {
    let k = forces.members.max(1);
    mean.fill(0.0);
    spread.fill(0.0);
    // Welford's update: one pass, no per-member storage.
    for m in 0..k {
        objective_values(
            profile,
            trajectory,
            samples,
            forces.member_detachment(m, i),
            forces.member_prepressure(m, i),
            forces.member_body(m, i),
            member_row,
        )?;
        let n = (m + 1) as f64;
        for ((mu, m2), &v) in mean
            .iter_mut()
            .zip(spread.iter_mut())
            .zip(member_row.iter())
        {
            let d = v - *mu;
            *mu += d / n;
            *m2 += d * (v - *mu);
        }
    }
    for s in spread.iter_mut() {
        *s = if k > 1 {
            (*s / (k - 1) as f64).max(0.0).sqrt()
        } else {
            0.0
        };
    }
    Ok(())
}
