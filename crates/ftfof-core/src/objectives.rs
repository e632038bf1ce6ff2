//! The seven fundamental strategies f_s1..f_s7 of the paper (SPEC §6), as pure functions of the
//! sampled trajectory and the force series.
//!
//! Every function rejects empty series and NaN/Inf values with [`CoreError::BadSeries`] instead
//! of returning a NaN objective that would silently poison a Pareto front.

use crate::curve::{FootCurve, Samples};
use crate::error::CoreError;
use crate::point::Point3;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// The seven objectives, by the paper's names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Objective {
    /// f_s1: maximum detachment force, N.
    #[serde(rename = "f_s1")]
    MaxDetachmentForce,
    /// f_s2: mean detachment force over the detachment window, N.
    #[serde(rename = "f_s2")]
    MeanDetachmentForce,
    /// f_s3: |max pre-pressure − a|, N.
    #[serde(rename = "f_s3")]
    PrePressureError,
    /// f_s4: mean lift height z of the curve, m.
    #[serde(rename = "f_s4")]
    MeanLiftHeight,
    /// f_s5: path length of the adhesion segment, m.
    #[serde(rename = "f_s5")]
    AdhesionPathLength,
    /// f_s6: bending penalty (sum of turning angles beyond 90°), rad.
    #[serde(rename = "f_s6")]
    Bending,
    /// f_s7: jitter (sum of z-score excess of F_d'' beyond m standard deviations).
    #[serde(rename = "f_s7")]
    Jitter,
    /// f_b1 (beyond the paper): maximum predicted body-acceleration magnitude |a_body| over the
    /// whole trial, m/s² (the whole-trial body jitter of the comparison, as the `fb` model sees it).
    #[serde(rename = "f_b1")]
    MaxBodyAcceleration,
    /// f_b2 (beyond the paper): maximum predicted |a_body| over the landing window (model-grid
    /// instants t ≥ T2: the adhesion segment, touchdown and the dwell after it), m/s².
    #[serde(rename = "f_b2")]
    LandingBodyAcceleration,
}

impl Objective {
    /// All nine: the paper's seven in index order f_s1..f_s7, then f_b1 and f_b2.
    pub const ALL: [Objective; 9] = [
        Objective::MaxDetachmentForce,
        Objective::MeanDetachmentForce,
        Objective::PrePressureError,
        Objective::MeanLiftHeight,
        Objective::AdhesionPathLength,
        Objective::Bending,
        Objective::Jitter,
        Objective::MaxBodyAcceleration,
        Objective::LandingBodyAcceleration,
    ];

    /// The paper's seven, f_s1..f_s7.
    pub const PAPER: [Objective; 7] = [
        Objective::MaxDetachmentForce,
        Objective::MeanDetachmentForce,
        Objective::PrePressureError,
        Objective::MeanLiftHeight,
        Objective::AdhesionPathLength,
        Objective::Bending,
        Objective::Jitter,
    ];

    /// The paper's name, "f_s1" … "f_s7"; "f_b1", "f_b2" for the body-acceleration objectives.
    pub fn code(self) -> &'static str {
        match self {
            Objective::MaxDetachmentForce => "f_s1",
            Objective::MeanDetachmentForce => "f_s2",
            Objective::PrePressureError => "f_s3",
            Objective::MeanLiftHeight => "f_s4",
            Objective::AdhesionPathLength => "f_s5",
            Objective::Bending => "f_s6",
            Objective::Jitter => "f_s7",
            Objective::MaxBodyAcceleration => "f_b1",
            Objective::LandingBodyAcceleration => "f_b2",
        }
    }

    /// Parses "f_s1" … "f_s7", "f_b1", "f_b2".
    pub fn from_code(code: &str) -> Option<Objective> {
        Objective::ALL.into_iter().find(|o| o.code() == code)
    }

    /// A short human description with the unit.
    pub fn description(self) -> &'static str {
        match self {
            Objective::MaxDetachmentForce => "maximum detachment force (N)",
            Objective::MeanDetachmentForce => {
                "mean detachment force over the detachment window (N)"
            }
            Objective::PrePressureError => "|max pre-pressure - a| (N)",
            Objective::MeanLiftHeight => "mean lift height z (m)",
            Objective::AdhesionPathLength => "adhesion-segment path length (m)",
            Objective::Bending => "bending penalty (rad)",
            Objective::Jitter => "detachment-force jitter (z-score excess)",
            Objective::MaxBodyAcceleration => "max body acceleration |a_body| (m/s^2)",
            Objective::LandingBodyAcceleration => {
                "max body acceleration |a_body| in the landing window t >= T2 (m/s^2)"
            }
        }
    }

    /// Whether the objective needs a force series (F_d or F_p) rather than only the trajectory.
    pub fn needs_forces(self) -> bool {
        matches!(
            self,
            Objective::MaxDetachmentForce
                | Objective::MeanDetachmentForce
                | Objective::PrePressureError
                | Objective::Jitter
                | Objective::MaxBodyAcceleration
                | Objective::LandingBodyAcceleration
        )
    }

    /// Whether the objective needs the body-acceleration series (the `fb` model).
    pub fn needs_body(self) -> bool {
        matches!(
            self,
            Objective::MaxBodyAcceleration | Objective::LandingBodyAcceleration
        )
    }
}

fn check_series(what: &'static str, s: &[f64], min_len: usize) -> Result<(), CoreError> {
    if s.len() < min_len {
        return Err(CoreError::BadSeries {
            what,
            why: format!("needs at least {min_len} values, got {}", s.len()),
        });
    }
    if let Some(i) = s.iter().position(|v| !v.is_finite()) {
        return Err(CoreError::BadSeries {
            what,
            why: format!("value {i} is {}", s[i]),
        });
    }
    Ok(())
}

/// Checks a computed objective: finite inputs can still overflow (a sum of values near
/// `f64::MAX`, their square in a variance), and an infinite or NaN objective must not reach a
/// Pareto front. `what` names the objective.
fn finite_result(what: &'static str, v: f64) -> Result<f64, CoreError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(CoreError::BadSeries {
            what,
            why: format!("the result is {v} (the inputs are finite but too large)"),
        })
    }
}

/// Checks a scalar parameter of an objective.
fn finite_parameter(what: &'static str, v: f64) -> Result<(), CoreError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(CoreError::BadSeries {
            what,
            why: format!("must be finite, got {v}"),
        })
    }
}

/// f_s1 = max F_d.
pub fn max_detachment_force(fd: &[f64]) -> Result<f64, CoreError> {
    check_series("detachment force F_d", fd, 1)?;
    Ok(fd.iter().copied().fold(f64::NEG_INFINITY, f64::max))
}

/// f_b1 = max |a_body| over the series, m/s² (the series is the per-step envelope of the body
/// acceleration magnitude, so its maximum is the trial's maximum).
pub fn max_body_acceleration(body_mps2: &[f64]) -> Result<f64, CoreError> {
    check_series("body acceleration |a_body|", body_mps2, 1)?;
    Ok(body_mps2.iter().copied().fold(f64::NEG_INFINITY, f64::max))
}

/// f_b2 = max |a_body| over the landing window, m/s²: the samples at instants `t ≥ T2` (the
/// adhesion segment, in which the foot comes down and touches the plate; the last sample's
/// envelope also covers the dwell after T3). `t` are the series' instants (s) and `t2_s` the
/// swing segment's end T2 (s). A window with no sample is an error.
pub fn landing_body_acceleration(
    body_mps2: &[f64],
    t: &[f64],
    t2_s: f64,
) -> Result<f64, CoreError> {
    check_series("body acceleration |a_body|", body_mps2, 1)?;
    finite_parameter("swing end T2", t2_s)?;
    if t.len() != body_mps2.len() {
        return Err(CoreError::BadSeries {
            what: "body acceleration |a_body|",
            why: format!("{} values for {} instants", body_mps2.len(), t.len()),
        });
    }
    body_mps2
        .iter()
        .zip(t)
        .filter(|(_, ti)| **ti >= t2_s)
        .map(|(v, _)| *v)
        .reduce(f64::max)
        .ok_or_else(|| CoreError::BadSeries {
            what: "landing window",
            why: format!("no instant at or after T2 = {t2_s} s"),
        })
}

/// f_s2 = mean F_d over the detachment window (sample indices, start to complete detachment);
/// the whole series when `window` is `None`.
pub fn mean_detachment_force(fd: &[f64], window: Option<Range<usize>>) -> Result<f64, CoreError> {
    check_series("detachment force F_d", fd, 1)?;
    let w = window.unwrap_or(0..fd.len());
    if w.start >= w.end || w.end > fd.len() {
        return Err(CoreError::BadSeries {
            what: "detachment window",
            why: format!("{w:?} is empty or outside 0..{}", fd.len()),
        });
    }
    let s = &fd[w];
    finite_result(
        "f_s2 (mean detachment force)",
        s.iter().sum::<f64>() / s.len() as f64,
    )
}

/// f_s3 = |max F_p − a|, with `a` the optimal pre-pressure in N.
pub fn prepressure_error(fp: &[f64], optimal_prepressure_n: f64) -> Result<f64, CoreError> {
    check_series("pre-pressure F_p", fp, 1)?;
    finite_parameter("optimal pre-pressure a", optimal_prepressure_n)?;
    let m = fp.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    finite_result(
        "f_s3 (pre-pressure error)",
        (m - optimal_prepressure_n).abs(),
    )
}

/// f_s4 = mean z of the sampled curve, m.
pub fn mean_lift_height(samples: &Samples) -> Result<f64, CoreError> {
    if samples.is_empty() {
        return Err(CoreError::BadSeries {
            what: "trajectory samples",
            why: "empty".into(),
        });
    }
    if let Some(i) = samples.position.iter().position(|p| !p.z.is_finite()) {
        return Err(CoreError::BadSeries {
            what: "trajectory samples",
            why: format!("z of sample {i} is {}", samples.position[i].z),
        });
    }
    finite_result(
        "f_s4 (mean lift height)",
        samples.position.iter().map(|p| p.z).sum::<f64>() / samples.len() as f64,
    )
}

// 8-point Gauss–Legendre nodes and weights on [-1, 1].
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// ∫ |v(t)| dt over [t0, t1] of a curve, by composite 8-point Gauss–Legendre on `panels` panels
/// (exact speed from the analytic velocity, no finite differences).
pub fn path_length<C: FootCurve + ?Sized>(curve: &C, t0: f64, t1: f64, panels: usize) -> f64 {
    let panels = panels.max(1);
    let h = (t1 - t0) / panels as f64;
    let mut total = 0.0;
    for p in 0..panels {
        let a = t0 + p as f64 * h;
        let mid = a + 0.5 * h;
        let mut s = 0.0;
        for (xi, w) in GL8 {
            s += w * curve.state(mid + 0.5 * h * xi).velocity.norm();
        }
        total += 0.5 * h * s;
    }
    total
}

/// [`adhesion_path_length`], refusing a non-finite result (a curve whose velocity is not
/// finite somewhere on the adhesion segment) instead of returning it.
pub fn adhesion_path_length_checked<C: FootCurve + ?Sized>(curve: &C) -> Result<f64, CoreError> {
    finite_result("f_s5 (adhesion path length)", adhesion_path_length(curve))
}

/// f_s5 = ∫_{T2}^{T3} |v| dt, the path length of the adhesion segment, m.
///
/// Computed on the analytic velocity (16 Gauss–Legendre panels), so it does not depend on where
/// the uniform time samples happen to fall. For a curve without phases, the last third of the
/// duration is used.
pub fn adhesion_path_length<C: FootCurve + ?Sized>(curve: &C) -> f64 {
    let (t2, t3) = match curve.phase_end_times() {
        Some([_, t2, t3]) => (t2, t3),
        None => (curve.duration() * 2.0 / 3.0, curve.duration()),
    };
    path_length(curve, t2, t3, 16)
}

/// Angle in [0, π] between two vectors, robust for nearly parallel vectors; `None` when either
/// has zero length (the angle is undefined).
pub fn angle_between(a: Point3, b: Point3) -> Option<f64> {
    let c = a.cross(b).norm();
    let d = a.dot(b);
    if a.norm() == 0.0 || b.norm() == 0.0 {
        None
    } else {
        Some(c.atan2(d))
    }
}

/// f_s6 = Σ_t ReLU(angle(ΔP_t, ΔP_{t+1}) − π/2) over the sampled positions, rad.
///
/// Consecutive identical samples (a zero step, where the direction is undefined) contribute
/// nothing. A straight or gently curved path gives 0; a hairpin gives about π/2 per reversal.
pub fn bending(positions: &[Point3]) -> Result<f64, CoreError> {
    if positions.len() < 3 {
        return Err(CoreError::BadSeries {
            what: "trajectory positions",
            why: format!("bending needs at least 3 samples, got {}", positions.len()),
        });
    }
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        return Err(CoreError::BadSeries {
            what: "trajectory positions",
            why: format!("sample {i} is not finite"),
        });
    }
    let mut sum = 0.0;
    for w in positions.windows(3) {
        let d0 = w[1] - w[0];
        let d1 = w[2] - w[1];
        // The angle exceeds 90° only when the dot product is negative: skip atan2 otherwise.
        if d0.dot(d1) < 0.0
            && let Some(theta) = angle_between(d0, d1)
        {
            sum += (theta - std::f64::consts::FRAC_PI_2).max(0.0);
        }
    }
    Ok(sum)
}

/// The discrete second derivative of a uniformly sampled series, (F_{i+1} − 2F_i + F_{i−1}),
/// without the 1/Δt² factor (the z-score of f_s7 is scale invariant).
pub fn second_difference(series: &[f64]) -> Vec<f64> {
    series
        .windows(3)
        .map(|w| w[2] - 2.0 * w[1] + w[0])
        .collect()
}

/// f_s7 = Σ_i ReLU(|(F_d''_i − μ)/σ| − m): jitter of the detachment force.
///
/// F_d'' is the central second difference of the uniformly sampled series, μ and σ its mean and
/// population standard deviation (numpy's default, ddof = 0), `m` the threshold in standard
/// deviations (the paper's 3). A series with constant F_d'' (σ = 0) has no outliers: 0.
pub fn jitter(fd: &[f64], m: f64) -> Result<f64, CoreError> {
    check_series("detachment force F_d", fd, 3)?;
    // A NaN threshold would make every ReLU term 0 (f64::max ignores NaN): a silent "no jitter".
    if !(m.is_finite() && m >= 0.0) {
        return Err(CoreError::BadSeries {
            what: "jitter threshold m",
            why: format!("must be finite and ≥ 0, got {m}"),
        });
    }
    let d2 = second_difference(fd);
    let n = d2.len() as f64;
    let mu = d2.iter().sum::<f64>() / n;
    let var = d2.iter().map(|v| (v - mu) * (v - mu)).sum::<f64>() / n;
    let sigma = var.sqrt();
    // Finite but huge forces can overflow F_d'' or its variance; a NaN z-score would then vanish
    // in the ReLU below (f64::max ignores NaN) and report a smooth series.
    if !(mu.is_finite() && sigma.is_finite()) {
        return Err(CoreError::BadSeries {
            what: "f_s7 (jitter)",
            why: format!(
                "the second difference of F_d overflows (mean {mu}, standard deviation {sigma}): the forces are too large"
            ),
        });
    }
    // Relative guard: a σ at rounding level means F_d'' is constant.
    let scale = d2.iter().map(|v| v.abs()).fold(0.0, f64::max);
    if sigma <= 1e-12 * scale.max(f64::MIN_POSITIVE) || sigma == 0.0 {
        return Ok(0.0);
    }
    finite_result(
        "f_s7 (jitter)",
        d2.iter()
            .map(|v| (((v - mu) / sigma).abs() - m).max(0.0))
            .sum(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bezier::{BezierTrajectory, ControlPoints, SegmentDurations};
    use std::f64::consts::PI;

    #[test]
    fn body_objectives_take_the_maximum_of_the_whole_series_and_of_t_at_or_after_t2() {
        let t = [0.0, 0.25, 0.5, 0.75, 1.0];
        let a = [3.0, 40.0, 7.0, 12.0, 9.0];
        assert_eq!(max_body_acceleration(&a).unwrap(), 40.0);
        // T2 = 0.5 s: the window is {7, 12, 9}; the detachment spike of 40 is outside it.
        assert_eq!(landing_body_acceleration(&a, &t, 0.5).unwrap(), 12.0);
        assert_eq!(landing_body_acceleration(&a, &t, 0.9).unwrap(), 9.0);
        assert!(landing_body_acceleration(&a, &t, 1.5).is_err());
        assert!(landing_body_acceleration(&a, &t[..4], 0.5).is_err());
        assert!(max_body_acceleration(&[1.0, f64::NAN]).is_err());
        assert!(max_body_acceleration(&[]).is_err());
    }

    #[test]
    fn body_objective_codes_round_trip_and_are_not_the_papers() {
        for o in [
            Objective::MaxBodyAcceleration,
            Objective::LandingBodyAcceleration,
        ] {
            assert_eq!(Objective::from_code(o.code()), Some(o));
            assert!(o.needs_body() && o.needs_forces());
            assert!(!Objective::PAPER.contains(&o));
        }
        assert_eq!(
            Objective::from_code("f_b1"),
            Some(Objective::MaxBodyAcceleration)
        );
        assert!(Objective::PAPER.iter().all(|o| !o.needs_body()));
    }

    #[test]
    fn straight_line_has_no_bending_and_hairpin_has() {
        let line: Vec<Point3> = (0..50)
            .map(|i| Point3::xz(i as f64 * 0.01, i as f64 * 0.005))
            .collect();
        assert_eq!(bending(&line).unwrap(), 0.0);
        // Out and back along x: one reversal of 180° → π/2 above the threshold.
        let mut hairpin: Vec<Point3> = (0..10).map(|i| Point3::xz(i as f64, 0.0)).collect();
        hairpin.extend((0..9).rev().map(|i| Point3::xz(i as f64, 0.0)));
        let b = bending(&hairpin).unwrap();
        assert!((b - PI / 2.0).abs() < 1e-12, "{b}");
        // A right angle sits exactly on the threshold: no penalty.
        let corner = [
            Point3::xz(0.0, 0.0),
            Point3::xz(1.0, 0.0),
            Point3::xz(1.0, 1.0),
        ];
        assert!(bending(&corner).unwrap() < 1e-15);
        // 135° turn → π/4 penalty.
        let sharp = [
            Point3::xz(0.0, 0.0),
            Point3::xz(1.0, 0.0),
            Point3::xz(0.0, 1.0),
        ];
        assert!((bending(&sharp).unwrap() - PI / 4.0).abs() < 1e-12);
    }

    #[test]
    fn jitter_flags_a_spike_and_ignores_smooth_series() {
        let smooth: Vec<f64> = (0..100)
            .map(|i| (i as f64 * 0.06).sin() * 3.0 + 2.0)
            .collect();
        assert_eq!(jitter(&smooth, 3.0).unwrap(), 0.0);
        let quadratic: Vec<f64> = (0..100).map(|i| (i as f64).powi(2) * 1e-3).collect();
        assert_eq!(jitter(&quadratic, 3.0).unwrap(), 0.0);
        let mut spiky = smooth.clone();
        spiky[50] += 2.0;
        assert!(jitter(&spiky, 3.0).unwrap() > 1.0);
        // Hand-computed: zeros with a single unit spike at index 5 of 11 values.
        // F'' = [0,0,0,1,-2,1,0,0,0] (9 values), μ = 0, σ = sqrt(6/9);
        // |z| = 2/σ = 2.449 for the centre (below 3), so f_s7 = 0 at m = 3 and
        // 2·(1/σ − 1) + (2/σ − 1) = 4/σ... at m = 1: (2/σ − 1) = 1.449.
        let mut unit = vec![0.0; 11];
        unit[5] = 1.0;
        assert_eq!(jitter(&unit, 3.0).unwrap(), 0.0);
        let sigma = (6.0f64 / 9.0).sqrt();
        let expect = (2.0 / sigma - 1.0) + 2.0 * (1.0 / sigma - 1.0).max(0.0);
        assert!((jitter(&unit, 1.0).unwrap() - expect).abs() < 1e-12);
        assert!(jitter(&[1.0, f64::NAN, 2.0], 3.0).is_err());
    }

    #[test]
    fn non_finite_results_and_parameters_are_refused_with_the_quantity() {
        // Finite inputs whose sum or variance overflows.
        let huge = [f64::MAX, f64::MAX, -f64::MAX, f64::MAX];
        let e = mean_detachment_force(&huge, None).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("f_s2 (mean detachment force): the result is inf"),
            "{e}"
        );
        let e = jitter(&huge, 3.0).unwrap_err();
        assert!(e.to_string().starts_with("f_s7 (jitter)"), "{e}");
        let e = prepressure_error(&[-f64::MAX], f64::MAX).unwrap_err();
        assert!(e.to_string().contains("the result is inf"), "{e}");
        // A NaN threshold used to give 0 (no jitter) for any series.
        let mut spiky = vec![0.0; 11];
        spiky[5] = 1.0;
        let e = jitter(&spiky, f64::NAN).unwrap_err();
        assert!(
            e.to_string().contains("jitter threshold m: must be finite"),
            "{e}"
        );
        let e = prepressure_error(&[1.0], f64::NAN).unwrap_err();
        assert!(e.to_string().contains("optimal pre-pressure a"), "{e}");
        // A sample whose height is not finite is named.
        let s = Samples {
            t: vec![0.0, 1.0],
            position: vec![Point3::xz(0.0, 0.0), Point3::xz(0.0, f64::INFINITY)],
            ..Samples::default()
        };
        let e = mean_lift_height(&s).unwrap_err();
        assert!(e.to_string().contains("z of sample 1 is inf"), "{e}");
    }

    #[test]
    fn force_objectives_on_hand_cases() {
        let fd = [0.0, 1.0, 4.0, 2.0, 1.0];
        assert_eq!(max_detachment_force(&fd).unwrap(), 4.0);
        assert_eq!(mean_detachment_force(&fd, None).unwrap(), 1.6);
        assert_eq!(mean_detachment_force(&fd, Some(1..3)).unwrap(), 2.5);
        assert!(mean_detachment_force(&fd, Some(3..9)).is_err());
        assert_eq!(prepressure_error(&[4.0, 5.5, 5.0], 5.0).unwrap(), 0.5);
        assert_eq!(prepressure_error(&[4.0, 4.5], 5.0).unwrap(), 0.5);
        assert!(max_detachment_force(&[]).is_err());
    }

    #[test]
    fn adhesion_path_length_equals_analytic_parabola_arc() {
        // Adhesion segment traces (L u, c u²) written as a quintic Bezier by degree elevation:
        // x control points i·L/5, z control points i(i−1)/20·c. Arc length has a closed form.
        let (l, c) = (0.08f64, 0.05f64);
        let mut cps = [Point3::ZERO; 16];
        for i in 0..6 {
            cps[10 + i] = Point3::xz(
                i as f64 / 5.0 * l,
                (i * i.saturating_sub(1)) as f64 / 20.0 * c,
            );
        }
        for (i, p) in cps.iter_mut().enumerate().take(10) {
            *p = Point3::xz(i as f64 * 1e-3, 0.0);
        }
        let tr = BezierTrajectory::new(
            ControlPoints(cps),
            SegmentDurations {
                detachment_s: 0.2,
                swing_s: 0.3,
                adhesion_s: 0.7,
            },
        )
        .unwrap();
        let k = 2.0 * c / l;
        let exact = l / 2.0 * ((1.0 + k * k).sqrt() + k.asinh() / k);
        let got = adhesion_path_length(&tr);
        assert!((got - exact).abs() < 1e-12, "{got} vs {exact}");
    }

    #[test]
    fn mean_lift_height_is_the_mean_z() {
        let s = Samples {
            t: vec![0.0, 0.5, 1.0],
            position: vec![
                Point3::xz(0.0, 0.0),
                Point3::xz(0.0, 0.03),
                Point3::xz(0.0, 0.0),
            ],
            ..Samples::default()
        };
        assert!((mean_lift_height(&s).unwrap() - 0.01).abs() < 1e-15);
    }

    #[test]
    fn objective_codes_round_trip() {
        for o in Objective::ALL {
            assert_eq!(Objective::from_code(o.code()), Some(o));
        }
        assert_eq!(Objective::from_code("f_s8"), None);
    }
}
