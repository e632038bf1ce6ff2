//! The trajectory frame and the foot position and velocity limits P_pl and V_pl of the paper
//! (Eqs. foot_pos_limit and foot_vel_limit), found by a dense joint-space grid and a local
//! pattern-search refinement.
//!
//! # What is maximised
//!
//! Positions are in the **trajectory frame**: p_traj = start + (FK(q) − stance), where
//! `stance` is the stance foot position at the start of detachment in the leg's base frame and
//! `start` is P0 in the trajectory frame (the base axes are taken parallel to the trajectory
//! axes: x forward along the wall, z out of the wall). The feasible set is the joint box
//! lower ≤ q ≤ upper intersected with the paper's condition z(q) − x(q) ≤ 0 (both in the
//! trajectory frame). Then, separately per component:
//!
//! * P_pl,x = max x(q) and P_pl,z = max z(q) over the feasible set ("forward and upward
//!   reach"; the two maxima are generally attained at different joint vectors, both reported);
//! * V_pl,x = max over q in the feasible set and −q̇max ≤ q̇ ≤ q̇max of |v_x| = |J_x(q) q̇|,
//!   which for a box on q̇ is Σ_i |J_xi(q)|·q̇max_i at q̇_i = sign(J_xi)·q̇max_i; likewise V_pl,z
//!   with row z of the Jacobian.
//!
//! y is not constrained (the paper's limits are planar boxes in x–z); the y of each attaining
//! configuration is reported. Each limit is multiplied by its safety factor (paper: 0.85 for
//! positions, 0.80 for velocities).
//!
//! # Method and resolution
//!
//! 1. A uniform grid over the joint box with `grid_per_joint` values per joint, both limits
//!    included (default: the largest count with at most `max_grid_points` = 32 768 points,
//!    i.e. 32 per joint for three joints).
//! 2. From the best `starts` (default 2) feasible grid points of each objective, a pattern
//!    search polling the full stencil q + (−h_i, 0, +h_i) per joint (3^dof − 1 neighbours, so
//!    it can slide diagonally along the z ≤ x boundary) plus 16 seeded random directions
//!    scaled by h (for the narrow feasible cones along that boundary): moves that would leave the box stop
//!    at the limit, the best neighbour that stays feasible and improves the objective is
//!    taken, and all h_i (initially one grid step) are halved when none does, down to
//!    `step_tol_rad` (default 1e-9 rad).
//! 3. A projected-gradient polish of each result (central finite-difference gradients, the
//!    objective's gradient projected onto the tangent of z − x = 0 where that constraint is
//!    active, backtracking steps restored onto z ≤ x, joints kept in the box, only feasible
//!    improvements accepted), which converges along the constraint boundary where a pattern
//!    search stalls. The best result over the starts is reported.
//!
//! The refinement is local, so the result is the best of the local maxima near the best grid
//! points; a narrow global peak between grid points could be missed (raise the grid size).
//! The velocity objectives are not differentiable where a Jacobian entry crosses zero; there
//! the polish may stop early and the pattern-search result stands.

use crate::error::KinError;
use crate::model::LegModel;
use nalgebra::Vector3;
use serde::Serialize;

/// The trajectory frame: P0 in the leg base frame (`stance_foot_m`) and in the trajectory
/// frame (`start_m`); axes parallel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrajectoryFrame {
    /// Stance foot position at the start of detachment, leg base frame, m.
    pub stance_foot_m: [f64; 3],
    /// The same point in the trajectory frame (the profile's P0), m.
    pub start_m: [f64; 3],
}

impl TrajectoryFrame {
    /// Base-frame point → trajectory frame.
    pub fn to_trajectory(&self, p: Vector3<f64>) -> Vector3<f64> {
        Vector3::from(self.start_m) + p - Vector3::from(self.stance_foot_m)
    }

    /// Trajectory-frame point → base frame.
    pub fn to_base(&self, p: Vector3<f64>) -> Vector3<f64> {
        Vector3::from(self.stance_foot_m) + p - Vector3::from(self.start_m)
    }
}

/// Settings of the limit search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LimitOptions {
    /// Grid values per joint; `None` = derived from `max_grid_points`.
    pub grid_per_joint: Option<usize>,
    /// Largest grid size when `grid_per_joint` is `None`.
    pub max_grid_points: usize,
    /// Refinement starts per objective.
    pub starts: usize,
    /// Refinement stops when every step is below this, rad (or m).
    pub step_tol_rad: f64,
    /// Position safety factor (paper: 0.85).
    pub position_safety: f64,
    /// Velocity safety factor (paper: 0.80).
    pub velocity_safety: f64,
}

impl Default for LimitOptions {
    fn default() -> Self {
        LimitOptions {
            grid_per_joint: None,
            max_grid_points: 32_768,
            starts: 2,
            step_tol_rad: 1e-9,
            position_safety: 0.85,
            velocity_safety: 0.80,
        }
    }
}

/// One maximum and the configuration attaining it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Attained {
    /// The maximum before the safety factor, m or m/s.
    pub raw: f64,
    /// After the safety factor.
    pub limit: f64,
    /// Joint values attaining it, rad or m.
    pub joints: Vec<f64>,
    /// Joint rates attaining it (velocity limits only), rad/s or m/s.
    pub joint_rates: Option<Vec<f64>>,
    /// Foot position there, trajectory frame, m.
    pub foot_m: [f64; 3],
}

/// P_pl and V_pl with their configurations and the search that found them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FootLimitsReport {
    /// Joint names, base to foot.
    pub joint_names: Vec<String>,
    /// P_pl,x: largest forward reach.
    pub position_x: Attained,
    /// P_pl,z: largest lift.
    pub position_z: Attained,
    /// V_pl,x: largest |v_x|.
    pub velocity_x: Attained,
    /// V_pl,z: largest |v_z|.
    pub velocity_z: Attained,
    /// Position safety factor applied.
    pub position_safety: f64,
    /// Velocity safety factor applied.
    pub velocity_safety: f64,
    /// Grid values per joint.
    pub grid_per_joint: usize,
    /// Grid points evaluated.
    pub grid_points: usize,
    /// Kinematics evaluations in total (grid + refinement).
    pub evaluations: usize,
    /// Refinement step tolerance, rad.
    pub step_tol_rad: f64,
    /// The method in words.
    pub method: String,
}

impl FootLimitsReport {
    /// P_pl = (x, z) after the safety factor, m.
    pub fn position_m(&self) -> [f64; 2] {
        [self.position_x.limit, self.position_z.limit]
    }
    /// P_pl before the safety factor, m.
    pub fn raw_position_m(&self) -> [f64; 2] {
        [self.position_x.raw, self.position_z.raw]
    }
    /// V_pl = (x, z) after the safety factor, m/s.
    pub fn velocity_mps(&self) -> [f64; 2] {
        [self.velocity_x.limit, self.velocity_z.limit]
    }
    /// V_pl before the safety factor, m/s.
    pub fn raw_velocity_mps(&self) -> [f64; 2] {
        [self.velocity_x.raw, self.velocity_z.raw]
    }
}

/// The four objectives, evaluated at once.
struct Eval {
    feasible: bool,
    values: [f64; 4],
    foot: Vector3<f64>,
}

/// Evaluates the objectives with a reusable column buffer.
struct Evaluator<'a> {
    leg: &'a dyn LegModel,
    frame: &'a TrajectoryFrame,
    rates: Vec<f64>,
    cols: Vec<Vector3<f64>>,
    count: usize,
}

impl Evaluator<'_> {
    fn eval(&mut self, q: &[f64]) -> Result<Eval, KinError> {
        self.count += 1;
        let p = self.leg.position_and_columns(q, &mut self.cols)?;
        let p = self.frame.to_trajectory(p);
        let mut vx = 0.0;
        let mut vz = 0.0;
        for (c, r) in self.cols.iter().zip(&self.rates) {
            vx += c.x.abs() * r;
            vz += c.z.abs() * r;
        }
        Ok(Eval {
            feasible: p.z - p.x <= 0.0,
            values: [p.x, p.z, vx, vz],
            foot: p,
        })
    }
}

/// Computes P_pl and V_pl of `leg` in `frame` (see the module docs for the definitions).
pub fn foot_limits(
    leg: &dyn LegModel,
    frame: &TrajectoryFrame,
    opts: &LimitOptions,
) -> Result<FootLimitsReport, KinError> {
    for (what, v) in [
        ("position_safety", opts.position_safety),
        ("velocity_safety", opts.velocity_safety),
    ] {
        if !(v > 0.0 && v <= 1.0) {
            return Err(KinError::InvalidChain(format!(
                "{what} must be in (0, 1], got {v}"
            )));
        }
    }
    if frame
        .stance_foot_m
        .iter()
        .chain(&frame.start_m)
        .any(|v| !v.is_finite())
    {
        return Err(KinError::InvalidChain(
            "the stance foot position and start point must be finite".into(),
        ));
    }
    let joints = leg.joints();
    let n = joints.len();
    let g = match opts.grid_per_joint {
        Some(g) => g,
        None => {
            let mut g = 2usize;
            while (g + 1)
                .checked_pow(n as u32)
                .is_some_and(|t| t <= opts.max_grid_points)
            {
                g += 1;
            }
            g
        }
    };
    if g < 2 {
        return Err(KinError::InvalidChain(format!(
            "grid_per_joint must be at least 2, got {g}"
        )));
    }
    let total = g
        .checked_pow(n as u32)
        .filter(|t| *t <= 50_000_000)
        .ok_or_else(|| KinError::InvalidChain(format!("a grid of {g}^{n} points is too large")))?;
    let rates: Vec<f64> = joints.iter().map(|j| j.max_rate).collect();
    let steps: Vec<f64> = joints
        .iter()
        .map(|j| (j.upper - j.lower) / (g - 1) as f64)
        .collect();
    let starts = opts.starts.max(1);
    // Best `starts` feasible grid points per objective: (value, q).
    let mut best: [Vec<(f64, Vec<f64>)>; 4] = Default::default();
    let mut q = vec![0.0; n];
    let mut idx = vec![0usize; n];
    let mut ev = Evaluator {
        leg,
        frame,
        rates: rates.clone(),
        cols: Vec::with_capacity(2 * n),
        count: 0,
    };
    let mut any_feasible = false;
    for _ in 0..total {
        for i in 0..n {
            q[i] = if idx[i] == g - 1 {
                joints[i].upper
            } else {
                joints[i].lower + idx[i] as f64 * steps[i]
            };
        }
        let e = ev.eval(&q)?;
        if e.feasible {
            any_feasible = true;
            for (k, list) in best.iter_mut().enumerate() {
                let v = e.values[k];
                if list.len() < starts || v > list[list.len() - 1].0 {
                    let pos = list.iter().position(|(b, _)| v > *b).unwrap_or(list.len());
                    list.insert(pos, (v, q.clone()));
                    list.truncate(starts);
                }
            }
        }
        // Odometer increment.
        for i in (0..n).rev() {
            idx[i] += 1;
            if idx[i] < g {
                break;
            }
            idx[i] = 0;
        }
    }
    if !any_feasible {
        return Err(KinError::NoFeasibleConfiguration { points: total });
    }
    let mut results = Vec::with_capacity(4);
    for (k, list) in best.iter().enumerate() {
        let mut top: Option<(f64, Vec<f64>)> = None;
        for (v0, q0) in list {
            let (v, qr) = refine(&mut ev, k, q0.clone(), *v0, &steps, opts.step_tol_rad)?;
            let (v, qr) = polish(&mut ev, k, qr, v)?;
            if top.as_ref().is_none_or(|(b, _)| v > *b) {
                top = Some((v, qr));
            }
        }
        let (v, qr) = top.ok_or(KinError::NoFeasibleConfiguration { points: total })?;
        let e = ev.eval(&qr)?;
        let safety = if k < 2 {
            opts.position_safety
        } else {
            opts.velocity_safety
        };
        let joint_rates = if k >= 2 {
            let jac = leg.kinematics(&qr)?.jacobian;
            let row = if k == 2 { 0 } else { 2 };
            Some(
                (0..n)
                    .map(|i| {
                        if jac[(row, i)] < 0.0 {
                            -rates[i]
                        } else {
                            rates[i]
                        }
                    })
                    .collect(),
            )
        } else {
            None
        };
        results.push(Attained {
            raw: v,
            limit: v * safety,
            joints: qr,
            joint_rates,
            foot_m: [e.foot.x, e.foot.y, e.foot.z],
        });
    }
    let mut it = results.into_iter();
    let (Some(px), Some(pz), Some(vx), Some(vz)) = (it.next(), it.next(), it.next(), it.next())
    else {
        return Err(KinError::InvalidChain(
            "internal: missing limit result".into(),
        ));
    };
    Ok(FootLimitsReport {
        joint_names: leg.joint_names(),
        position_x: px,
        position_z: pz,
        velocity_x: vx,
        velocity_z: vz,
        position_safety: opts.position_safety,
        velocity_safety: opts.velocity_safety,
        grid_per_joint: g,
        grid_points: total,
        evaluations: ev.count,
        step_tol_rad: opts.step_tol_rad,
        method: format!(
            "uniform joint grid {g}^{n} = {total} points (limits included), then pattern search (full 3^n stencil + 16 seeded random directions) from the best {starts} feasible grid points per objective, steps halved from one grid step down to {:.0e} rad, then a projected-gradient polish; feasible set = joint box with z <= x in the trajectory frame; y unconstrained",
            opts.step_tol_rad
        ),
    })
}

/// Random poll directions per pattern-search iteration.
const RANDOM_POLLS: usize = 16;

/// Pattern search maximising objective `k` from a feasible `q`, polling the full stencil of
/// 3^dof − 1 neighbours q + (±h_i or 0) (diagonal moves let it slide along the z ≤ x
/// boundary); the best improving feasible neighbour is taken, and all steps are halved when
/// none improves.
fn refine(
    ev: &mut Evaluator<'_>,
    k: usize,
    mut q: Vec<f64>,
    mut value: f64,
    steps: &[f64],
    tol: f64,
) -> Result<(f64, Vec<f64>), KinError> {
    let joints = ev.leg.joints();
    let n = q.len();
    let stencil = 3usize.pow(n as u32);
    let mut h: Vec<f64> = steps.to_vec();
    let mut guard = 0usize;
    let mut c = vec![0.0; n];
    let mut rng: u64 = 0x9E37_79B9_7F4A_7C15 ^ (k as u64 + 1);
    while h.iter().any(|s| *s > tol) && guard < 10_000 {
        guard += 1;
        let mut best: Option<(f64, Vec<f64>)> = None;
        for code in 0..stencil {
            let mut m = code;
            let mut moved = false;
            for i in 0..n {
                let d = (m % 3) as f64 - 1.0;
                m /= 3;
                // A move past a limit stops at the limit (the search stays in the box).
                c[i] = (q[i] + d * h[i]).clamp(joints[i].lower, joints[i].upper);
                moved |= c[i] != q[i];
            }
            if !moved {
                continue;
            }
            let e = ev.eval(&c)?;
            let top = best.as_ref().map_or(value, |b| b.0);
            if e.feasible && e.values[k] > top {
                best = Some((e.values[k], c.clone()));
            }
        }
        // Plus random directions (deterministic), which reach the narrow feasible cones along
        // the z <= x boundary that the coordinate stencil misses.
        for _ in 0..RANDOM_POLLS {
            for i in 0..n {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                let d = (rng >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
                c[i] = (q[i] + d * h[i]).clamp(joints[i].lower, joints[i].upper);
            }
            let e = ev.eval(&c)?;
            let top = best.as_ref().map_or(value, |b| b.0);
            if e.feasible && e.values[k] > top {
                best = Some((e.values[k], c.clone()));
            }
        }
        match best {
            Some((v, qb)) => {
                value = v;
                q = qb;
            }
            None => {
                for s in h.iter_mut() {
                    *s *= 0.5;
                }
            }
        }
    }
    Ok((value, q))
}

/// Value of objective `k` and of the constraint g = z − x at `q`.
fn f_and_g(ev: &mut Evaluator<'_>, k: usize, q: &[f64]) -> Result<(f64, f64), KinError> {
    let e = ev.eval(q)?;
    Ok((e.values[k], e.foot.z - e.foot.x))
}

/// Projected-gradient polish of a pattern-search result: central finite-difference gradients
/// of the objective and of g = z − x, the objective's gradient projected onto the tangent of
/// g when g is active and the gradient points out of the feasible set, a backtracking step
/// restored onto g ≤ 0 by Newton steps along ∇g, joints kept in the box. Only feasible
/// improvements are accepted, so the result is never worse than the input.
fn polish(
    ev: &mut Evaluator<'_>,
    k: usize,
    mut q: Vec<f64>,
    mut value: f64,
) -> Result<(f64, Vec<f64>), KinError> {
    let joints = ev.leg.joints();
    let n = q.len();
    let h = 1e-7;
    let mut alpha = 1e-2;
    let clamp = |q: &mut [f64]| {
        for (v, j) in q.iter_mut().zip(joints) {
            *v = v.clamp(j.lower, j.upper);
        }
    };
    for _ in 0..200 {
        let (_, g0) = f_and_g(ev, k, &q)?;
        let mut gf = vec![0.0; n];
        let mut gg = vec![0.0; n];
        for i in 0..n {
            let lo = (q[i] - h).max(joints[i].lower);
            let hi = (q[i] + h).min(joints[i].upper);
            if hi <= lo {
                continue;
            }
            let mut a = q.clone();
            a[i] = lo;
            let mut b = q.clone();
            b[i] = hi;
            let (fa, ga) = f_and_g(ev, k, &a)?;
            let (fb, gb) = f_and_g(ev, k, &b)?;
            gf[i] = (fb - fa) / (hi - lo);
            gg[i] = (gb - ga) / (hi - lo);
        }
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let gg2 = dot(&gg, &gg);
        let mut d = gf.clone();
        if g0 > -1e-9 && gg2 > 0.0 && dot(&gf, &gg) > 0.0 {
            let c = dot(&gf, &gg) / gg2;
            for (di, gi) in d.iter_mut().zip(&gg) {
                *di -= c * gi;
            }
        }
        for i in 0..n {
            if (q[i] <= joints[i].lower && d[i] < 0.0) || (q[i] >= joints[i].upper && d[i] > 0.0) {
                d[i] = 0.0;
            }
        }
        let dn = dot(&d, &d).sqrt();
        if dn.is_nan() || dn <= 1e-14 {
            break;
        }
        let mut accepted = false;
        while alpha > 1e-12 {
            let mut c: Vec<f64> = q.iter().zip(&d).map(|(a, b)| a + alpha * b / dn).collect();
            clamp(&mut c);
            let (mut fc, mut gc) = f_and_g(ev, k, &c)?;
            let mut tries = 0;
            while gc > 0.0 && gg2 > 0.0 && tries < 4 {
                for (ci, gi) in c.iter_mut().zip(&gg) {
                    *ci -= (gc + 1e-15) / gg2 * gi;
                }
                clamp(&mut c);
                (fc, gc) = f_and_g(ev, k, &c)?;
                tries += 1;
            }
            if gc <= 0.0 && fc > value {
                q = c;
                value = fc;
                alpha *= 2.0;
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    Ok((value, q))
}
