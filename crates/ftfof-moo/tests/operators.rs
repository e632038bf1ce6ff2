//! SBX, PM, duplicate elimination and sampling edge cases, checked against the formulas of
//! pymoo 0.6.2's `cross_sbx` / `mut_pm` evaluated independently here with scripted random
//! numbers.

use std::convert::Infallible;

use ftfof_moo::Matrix;
use ftfof_moo::operators::{
    Pm, Sbx, concatenated_permutations, float_random_sampling, is_close, pm_mutate,
    random_permutation, sbx_mating, unique_rows,
};
use rand::{SeedableRng, TryRng};
use rand_chacha::ChaCha8Rng;

/// An RNG that returns scripted uniform numbers in [0, 1) (exactly representable on the 53-bit
/// grid that `rng.random::<f64>()` uses).
struct Scripted {
    values: Vec<f64>,
    next: usize,
}

impl Scripted {
    fn new(values: &[f64]) -> Self {
        Self {
            values: values.to_vec(),
            next: 0,
        }
    }
    fn used(&self) -> usize {
        self.next
    }
}

impl TryRng for Scripted {
    type Error = Infallible;
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok((self.try_next_u64()? >> 32) as u32)
    }
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        let u = self.values[self.next];
        self.next += 1;
        Ok(((u * (1u64 << 53) as f64) as u64) << 11)
    }
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for b in dst {
            *b = self.try_next_u32()? as u8;
        }
        Ok(())
    }
}

/// pymoo's `calc_betaq`, written out separately from the crate's.
fn betaq(beta: f64, r: f64, eta: f64) -> f64 {
    let alpha = 2.0 - beta.powf(-(eta + 1.0));
    if r <= 1.0 / alpha {
        (r * alpha).powf(1.0 / (eta + 1.0))
    } else {
        (1.0 / (2.0 - r * alpha)).powf(1.0 / (eta + 1.0))
    }
}

#[test]
fn sbx_one_variable_matches_formula_and_exchange_rule() {
    let (xl, xu) = ([0.0], [1.0]);
    let params = Sbx::default();
    let eta = 15.0;
    for &(p1, p2, r, exch) in &[
        (0.2, 0.6, 0.25, 0.75), // p1 < p2, no exchange
        (0.2, 0.6, 0.25, 0.25), // p1 < p2, exchange
        (0.6, 0.2, 0.75, 0.75), // p1 > p2
        (0.6, 0.2, 0.75, 0.25),
        (0.05, 0.95, 0.5, 0.9),
    ] {
        // draws: do-crossover (< 0.9), cross this variable (< 0.5), r, exchange.
        let mut rng = Scripted::new(&[0.1, 0.1, r, exch]);
        let (mut c1, mut c2) = ([0.0], [0.0]);
        sbx_mating(&[p1], &[p2], &xl, &xu, &params, &mut rng, &mut c1, &mut c2);
        assert_eq!(rng.used(), 4);
        let (y1, y2) = (p1.min(p2), p1.max(p2));
        let d = y2 - y1;
        let k1 = 0.5 * ((y1 + y2) - betaq(1.0 + 2.0 * (y1 - xl[0]) / d, r, eta) * d);
        let k2 = 0.5 * ((y1 + y2) + betaq(1.0 + 2.0 * (xu[0] - y2) / d, r, eta) * d);
        // pymoo's net effect: child 1 gets the lower-side child unless U < prob_bin.
        let (e1, e2) = if exch < 0.5 { (k2, k1) } else { (k1, k2) };
        assert_eq!(c1[0], e1.clamp(0.0, 1.0), "p1={p1} p2={p2} exch={exch}");
        assert_eq!(c2[0], e2.clamp(0.0, 1.0));
        assert!(k1 <= y1 + 1e-12 || k1 < k2, "c1 is the lower child");
    }
}

#[test]
fn sbx_skips_equal_bounds_and_near_identical_parents() {
    let params = Sbx {
        prob: 1.0,
        prob_var: 1.0,
        ..Sbx::default()
    };
    let xl = [0.0, 2.0, 0.0];
    let xu = [1.0, 2.0, 1.0];
    let p1 = [0.3, 2.0, 0.5];
    let p2 = [0.3 + 1e-15, 2.0, 0.9];
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..200 {
        let (mut c1, mut c2) = ([0.0; 3], [0.0; 3]);
        sbx_mating(&p1, &p2, &xl, &xu, &params, &mut rng, &mut c1, &mut c2);
        // |p1 - p2| <= 1e-14: copied.
        assert_eq!((c1[0], c2[0]), (p1[0], p2[0]));
        // xl == xu: copied.
        assert_eq!((c1[1], c2[1]), (2.0, 2.0));
        assert!((0.0..=1.0).contains(&c1[2]) && (0.0..=1.0).contains(&c2[2]));
    }
    // |p1 - p2| just above the threshold is crossed.
    let p2 = [0.3 + 1e-13, 2.0, 0.9];
    let mut changed = false;
    for _ in 0..50 {
        let (mut c1, mut c2) = ([0.0; 3], [0.0; 3]);
        sbx_mating(&p1, &p2, &xl, &xu, &params, &mut rng, &mut c1, &mut c2);
        changed |= c1[0] != p1[0] || c2[0] != p2[0];
    }
    assert!(changed);
}

#[test]
fn sbx_clamps_to_bounds_and_copies_without_crossover() {
    let xl = [0.0, -1.0];
    let xu = [1.0, 1.0];
    let params = Sbx {
        prob: 1.0,
        prob_var: 1.0,
        eta: 0.0, // widest spread
        ..Sbx::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..2000 {
        let (mut c1, mut c2) = ([0.0; 2], [0.0; 2]);
        sbx_mating(
            &[0.0, 0.99],
            &[1.0, 1.0],
            &xl,
            &xu,
            &params,
            &mut rng,
            &mut c1,
            &mut c2,
        );
        for c in [c1, c2] {
            for j in 0..2 {
                assert!(c[j] >= xl[j] && c[j] <= xu[j], "{c:?}");
            }
        }
    }
    // The most extreme uniform draw (r = 1 − 2⁻⁵³) with parents hugging the bounds: the bounded
    // spread reaches the bound itself, and clamping keeps rounding from overshooting it.
    let r_max = 1.0 - f64::EPSILON / 2.0;
    for &(a, b) in &[(1e-9, 0.5), (0.5, 1.0 - 1e-9), (1e-300, 1.0)] {
        let mut rng = Scripted::new(&[0.0, 0.0, r_max, 0.9, 0.9, 0.9]);
        let (mut c1, mut c2) = ([0.0], [0.0]);
        let p = Sbx {
            prob: 1.0,
            prob_var: 1.0,
            ..Sbx::default()
        };
        sbx_mating(&[a], &[b], &[0.0], &[1.0], &p, &mut rng, &mut c1, &mut c2);
        assert!((0.0..=1.0).contains(&c1[0]) && (0.0..=1.0).contains(&c2[0]));
        assert!(c1[0] < 1e-6 && c2[0] > 1.0 - 1e-6, "{c1:?} {c2:?}");
    }
    // prob = 0: parents copied unchanged, one draw used.
    let params = Sbx {
        prob: 0.0,
        ..Sbx::default()
    };
    let mut rng = Scripted::new(&[0.5]);
    let (mut c1, mut c2) = ([0.0; 2], [0.0; 2]);
    sbx_mating(
        &[0.1, 0.2],
        &[0.7, 0.8],
        &xl,
        &xu,
        &params,
        &mut rng,
        &mut c1,
        &mut c2,
    );
    assert_eq!((c1, c2), ([0.1, 0.2], [0.7, 0.8]));
    assert_eq!(rng.used(), 1);
}

#[test]
fn pm_matches_formula_both_branches() {
    let eta = 20.0;
    let params = Pm {
        prob: 0.9,
        eta,
        prob_var: None,
    };
    let (xl, xu) = ([-2.0], [6.0]);
    for &(x, r) in &[
        (1.0, 0.3),
        (1.0, 0.8),
        (-1.9, 0.01),
        (5.9, 0.99),
        (2.0, 0.5),
    ] {
        // draws: mutate individual (< 0.9), mutate variable (< prob_var = 1), r.
        let mut rng = Scripted::new(&[0.5, 0.1, r]);
        let mut v = [x];
        pm_mutate(&mut v, &xl, &xu, &params, params.prob_var_for(1), &mut rng);
        let d1 = (x - xl[0]) / (xu[0] - xl[0]);
        let d2 = (xu[0] - x) / (xu[0] - xl[0]);
        let p = 1.0 / (eta + 1.0);
        let dq = if r <= 0.5 {
            (2.0 * r + (1.0 - 2.0 * r) * (1.0 - d1).powf(eta + 1.0)).powf(p) - 1.0
        } else {
            1.0 - (2.0 * (1.0 - r) + 2.0 * (r - 0.5) * (1.0 - d2).powf(eta + 1.0)).powf(p)
        };
        let expect = (x + dq * 8.0).clamp(xl[0], xu[0]);
        assert_eq!(v[0], expect, "x={x} r={r}");
        assert!(v[0] >= xl[0] && v[0] <= xu[0]);
    }
}

#[test]
fn pm_probabilities_and_fixed_variables() {
    let params = Pm::default();
    assert_eq!(params.prob_var_for(1), 0.5);
    assert_eq!(params.prob_var_for(2), 0.5);
    assert_eq!(params.prob_var_for(12), 1.0 / 12.0);
    // The individual is skipped when U >= 0.9: one draw, nothing changes.
    let mut rng = Scripted::new(&[0.95]);
    let mut v = [0.5, 0.5];
    pm_mutate(&mut v, &[0.0, 0.0], &[1.0, 1.0], &params, 1.0, &mut rng);
    assert_eq!(v, [0.5, 0.5]);
    assert_eq!(rng.used(), 1);
    // xl == xu is never mutated; values stay in bounds; effective rate ≈ 0.9 · prob_var.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let xl = [0.0, 3.0, 0.0, 0.0];
    let xu = [1.0, 3.0, 1.0, 1.0];
    let mut n_changed = 0;
    let trials = 20_000;
    for _ in 0..trials {
        let mut v = [1.0, 3.0, 0.0, 0.5];
        pm_mutate(&mut v, &xl, &xu, &params, 0.25, &mut rng);
        assert_eq!(v[1], 3.0);
        for j in 0..4 {
            assert!(v[j] >= xl[j] && v[j] <= xu[j]);
        }
        n_changed += usize::from(v[3] != 0.5);
    }
    let rate = n_changed as f64 / trials as f64;
    assert!((rate - 0.9 * 0.25).abs() < 0.015, "rate {rate}");
}

#[test]
fn duplicate_elimination_uses_epsilon_distance() {
    assert!(is_close(&[1.0, 2.0], &[1.0, 2.0], 1e-16));
    assert!(!is_close(&[1.0, 2.0], &[1.0, 2.0 + 1e-15], 1e-16));
    assert!(is_close(&[0.0], &[5e-17], 1e-16));
    let x = Matrix::from_rows(&[
        [0.1, 0.2],
        [0.3, 0.4],
        [0.1, 0.2], // duplicate of row 0
        [0.5, 0.6], // duplicate of the other matrix
        [0.3, 0.4],
    ])
    .unwrap();
    let other = Matrix::from_rows(&[[0.5, 0.6]]).unwrap();
    assert_eq!(unique_rows(&x, &[], 1e-16), vec![0, 1, 3]);
    assert_eq!(unique_rows(&x, &[&other], 1e-16), vec![0, 1]);
}

#[test]
fn sampling_and_permutations() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let x = float_random_sampling(500, &[-1.0, 10.0, 2.0], &[1.0, 20.0, 2.0], &mut rng);
    assert_eq!((x.rows(), x.cols()), (500, 3));
    for r in x.iter_rows() {
        assert!((-1.0..1.0).contains(&r[0]));
        assert!((10.0..20.0).contains(&r[1]));
        assert_eq!(r[2], 2.0);
    }
    let p = random_permutation(50, &mut rng);
    let mut s = p.clone();
    s.sort_unstable();
    assert_eq!(s, (0..50).collect::<Vec<_>>());
    let c = concatenated_permutations(25, 10, &mut rng);
    assert_eq!(c.len(), 25);
    for chunk in c.chunks(10).take(2) {
        let mut s = chunk.to_vec();
        s.sort_unstable();
        assert_eq!(s, (0..10).collect::<Vec<_>>());
    }
    assert!(concatenated_permutations(4, 0, &mut rng).is_empty());
}
