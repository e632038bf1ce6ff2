//! Feasibility against exact arithmetic (issue: half of the feasible trajectories were lost to
//! rounding). For seeded unit-cube points of both built-in profiles, every curve constraint is
//! decided independently of `ftfof_core`'s evaluation: a sample whose value lies within a
//! margin of its bound (far more than any f64 rounding of a quintic) is re-evaluated in exact
//! rational arithmetic from the trajectory's control points (the f64 values the robot is
//! commanded with) at the exact instant i·T/(n − 1); every other sample is decided by its f64
//! value, which cannot be on the wrong side of a bound it is that far from. The property: a
//! rule that holds in exact arithmetic is met by ftfof (g ≤ 0), and the other way round.
//!
//! With the former power-basis (Horner) evaluation this failed at once: z(T3) came out as
//! −6e-17, so `position_box.z_min` rejected trajectories that end exactly on the plate.

use ftfof_core::{BezierTrajectory, FootCurve, N_DECISION, Point3};
use ftfof_profile::climbable::Evaluator;
use ftfof_profile::{EQUALITY_TOLERANCE, Phase, Profile, builtin};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{Signed, Zero};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Within this distance of a bound (m or m/s) a sample is decided exactly.
const MARGIN: f64 = 1e-11;

fn q(v: f64) -> BigRational {
    BigRational::from_float(v).expect("finite")
}

fn binom(n: u32, k: u32) -> BigRational {
    let mut c = BigInt::from(1u32);
    for i in 0..k {
        c = c * BigInt::from(n - i) / BigInt::from(i + 1);
    }
    BigRational::from_integer(c)
}

/// Σ_k C(deg, k) u^k (1 − u)^(deg − k) c_k for rational coefficients.
fn bernstein(c: &[BigRational], u: &BigRational) -> BigRational {
    // The basis sums to 1: equal coefficients (a vertical run, a rest point) give themselves.
    if c.iter().all(|ck| ck == &c[0]) {
        return c[0].clone();
    }
    let deg = (c.len() - 1) as u32;
    let one = BigRational::from_integer(BigInt::from(1));
    let w = &one - u;
    let mut sum = BigRational::zero();
    for (k, ck) in c.iter().enumerate() {
        let k = k as u32;
        let term = binom(deg, k) * pow(u, k) * pow(&w, deg - k) * ck;
        sum += term;
    }
    sum
}

fn pow(x: &BigRational, e: u32) -> BigRational {
    let mut r = BigRational::from_integer(BigInt::from(1));
    for _ in 0..e {
        r *= x;
    }
    r
}

/// Exact position (x, z) and velocity (vx, vz) of sample `i` of `n`.
struct Exact<'a> {
    tr: &'a BezierTrajectory,
    n: usize,
    bounds: [BigRational; 4],
}

impl Exact<'_> {
    /// The exact segment boundaries [0, T1, T2, T3]: both built-in profiles split T in equal
    /// thirds (checked), so T_k = k·T/3 with T the profile's duration.
    fn new(tr: &BezierTrajectory, n: usize) -> Exact<'_> {
        let d = tr.durations();
        assert!(
            d.detachment_s == d.swing_s && d.swing_s == d.adhesion_s,
            "equal thirds"
        );
        let total = q(tr.duration());
        let bounds =
            std::array::from_fn(|k| &total * BigRational::new(BigInt::from(k), BigInt::from(3)));
        Exact { tr, n, bounds }
    }

    fn boundaries(&self) -> &[BigRational; 4] {
        &self.bounds
    }

    /// The exact instant i·T/(n − 1).
    fn instant(&self, i: usize) -> BigRational {
        q(self.tr.duration()) * BigRational::new(BigInt::from(i), BigInt::from(self.n - 1))
    }

    /// (segment, u) of sample `i`; a sample on a join is evaluated at the end of the earlier
    /// segment (the curve is continuous there).
    fn locate(&self, i: usize) -> (usize, BigRational) {
        let b = self.boundaries();
        let t = self.instant(i);
        let k = if t <= b[1] {
            0
        } else if t <= b[2] {
            1
        } else {
            2
        };
        (k, (&t - &b[k]) / (&b[k + 1] - &b[k]))
    }

    /// The phases sample `i` lies in: closed intervals, so a join sample lies in two.
    fn phases(&self, i: usize) -> Vec<Phase> {
        let b = self.boundaries();
        let t = self.instant(i);
        let mut v = Vec::new();
        for (k, ph) in [Phase::Detachment, Phase::Swing, Phase::Adhesion]
            .into_iter()
            .enumerate()
        {
            if t >= b[k] && t <= b[k + 1] {
                v.push(ph);
            }
        }
        v
    }

    /// Coordinate `axis` (0 = x, 2 = z) of the position (`deriv` = 0) or velocity (1).
    fn value(&self, i: usize, axis: usize, deriv: usize) -> BigRational {
        let (k, u) = self.locate(i);
        let seg = self.tr.control_points().segment(k);
        let c: Vec<BigRational> = seg
            .iter()
            .map(|p: &Point3| q(if axis == 0 { p.x } else { p.z }))
            .collect();
        if deriv == 0 {
            bernstein(&c, &u)
        } else {
            let b = self.boundaries();
            let d = &b[k + 1] - &b[k];
            let h: Vec<BigRational> = c
                .windows(2)
                .map(|w| (&w[1] - &w[0]) * BigRational::from_integer(BigInt::from(5)) / &d)
                .collect();
            bernstein(&h, &u)
        }
    }

    /// Exact position of sample i (x, z).
    fn point(&self, i: usize) -> [BigRational; 2] {
        [self.value(i, 0, 0), self.value(i, 2, 0)]
    }
}

/// `value ≤ bound` decided exactly when the f64 value is within MARGIN of it.
fn le(float: f64, bound: f64, exact: impl FnOnce() -> BigRational) -> bool {
    if (float - bound).abs() > MARGIN {
        float <= bound
    } else {
        exact() <= q(bound)
    }
}

/// Whether each named inequality rule and `no_bending` hold in exact arithmetic.
fn exact_rules(p: &Profile, tr: &BezierTrajectory) -> Vec<(String, bool)> {
    let n = p.samples;
    let s = tr.sample(n).unwrap();
    let ex = Exact::new(tr, n);
    let c = &p.constraints;
    let mut out = Vec::new();
    if let Some(b) = &c.position_box {
        for (k, name) in ["x_min", "x_max", "z_min", "z_max"].iter().enumerate() {
            let Some(bound) = b[k] else { continue };
            let axis = if k < 2 { 0 } else { 2 };
            let upper = k % 2 == 1;
            let ok = (0..n).all(|i| {
                let v = if axis == 0 {
                    s.position[i].x
                } else {
                    s.position[i].z
                };
                if upper {
                    le(v, bound, || ex.value(i, axis, 0))
                } else {
                    le(-v, -bound, || -ex.value(i, axis, 0))
                }
            });
            out.push((format!("position_box.{name}"), ok));
        }
    }
    if let Some([lx, lz]) = c.velocity_limit {
        for (name, axis, lim) in [("vx", 0, lx), ("vz", 2, lz)] {
            let ok = (0..n).all(|i| {
                let v = if axis == 0 {
                    s.velocity[i].x
                } else {
                    s.velocity[i].z
                };
                le(v.abs(), lim, || ex.value(i, axis, 1).abs())
            });
            out.push((format!("velocity_limit.{name}"), ok));
        }
    }
    if let Some(depth) = c.press_in_depth_m {
        let ok = (0..n).all(|i| le(-s.position[i].z, depth, || -ex.value(i, 2, 0)));
        out.push(("press_in".into(), ok));
    }
    if let Some([height, max_x]) = c.detachment_corridor {
        // Until the curve first reaches `height`, x ≤ max_x; and it does reach it.
        let below = |i: usize| !le(-s.position[i].z, -height, || -ex.value(i, 2, 0));
        let mut ok_x = true;
        for i in 0..n {
            if !below(i) {
                break;
            }
            ok_x &= le(s.position[i].x, max_x, || ex.value(i, 0, 0));
        }
        out.push(("detachment_corridor.x".into(), ok_x));
        out.push((
            "detachment_corridor.height".into(),
            (0..n).any(|i| !below(i)),
        ));
    }
    if let Some(phases) = &c.no_bending_phases {
        out.push(("no_bending".into(), exact_no_bending(&s, &ex, phases)));
    }
    out
}

/// f_s6 ≤ tolerance, with each step pair's "turns by more than 90°" (a negative dot product)
/// decided exactly where the f64 dot product is small against the step lengths.
fn exact_no_bending(s: &ftfof_core::Samples, ex: &Exact<'_>, phases: &[Phase]) -> bool {
    let all = phases.len() == 3;
    let included: Vec<bool> = (0..s.len())
        .map(|i| all || ex.phases(i).iter().any(|ph| phases.contains(ph)))
        .collect();
    let mut total = 0.0;
    for i in 1..s.len() - 1 {
        if !(included[i - 1] && included[i] && included[i + 1]) {
            continue;
        }
        let d0 = s.position[i] - s.position[i - 1];
        let d1 = s.position[i + 1] - s.position[i];
        let dot = d0.dot(d1);
        let negative = if dot.abs() > 1e-9 * d0.norm() * d1.norm() {
            dot < 0.0
        } else {
            let [a, b, c] = [ex.point(i - 1), ex.point(i), ex.point(i + 1)];
            let e0 = [&b[0] - &a[0], &b[1] - &a[1]];
            let e1 = [&c[0] - &b[0], &c[1] - &b[1]];
            (&e0[0] * &e1[0] + &e0[1] * &e1[1]).is_negative()
        };
        if negative {
            let cos = (dot / (d0.norm() * d1.norm())).clamp(-1.0, 1.0);
            total += (cos.acos() - std::f64::consts::FRAC_PI_2).max(0.0);
        }
    }
    total <= EQUALITY_TOLERANCE
}

fn check_profile(name: &str, draws: usize, seed: u64) -> (usize, usize) {
    let p = builtin(name).unwrap();
    let names = p.constraints.names();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ev = Evaluator::default();
    let (mut exact_feasible, mut ftfof_feasible) = (0, 0);
    for draw in 0..draws {
        let u: [f64; N_DECISION] = std::array::from_fn(|_| rng.random::<f64>());
        let (_, tr) = ev.evaluate(&p, &u).unwrap();
        let exact = exact_rules(&p, &tr);
        let mut all_exact = true;
        let mut all_ours = true;
        for (rule, holds) in &exact {
            let j = names.iter().position(|n| n == rule).unwrap();
            let ng = ev.values.g.len();
            let ours = if j < ng {
                ev.values.g[j] <= 0.0
            } else {
                ev.values.h[j - ng].abs() <= EQUALITY_TOLERANCE
            };
            assert_eq!(
                ours,
                *holds,
                "{name} draw {draw}: rule {rule} is {} in exact arithmetic but ftfof says {} \
                 (g/h = {:?})",
                if *holds { "met" } else { "broken" },
                if ours { "met" } else { "broken" },
                if j < ng {
                    ev.values.g[j]
                } else {
                    ev.values.h[j - ng]
                }
            );
            all_exact &= holds;
            all_ours &= ours;
        }
        exact_feasible += all_exact as usize;
        ftfof_feasible += all_ours as usize;
    }
    eprintln!(
        "{name}: {exact_feasible} of {draws} draws feasible in exact arithmetic, {ftfof_feasible} for ftfof"
    );
    (exact_feasible, ftfof_feasible)
}

#[test]
fn mst_m3f_feasibility_matches_exact_arithmetic() {
    let (exact, ours) = check_profile("mst-m3f", 3000, 20_261_217);
    assert_eq!(exact, ours);
    // About 12.7 % of the unit cube is climbable for MST-M3F (2,532 of 20,000 draws in the
    // independent check that found the bug); a few hundred exact-feasible cases are checked.
    assert!(exact > 250, "{exact} feasible of 3000");
}

#[test]
fn mst_q_feasibility_matches_exact_arithmetic() {
    let (exact, ours) = check_profile("mst-q", 3000, 20_261_218);
    assert_eq!(exact, ours);
    assert!(exact > 200, "{exact} feasible of 3000");
}
