//! Hypervolume and IGD against hand-computed values, analytic fronts and a brute-force
//! inclusion–exclusion reference.

use ftfof_moo::indicators::hypervolume_monte_carlo;
use ftfof_moo::problems::{Dtlz2, Zdt1};
use ftfof_moo::{Matrix, MooError, hypervolume, igd};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn m<const N: usize>(rows: &[[f64; N]]) -> Matrix {
    Matrix::from_rows(rows).unwrap()
}

/// Exact hypervolume by inclusion–exclusion over all subsets (small fronts only).
fn inclusion_exclusion(f: &Matrix, r: &[f64]) -> f64 {
    let n = f.rows();
    let mut total = 0.0;
    for mask in 1u32..(1 << n) {
        let mut corner = vec![f64::NEG_INFINITY; r.len()];
        for i in 0..n {
            if mask & (1 << i) != 0 {
                for (c, v) in corner.iter_mut().zip(f.row(i)) {
                    *c = c.max(*v);
                }
            }
        }
        let vol: f64 = corner
            .iter()
            .zip(r)
            .map(|(c, b)| (b - c).max(0.0))
            .product();
        total += if mask.count_ones() % 2 == 1 {
            vol
        } else {
            -vol
        };
    }
    total
}

#[test]
fn hypervolume_hand_computed() {
    let hv = hypervolume(&m(&[[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]]), &[4.0, 4.0]).unwrap();
    assert!((hv - 6.0).abs() < 1e-12, "{hv}");
    // Dominated, duplicate and out-of-box points change nothing.
    let hv = hypervolume(
        &m(&[
            [1.0, 3.0],
            [2.0, 2.0],
            [2.0, 2.0],
            [3.0, 3.0],
            [3.0, 1.0],
            [5.0, 0.0],
        ]),
        &[4.0, 4.0],
    )
    .unwrap();
    assert!((hv - 6.0).abs() < 1e-12, "{hv}");
    assert_eq!(hypervolume(&m(&[[5.0, 5.0]]), &[4.0, 4.0]).unwrap(), 0.0);
    let hv = hypervolume(&m(&[[0.5, 0.5, 0.5]]), &[1.0, 1.0, 1.0]).unwrap();
    assert!((hv - 0.125).abs() < 1e-15);
    // Two boxes of 0.5 and 0.25 overlapping in 0.125.
    let hv = hypervolume(&m(&[[0.0, 0.0, 0.5], [0.5, 0.5, 0.0]]), &[1.0, 1.0, 1.0]).unwrap();
    assert!((hv - 0.625).abs() < 1e-15, "{hv}");
    // 4-D: a unit hypercube corner point and one dominated point.
    let hv = hypervolume(&m(&[[0.0; 4], [0.5; 4]]), &[1.0; 4]).unwrap();
    assert!((hv - 1.0).abs() < 1e-15);
    assert_eq!(hypervolume(&m(&[[2.0]]), &[3.0]).unwrap(), 1.0);
}

#[test]
fn hypervolume_matches_inclusion_exclusion_in_2_to_6_objectives() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for d in 2..=6 {
        for _ in 0..20 {
            let n = rng.random_range(1..=9usize);
            let rows: Vec<Vec<f64>> = (0..n)
                .map(|_| {
                    // Points near a simplex so that few are dominated.
                    let mut v: Vec<f64> = (0..d).map(|_| rng.random::<f64>()).collect();
                    let s: f64 = v.iter().sum();
                    v.iter_mut().for_each(|x| *x /= s);
                    v
                })
                .collect();
            let f = Matrix::from_rows(&rows).unwrap();
            let r = vec![1.0; d];
            let exact = hypervolume(&f, &r).unwrap();
            let brute = inclusion_exclusion(&f, &r);
            assert!(
                (exact - brute).abs() < 1e-12,
                "d={d} n={n}: {exact} vs {brute}"
            );
        }
    }
}

#[test]
fn hypervolume_of_analytic_fronts() {
    // ZDT1: area under 1.1 above f2 = 1 - sqrt(f1) within the box [0, 1.1]^2:
    // ∫0^1 (0.1 + sqrt(x)) dx + 0.1 * 1.1 = 0.1 + 2/3 + 0.11.
    let exact = 0.1 + 2.0 / 3.0 + 0.11;
    let hv = hypervolume(&Zdt1::new(30).pareto_front(5000), &[1.1, 1.1]).unwrap();
    assert!(hv < exact && exact - hv < 2e-4, "{hv} vs {exact}");
    // DTLZ2: the box minus the unit-sphere octant, 1.1^3 − π/6; a discrete front is below it.
    let exact = 1.1f64.powi(3) - std::f64::consts::PI / 6.0;
    // Finer fronts approach it from below.
    let hv = |p| hypervolume(&Dtlz2::new(10, 3).pareto_front(p), &[1.1, 1.1, 1.1]).unwrap();
    let (h10, h20, h40) = (hv(10), hv(20), hv(40));
    assert!(
        h10 < h20 && h20 < h40 && h40 < exact,
        "{h10} {h20} {h40} vs {exact}"
    );
    assert!(exact - h40 < 0.025, "{h40} vs {exact}");
    assert!(
        (exact - h40) < 0.6 * (exact - h20),
        "{h20} {h40} vs {exact}"
    );
}

#[test]
fn monte_carlo_estimate_is_close_to_exact() {
    let f = Dtlz2::new(10, 4).pareto_front(5);
    let r = [1.2; 4];
    let exact = hypervolume(&f, &r).unwrap();
    let est = hypervolume_monte_carlo(&f, &r, 200_000, 1).unwrap();
    assert!((est - exact).abs() / exact < 0.01, "{est} vs {exact}");
    assert_eq!(
        hypervolume_monte_carlo(&f, &r, 1000, 5).unwrap(),
        hypervolume_monte_carlo(&f, &r, 1000, 5).unwrap()
    );
}

#[test]
fn igd_hand_computed() {
    let front = m(&[[0.0, 0.0]]);
    let reference = m(&[[3.0, 4.0], [0.0, 1.0]]);
    assert!((igd(&front, &reference).unwrap() - 3.0).abs() < 1e-15);
    let front = m(&[[0.0, 1.0], [3.0, 4.0], [9.0, 9.0]]);
    assert_eq!(igd(&front, &reference).unwrap(), 0.0);
    // The analytic front scored against itself.
    let pf = Zdt1::new(30).pareto_front(50);
    assert_eq!(igd(&pf, &pf).unwrap(), 0.0);
}

#[test]
fn indicators_reject_bad_input() {
    let f = m(&[[1.0, 2.0]]);
    assert!(matches!(
        hypervolume(&f, &[1.0]),
        Err(MooError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        hypervolume(&Matrix::zeros(0, 2), &[1.0, 1.0]),
        Err(MooError::Empty { .. })
    ));
    let err = hypervolume(&m(&[[1.0, f64::NAN]]), &[2.0, 2.0]).unwrap_err();
    assert!(err.to_string().contains("row 0, column 1"), "{err}");
    assert!(hypervolume(&f, &[f64::INFINITY, 3.0]).is_err());
    assert!(igd(&f, &m(&[[1.0, 2.0, 3.0]])).is_err());
    assert!(igd(&Matrix::zeros(0, 2), &f).is_err());
    assert!(hypervolume_monte_carlo(&f, &[2.0, 3.0], 0, 1).is_err());
}

#[test]
fn normalised_hypervolume_of_a_two_point_front_by_hand() {
    use ftfof_moo::{normalisation_bounds, normalised_hypervolume};
    // Front (1, 4) and (3, 2): lo = (1, 2), range = (2, 2), normalised (0, 1) and (1, 0). With
    // reference 1.1 the union of [0, 1.1] x [1, 1.1] and [1, 1.1] x [0, 1.1] has area
    // 1.1·0.1 + 0.1·1.1 − 0.1·0.1 = 0.21.
    let f = Matrix::from_rows(&[vec![1.0, 4.0], vec![3.0, 2.0]]).unwrap();
    let (lo, range) = normalisation_bounds(&f);
    assert_eq!(
        (lo.clone(), range.clone()),
        (vec![1.0, 2.0], vec![2.0, 2.0])
    );
    let rows = vec![vec![1.0, 4.0], vec![3.0, 2.0]];
    let hv = normalised_hypervolume(&rows, &lo, &range).unwrap();
    assert!((hv - 0.21).abs() < 1e-12, "{hv}");
    // A row beyond the reference does not count; none left gives 0.
    assert_eq!(
        normalised_hypervolume(&[vec![10.0, 10.0]], &lo, &range),
        Some(0.0)
    );
    // A flat objective gets range 1.
    let flat = Matrix::from_rows(&[vec![1.0, 5.0], vec![2.0, 5.0]]).unwrap();
    assert_eq!(normalisation_bounds(&flat).1, vec![1.0, 1.0]);
}
