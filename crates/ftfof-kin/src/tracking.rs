//! Joint-limit peaks along a sampled foot curve: the cheap counterpart of [`to_joint_space`]
//! that the optimiser's `joint_limits` curve constraint evaluates for every candidate.
//!
//! [`to_joint_space`] (the export) solves a damped-least-squares IK from scratch at every
//! sample; that costs tens of microseconds per sample and would dominate an NSGA-II run. Here
//! the IK is a **continuation**: the first sample starts from the caller's seed (the stance
//! configuration, as in the export), every later one from an Adams–Bashforth predictor on the
//! last rates, corrected by full Newton steps on the foot position (see [`TRACK_ONE_STEP_M`]:
//! usually a single forward-kinematics evaluation per sample). Rates are q̇ = J⁺ v — the same
//! formula as the export's, so the two agree at the same instants to ~1e-4 of the rate. The joint box is *not* enforced during the continuation
//! (the export's bounded IK only falls back to an unbounded one when the box cannot be met):
//! a curve that would push a joint past its limit shows as a position excess instead.
//!
//! The peaks between samples are recovered by parabolic interpolation: for every three
//! consecutive samples of q_i and q̇_i (and of −q_i, −q̇_i) the vertex of the parabola through
//! them, when it is a maximum inside the window, is a candidate peak. A sampled maximum misses
//! the true one by up to ½|f''|(Δt/2)²; the parabola's vertex by O(Δt³|f'''|), which on the
//! models' 10 ms grid is far below the margins of the profile's constraint.
//!
//! [`to_joint_space`]: crate::to_joint_space

use crate::closed_form::YawPitchPitch;
use crate::error::{KinError, fmt_vec};
use crate::model::{Joint, LegModel};
use crate::workspace::TrajectoryFrame;
use nalgebra::{Matrix3, Vector3};

/// Newton stops when |FK(q) − target| is below this, m (1 nm: joint errors of ~1e-8 rad on a
/// 0.1 m leg, far below any limit margin).
pub const TRACK_TOLERANCE_M: f64 = 1e-9;

/// Newton iterations per sample before the curve counts as lost (the predictor is within
/// ~1e-4 rad on a 10 ms grid, so two iterations are the usual count).
pub const TRACK_MAX_ITERATIONS: usize = 12;

/// Below this foot residual, m, one more Newton step finishes a sample without evaluating
/// the kinematics again: Newton converges quadratically, so the step leaves ~1e-8 rad, and the
/// rates use the Jacobian before the step (≲ 1e-4 relative from the one after it). This keeps
/// the usual cost at one forward-kinematics evaluation per sample.
pub const TRACK_ONE_STEP_M: f64 = 1e-5;

/// The worst joint-limit figures along a curve, normalised so that 0 is exactly at the limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitPeaks {
    /// Largest excess of a joint beyond its position limits, as a fraction of that joint's
    /// range (upper − lower): max over joints and time of max(q − upper, lower − q) / range.
    /// Negative when every joint stays inside (the clearance of the tightest one).
    pub position: f64,
    /// Index of the joint that attains `position`.
    pub position_joint: usize,
    /// Largest |q̇| / rate limit over joints and time (≤ 1 within the limits).
    pub rate_ratio: f64,
    /// Index of the joint that attains `rate_ratio`.
    pub rate_joint: usize,
    /// Newton iterations over the whole curve (for profiling).
    pub iterations: usize,
}

/// Reusable buffers of [`limit_peaks`] (one per thread).
#[derive(Debug, Default, Clone)]
pub struct TrackScratch {
    q: Vec<f64>,
    cols: Vec<Vector3<f64>>,
    /// Rates at the previous three samples (the last, after a sample, is its own).
    qd: [Vec<f64>; 3],
    /// Positions and rates at the previous two samples, per joint: [q(k−2), q(k−1)].
    window_q: Vec<[f64; 2]>,
    window_qd: Vec<[f64; 2]>,
    /// Per joint: the highest and lowest position and rate so far (with the parabolic peaks).
    extremes: Vec<[f64; 4]>,
    dq: Vec<f64>,
}

/// Largest and smallest values of the parabola through (−1, y0), (0, y1), (1, y2) on [−1, 1]
/// (its vertex when that is inside; never inside the samples' own range otherwise).
#[inline]
fn window_extremes(y0: f64, y1: f64, y2: f64) -> (f64, f64) {
    let a = 0.5 * (y0 + y2) - y1;
    let b = 0.5 * (y2 - y0);
    let hi = y0.max(y1).max(y2);
    let lo = y0.min(y1).min(y2);
    // Vertex at x* = −b / (2a), value y1 − b² / (4a): a maximum when a < 0, a minimum when
    // a > 0 (one test of the curvature serves both sides).
    if a < 0.0 && b.abs() <= -2.0 * a {
        ((y1 - b * b / (4.0 * a)).max(hi), lo)
    } else if a > 0.0 && b.abs() <= 2.0 * a {
        (hi, (y1 - b * b / (4.0 * a)).min(lo))
    } else {
        (hi, lo)
    }
}

/// Largest value of the parabola through (−1, y0), (0, y1), (1, y2) on [−1, 1], or the largest
/// sample when the parabola has no maximum inside.
#[cfg(test)]
fn window_peak(y0: f64, y1: f64, y2: f64) -> f64 {
    window_extremes(y0, y1, y2).0
}

/// J⁺ e for a 3 × n Jacobian given as columns: Jᵀ (J Jᵀ)⁻¹ e (n ≥ 3, the export's formula) or
/// (JᵀJ)⁻¹ Jᵀ e (n < 3, least squares). `None` when the matrix to invert is singular.
fn pinv_apply(cols: &[Vector3<f64>], e: &Vector3<f64>, out: &mut [f64]) -> Option<()> {
    let n = cols.len();
    if n >= 3 {
        let mut jjt = Matrix3::zeros();
        for c in cols {
            jjt += c * c.transpose();
        }
        let y = jjt.try_inverse()? * e;
        for (o, c) in out.iter_mut().zip(cols) {
            *o = c.dot(&y);
        }
    } else {
        let jtj = nalgebra::DMatrix::from_fn(n, n, |i, j| cols[i].dot(&cols[j]));
        let rhs = nalgebra::DVector::from_fn(n, |i, _| cols[i].dot(e));
        let x = jtj.lu().solve(&rhs)?;
        out.copy_from_slice(x.as_slice());
    }
    out.iter().all(|v| v.is_finite()).then_some(())
}

/// Walks the joint configuration along `samples` — (t, foot position, foot velocity) in the
/// trajectory frame, uniform in time — starting from `first_seed` (the stance configuration),
/// and returns the worst joint-limit figures (see the module docs).
///
/// Fails when the continuation loses the curve: Newton does not converge (the foot leaves the
/// leg's reach) or the Jacobian is singular.
pub fn limit_peaks<L, I>(
    leg: &L,
    frame: &TrajectoryFrame,
    first_seed: &[f64],
    samples: I,
    scratch: &mut TrackScratch,
) -> Result<LimitPeaks, KinError>
where
    L: LegModel + ?Sized,
    I: IntoIterator<Item = (f64, [f64; 3], [f64; 3])>,
{
    leg.check_joints(first_seed)?;
    let joints = leg.joints();
    let n = joints.len();
    let s = scratch;
    s.q.clear();
    s.q.extend_from_slice(first_seed);
    for r in &mut s.qd {
        r.clear();
        r.resize(n, 0.0);
    }
    s.window_q.clear();
    s.window_q.resize(n, [0.0; 2]);
    s.window_qd.clear();
    s.window_qd.resize(n, [0.0; 2]);
    s.extremes.clear();
    s.extremes.resize(n, EMPTY_EXTREMES);
    s.dq.clear();
    s.dq.resize(n, 0.0);
    let mut peaks = LimitPeaks {
        position: f64::NEG_INFINITY,
        position_joint: 0,
        rate_ratio: 0.0,
        rate_joint: 0,
        iterations: 0,
    };
    let mut t_prev = f64::NAN;
    for (k, (t, p, v)) in samples.into_iter().enumerate() {
        // Predictor: Adams–Bashforth on the rates of the last samples (order 1, 2, then 3;
        // the grid is uniform). Its error, ~⅜Δt⁴|q⁗| ≈ 3e-5 rad on a 10 ms grid, leaves a
        // foot residual of a few µm, which one Newton step removes.
        if k >= 1 {
            let dt = t - t_prev;
            for i in 0..n {
                let (f1, f2, f3) = (s.qd[2][i], s.qd[1][i], s.qd[0][i]);
                s.q[i] += dt
                    * match k {
                        1 => f1,
                        2 => 1.5 * f1 - 0.5 * f2,
                        _ => (23.0 * f1 - 16.0 * f2 + 5.0 * f3) / 12.0,
                    };
            }
        }
        t_prev = t;
        let target = frame.to_base(Vector3::from(p));
        let mut done = false;
        let mut residual = f64::INFINITY;
        s.qd.rotate_left(1);
        for it in 0..=TRACK_MAX_ITERATIONS {
            let foot = leg.position_and_columns(&s.q, &mut s.cols)?;
            let e = target - foot;
            residual = e.norm();
            if !residual.is_finite() || (it == TRACK_MAX_ITERATIONS && residual > TRACK_TOLERANCE_M)
            {
                break;
            }
            let singular = || KinError::Singular {
                joints: fmt_vec(&s.q),
                sigma_min: 0.0,
            };
            if residual <= TRACK_ONE_STEP_M {
                // Close enough for the last step: q̇ = J⁺ v with this Jacobian (the export's
                // formula; J moves by O(|Δq|) ≲ 1e-4 relative over the step), then the step.
                pinv_apply(&s.cols, &Vector3::from(v), &mut s.qd[2]).ok_or_else(singular)?;
                done = true;
            }
            if residual <= TRACK_TOLERANCE_M {
                break;
            }
            peaks.iterations += 1;
            pinv_apply(&s.cols, &e, &mut s.dq).ok_or_else(singular)?;
            for (q, d) in s.q.iter_mut().zip(&s.dq) {
                *q += d;
            }
            if done {
                break;
            }
        }
        if !done {
            return Err(KinError::Unreachable {
                x: target.x,
                y: target.y,
                z: target.z,
                residual_m: residual,
                best: fmt_vec(&s.q),
                seeds: 1,
            });
        }
        accumulate(
            k,
            &s.q,
            &s.qd[2],
            &mut s.window_q,
            &mut s.window_qd,
            &mut s.extremes,
        );
    }
    finish(peaks, joints, &s.extremes)
}

/// Extremes before the first sample.
const EMPTY_EXTREMES: [f64; 4] = [
    f64::NEG_INFINITY,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::INFINITY,
];

/// Folds sample `k` (positions `q_now`, rates `qd_now`) into the per-joint extremes: the
/// sample itself and, from the third sample on, the parabolic peaks through it and the two
/// before (kept in the windows). The limits are applied once at the end ([`finish`]):
/// x ↦ (x − upper)/range is monotone, so the worst excess is that of the extreme.
fn accumulate(
    k: usize,
    q_now: &[f64],
    qd_now: &[f64],
    window_q: &mut [[f64; 2]],
    window_qd: &mut [[f64; 2]],
    extremes: &mut [[f64; 4]],
) {
    for i in 0..extremes.len() {
        let (q, r) = (q_now[i], qd_now[i]);
        let [q0, q1] = window_q[i];
        let [r0, r1] = window_qd[i];
        let ((q_hi, q_lo), (r_hi, r_lo)) = if k >= 2 {
            (window_extremes(q0, q1, q), window_extremes(r0, r1, r))
        } else {
            ((q, q), (r, r))
        };
        let e = &mut extremes[i];
        e[0] = e[0].max(q_hi);
        e[1] = e[1].min(q_lo);
        e[2] = e[2].max(r_hi);
        e[3] = e[3].min(r_lo);
        window_q[i] = [q1, q];
        window_qd[i] = [r1, r];
    }
}

/// The worst figures from the per-joint extremes (ties go to the first joint); an error when no
/// sample was tracked (the extremes are still their empty values).
fn finish(
    mut peaks: LimitPeaks,
    joints: &[Joint],
    extremes: &[[f64; 4]],
) -> Result<LimitPeaks, KinError> {
    for (i, (j, e)) in joints.iter().zip(extremes).enumerate() {
        let excess = (e[0] - j.upper).max(j.lower - e[1]) / (j.upper - j.lower);
        if excess > peaks.position {
            peaks.position = excess;
            peaks.position_joint = i;
        }
        // max(|hi|, |lo|) over time = max(hi, −lo) for hi ≥ lo.
        let ratio = e[2].max(-e[3]) / j.max_rate;
        if ratio > peaks.rate_ratio {
            peaks.rate_ratio = ratio;
            peaks.rate_joint = i;
        }
    }
    if !peaks.position.is_finite() {
        return Err(KinError::InvalidChain(
            "joint-limit tracking needs at least one sample".into(),
        ));
    }
    Ok(peaks)
}

/// [`limit_peaks`] for a yaw–pitch–pitch leg by its closed-form IK ([`YawPitchPitch`]): the
/// same figures (the branch of `first_seed`, unwrapped from it sample by sample, as the
/// continuation follows it) without Newton iterations; `iterations` is 0.
///
/// Fails when `first_seed` lies on a branch boundary (knee straight or folded, foot on the yaw
/// axis' offset circle), when a sample is out of the branch's reach, or on a singular sample.
pub fn limit_peaks_closed_form<I>(
    ik: &YawPitchPitch,
    frame: &TrajectoryFrame,
    first_seed: &[f64],
    samples: I,
    scratch: &mut TrackScratch,
) -> Result<LimitPeaks, KinError>
where
    I: IntoIterator<Item = (f64, [f64; 3], [f64; 3])>,
{
    let joints = ik.joints();
    let branch = ik.branch_of(first_seed).ok_or_else(|| {
        KinError::InvalidChain(format!(
            "the stance configuration [{}] lies on a boundary between IK branches",
            fmt_vec(first_seed)
        ))
    })?;
    let s = scratch;
    s.window_q.clear();
    s.window_q.resize(3, [0.0; 2]);
    s.window_qd.clear();
    s.window_qd.resize(3, [0.0; 2]);
    s.extremes.clear();
    s.extremes.resize(3, EMPTY_EXTREMES);
    let peaks = LimitPeaks {
        position: f64::NEG_INFINITY,
        position_joint: 0,
        rate_ratio: 0.0,
        rate_joint: 0,
        iterations: 0,
    };
    let mut near = [first_seed[0], first_seed[1], first_seed[2]];
    for (k, (_, p, v)) in samples.into_iter().enumerate() {
        let sol = ik.solve(
            frame.to_base(Vector3::from(p)),
            Vector3::from(v),
            branch,
            &near,
        )?;
        near = sol.q;
        accumulate(
            k,
            &sol.q,
            &sol.qd,
            &mut s.window_q,
            &mut s.window_qd,
            &mut s.extremes,
        );
    }
    finish(peaks, joints, &s.extremes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::illustrative::{STANCE_FOOT_M, dh_rows};
    use crate::{CartesianSample, IkOptions, SerialChain, to_joint_space};

    fn leg() -> (SerialChain, TrajectoryFrame, Vec<f64>) {
        let chain = SerialChain::from_dh(&dh_rows()).unwrap();
        let frame = TrajectoryFrame {
            stance_foot_m: STANCE_FOOT_M,
            start_m: [0.0; 3],
        };
        let stance = chain
            .inverse(
                Vector3::from(STANCE_FOOT_M),
                &[vec![2.29, 0.70, -1.77]],
                &IkOptions::default(),
            )
            .unwrap()
            .joints;
        (chain, frame, stance)
    }

    /// A smooth lift-and-forward arc of duration `dur`, analytic position and velocity.
    fn arc(dur: f64, n: usize) -> Vec<(f64, [f64; 3], [f64; 3])> {
        let w = std::f64::consts::PI / dur;
        (0..n)
            .map(|k| {
                let t = dur * k as f64 / (n - 1) as f64;
                let (s, c) = (w * t).sin_cos();
                let x = 0.06 * (1.0 - c);
                let z = 0.04 * s;
                (t, [x, 0.0, z], [0.06 * w * s, 0.0, 0.04 * w * c])
            })
            .collect()
    }

    fn exported(dur: f64, n: usize) -> crate::JointTrajectory {
        let (chain, frame, stance) = leg();
        let cart: Vec<CartesianSample> = arc(dur, n)
            .into_iter()
            .map(|(t, p, v)| CartesianSample {
                t,
                position: p,
                velocity: v,
                acceleration: [0.0; 3],
            })
            .collect();
        to_joint_space(&chain, &frame, &cart, Some(&stance), &IkOptions::default()).unwrap()
    }

    #[test]
    fn the_peaks_match_the_export_at_the_same_instants() {
        let (chain, frame, stance) = leg();
        let mut s = TrackScratch::default();
        for dur in [1.0, 0.3] {
            let peaks = limit_peaks(&chain, &frame, &stance, arc(dur, 400), &mut s).unwrap();
            let jt = exported(dur, 400);
            let (mut worst_rate, mut worst_pos) = (0.0f64, f64::NEG_INFINITY);
            for smp in &jt.samples {
                for (i, j) in chain.joints().iter().enumerate() {
                    worst_rate = worst_rate.max(smp.velocities[i].abs() / j.max_rate);
                    let q = smp.positions[i];
                    worst_pos = worst_pos.max((q - j.upper).max(j.lower - q) / (j.upper - j.lower));
                }
            }
            // The tracker's parabolic peaks are never below the sampled ones and, on a fine
            // grid, within 1e-5 of them.
            assert!(
                peaks.rate_ratio >= worst_rate - 1e-9,
                "{peaks:?} vs {worst_rate}"
            );
            assert!(
                peaks.rate_ratio - worst_rate < 1e-5,
                "{peaks:?} vs {worst_rate}"
            );
            assert!(
                (peaks.position - worst_pos).abs() < 1e-5,
                "{peaks:?} vs {worst_pos}"
            );
            // Two Newton steps per sample at most on average.
            assert!(peaks.iterations <= 2 * 400, "{peaks:?}");
        }
    }

    #[test]
    fn a_coarse_grid_recovers_the_peak_between_its_samples() {
        let (chain, frame, stance) = leg();
        let mut s = TrackScratch::default();
        let fine = limit_peaks(&chain, &frame, &stance, arc(0.5, 2001), &mut s).unwrap();
        let coarse = limit_peaks(&chain, &frame, &stance, arc(0.5, 51), &mut s).unwrap();
        let jt = exported(0.5, 51);
        let sampled = jt
            .samples
            .iter()
            .flat_map(|smp| {
                chain
                    .joints()
                    .iter()
                    .zip(&smp.velocities)
                    .map(|(j, r)| r.abs() / j.max_rate)
            })
            .fold(0.0f64, f64::max);
        // The coarse samples miss part of the peak; the parabolas recover it (from above:
        // a parabola through samples near a smooth maximum overshoots by O(Δt³)).
        let miss = fine.rate_ratio - sampled;
        assert!(miss > 0.0, "the test arc peaks between the 10 ms samples");
        assert!(
            coarse.rate_ratio >= fine.rate_ratio - 0.1 * miss
                && coarse.rate_ratio - fine.rate_ratio < 1e-4,
            "fine {fine:?}, coarse {coarse:?}, sampled {sampled}"
        );
    }

    #[test]
    fn the_closed_form_gives_the_continuations_peaks() {
        let (chain, frame, stance) = leg();
        let ik = YawPitchPitch::of(&chain).expect("the illustrative leg is yaw-pitch-pitch");
        let mut s = TrackScratch::default();
        for (dur, n) in [(1.0, 400), (0.3, 400), (0.5, 51), (0.25, 101)] {
            let a = limit_peaks(&chain, &frame, &stance, arc(dur, n), &mut s).unwrap();
            let b = limit_peaks_closed_form(&ik, &frame, &stance, arc(dur, n), &mut s).unwrap();
            // The continuation stops at a 1e-9 m residual (~1e-8 rad); its rates use the
            // Jacobian before the last Newton step (~1e-6 of the rate on a 10 ms grid).
            assert!((a.position - b.position).abs() < 1e-7, "{a:?} vs {b:?}");
            assert!((a.rate_ratio - b.rate_ratio).abs() < 1e-5, "{a:?} vs {b:?}");
            assert_eq!(
                (a.position_joint, a.rate_joint),
                (b.position_joint, b.rate_joint)
            );
            assert_eq!(b.iterations, 0);
        }
        let far = vec![
            (0.0, [0.0, 0.0, 0.0], [0.0; 3]),
            (0.01, [0.0, 0.0, 0.5], [0.0; 3]),
        ];
        let e = limit_peaks_closed_form(&ik, &frame, &stance, far, &mut s);
        assert!(matches!(e, Err(KinError::Unreachable { .. })), "{e:?}");
    }

    #[test]
    #[allow(clippy::needless_range_loop)] // joint i of three parallel arrays
    fn the_closed_form_matches_the_export_at_the_same_instants() {
        let (chain, frame, stance) = leg();
        let ik = YawPitchPitch::of(&chain).unwrap();
        let jt = exported(0.3, 400);
        for (smp, (_, p, v)) in jt.samples.iter().zip(arc(0.3, 400)) {
            let b = ik.branch_of(&stance).unwrap();
            let q = [smp.positions[0], smp.positions[1], smp.positions[2]];
            let sol = ik
                .solve(frame.to_base(Vector3::from(p)), Vector3::from(v), b, &q)
                .unwrap();
            for i in 0..3 {
                // The export's IK converges to 1e-11 m; its rates are J⁺v at its q.
                assert!((sol.q[i] - q[i]).abs() < 1e-8, "{sol:?} vs {smp:?}");
                assert!(
                    (sol.qd[i] - smp.velocities[i]).abs() < 1e-7 * smp.velocities[i].abs().max(1.0),
                    "{sol:?} vs {smp:?}"
                );
            }
        }
    }

    #[test]
    fn a_curve_out_of_reach_is_an_error() {
        let (chain, frame, stance) = leg();
        let far = vec![
            (0.0, [0.0, 0.0, 0.0], [0.0; 3]),
            (0.01, [0.0, 0.0, 0.5], [0.0; 3]),
        ];
        let e = limit_peaks(&chain, &frame, &stance, far, &mut TrackScratch::default());
        assert!(matches!(e, Err(KinError::Unreachable { .. })), "{e:?}");
    }

    #[test]
    fn the_window_peak_is_the_parabola_vertex() {
        // y = 1 − x² sampled at −1, 0, 1 with an offset vertex: y = 1 − (x − 0.25)².
        let f = |x: f64| 1.0 - (x - 0.25) * (x - 0.25);
        assert!((window_peak(f(-1.0), f(0.0), f(1.0)) - 1.0).abs() < 1e-12);
        // Monotone samples: the largest sample.
        assert_eq!(window_peak(0.0, 1.0, 2.0), 2.0);
        // A minimum: the largest sample.
        assert_eq!(window_peak(1.0, 0.0, 1.0), 1.0);
    }
}
