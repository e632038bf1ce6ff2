//! Quality indicators: hypervolume (exact, any number of objectives; plus a seeded Monte-Carlo
//! estimate) and inverted generational distance.
//!
//! # Hypervolume algorithms
//!
//! [`hypervolume`] is exact for every number of objectives `M`:
//!
//! * `M = 1`: `ref − min f`.
//! * `M = 2`: a sweep over the points sorted by `f1`, `O(n log n)`.
//! * `M = 3`: slicing along `f3` (HSO): the points are sorted by `f3` and for every slab between
//!   consecutive `f3` values the 2-D sweep of the points below it is multiplied by the slab
//!   height, `O(n² log n)`.
//! * `M ≥ 4`: the WFG algorithm (While, Bradstreet & Barone 2012): the volume is the sum of the
//!   exclusive contributions of the points sorted by the last objective, each being the
//!   point's box minus the hypervolume of its non-dominated limit set, recursively. It is exact
//!   but its worst case is exponential in `M`; it is fast for fronts of a few hundred points in
//!   4–6 objectives in practice. [`hypervolume_monte_carlo`] gives a seeded estimate when that
//!   is too slow.
//!
//! Points that do not strictly dominate the reference point contribute nothing and are dropped.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Result, param_err, shape_err};
use crate::matrix::Matrix;

fn check_front_ref(front: &Matrix, reference: &[f64]) -> Result<()> {
    front.expect_nonempty("hypervolume front")?;
    if reference.len() != front.cols() {
        return Err(shape_err(
            "hypervolume reference point",
            format!("{} values", front.cols()),
            format!("{} values", reference.len()),
        ));
    }
    front.expect_finite("hypervolume front", false)?;
    if let Some(j) = reference.iter().position(|v| !v.is_finite()) {
        return Err(crate::MooError::NonFinite {
            what: "hypervolume reference point".into(),
            row: 0,
            col: j,
            value: reference[j],
        });
    }
    Ok(())
}

/// The points of `front` that strictly dominate `reference`.
fn relevant_points(front: &Matrix, reference: &[f64]) -> Vec<Vec<f64>> {
    front
        .iter_rows()
        .filter(|r| r.iter().zip(reference).all(|(a, b)| a < b))
        .map(|r| r.to_vec())
        .collect()
}

/// Exact hypervolume dominated by the rows of `front` (minimisation) and bounded by
/// `reference`. See the module docs for the algorithm per number of objectives.
///
/// Errors on an empty front, a reference point of the wrong length, or non-finite values.
pub fn hypervolume(front: &Matrix, reference: &[f64]) -> Result<f64> {
    check_front_ref(front, reference)?;
    let mut pts = relevant_points(front, reference);
    Ok(match reference.len() {
        1 => pts.iter().map(|p| reference[0] - p[0]).fold(0.0, f64::max),
        2 => hv2d(&mut pts, reference),
        3 => hv3d(&mut pts, reference),
        _ => wfg(pts, reference),
    })
}

/// 2-D sweep; sorts `pts` by the first objective.
fn hv2d(pts: &mut [Vec<f64>], r: &[f64]) -> f64 {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut hv = 0.0;
    let mut prev = r[1];
    for p in pts.iter() {
        if p[1] < prev {
            hv += (r[0] - p[0]) * (prev - p[1]);
            prev = p[1];
        }
    }
    hv
}

/// 3-D slicing along the third objective with the 2-D sweep per slab.
fn hv3d(pts: &mut [Vec<f64>], r: &[f64]) -> f64 {
    pts.sort_by(|a, b| a[2].total_cmp(&b[2]));
    let mut hv = 0.0;
    let mut below: Vec<Vec<f64>> = Vec::with_capacity(pts.len());
    for i in 0..pts.len() {
        below.push(pts[i].clone());
        let top = if i + 1 < pts.len() {
            pts[i + 1][2]
        } else {
            r[2]
        };
        let height = top - pts[i][2];
        if height > 0.0 {
            hv += hv2d(&mut below, r) * height;
        }
    }
    hv
}

fn box_volume(p: &[f64], r: &[f64]) -> f64 {
    p.iter().zip(r).map(|(a, b)| b - a).product()
}

/// Removes every point weakly dominated by another (keeps one copy of duplicates).
fn nondominated(pts: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let n = pts.len();
    let mut keep = vec![true; n];
    for i in 0..n {
        if !keep[i] {
            continue;
        }
        for j in 0..n {
            if i == j || !keep[j] {
                continue;
            }
            // Does j weakly dominate i?
            if pts[j].iter().zip(&pts[i]).all(|(a, b)| a <= b) {
                keep[i] = false;
                break;
            }
        }
    }
    pts.into_iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(p))
        .collect()
}

/// WFG: exact hypervolume in any dimension.
pub(crate) fn wfg(pts: Vec<Vec<f64>>, r: &[f64]) -> f64 {
    let mut pts = nondominated(pts);
    match pts.len() {
        0 => return 0.0,
        1 => return box_volume(&pts[0], r),
        _ => {}
    }
    if r.len() == 2 {
        return hv2d(&mut pts, r);
    }
    let last = r.len() - 1;
    pts.sort_by(|a, b| a[last].total_cmp(&b[last]));
    let mut hv = 0.0;
    for k in 0..pts.len() {
        let limit: Vec<Vec<f64>> = pts[k + 1..]
            .iter()
            .map(|q| q.iter().zip(&pts[k]).map(|(a, b)| a.max(*b)).collect())
            .collect();
        hv += box_volume(&pts[k], r) - wfg(limit, r);
    }
    hv
}

/// Monte-Carlo estimate of the hypervolume: `n_samples` uniform points in the box between the
/// front's ideal point and `reference`, seeded with `ChaCha8Rng::seed_from_u64(seed)`; the
/// estimate is the box volume times the fraction dominated by some row of `front`. The standard
/// error is about `V·sqrt(p(1 − p)/n_samples)`.
pub fn hypervolume_monte_carlo(
    front: &Matrix,
    reference: &[f64],
    n_samples: usize,
    seed: u64,
) -> Result<f64> {
    check_front_ref(front, reference)?;
    if n_samples == 0 {
        return Err(param_err("n_samples", 0, "must be >= 1"));
    }
    let pts = relevant_points(front, reference);
    if pts.is_empty() {
        return Ok(0.0);
    }
    let m = reference.len();
    let ideal: Vec<f64> = (0..m)
        .map(|j| pts.iter().map(|p| p[j]).fold(f64::INFINITY, f64::min))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = vec![0.0; m];
    let mut hits = 0usize;
    for _ in 0..n_samples {
        for j in 0..m {
            let u: f64 = rng.random();
            s[j] = ideal[j] + u * (reference[j] - ideal[j]);
        }
        if pts.iter().any(|p| p.iter().zip(&s).all(|(a, b)| a <= b)) {
            hits += 1;
        }
    }
    Ok(box_volume(&ideal, reference) * hits as f64 / n_samples as f64)
}

/// Inverted generational distance, pymoo's `IGD(pf)(F)`: the mean, over the rows of
/// `reference_front`, of the Euclidean distance to the nearest row of `front`.
///
/// Errors on empty inputs, different numbers of columns or non-finite values.
pub fn igd(front: &Matrix, reference_front: &Matrix) -> Result<f64> {
    front.expect_nonempty("IGD front")?;
    reference_front.expect_nonempty("IGD reference front")?;
    if front.cols() != reference_front.cols() {
        return Err(shape_err(
            "IGD front",
            format!(
                "{} columns (as the reference front)",
                reference_front.cols()
            ),
            format!("{} columns", front.cols()),
        ));
    }
    front.expect_finite("IGD front", false)?;
    reference_front.expect_finite("IGD reference front", false)?;
    let total: f64 = reference_front
        .iter_rows()
        .map(|z| {
            front
                .iter_rows()
                .map(|p| p.iter().zip(z).map(|(a, b)| (a - b) * (a - b)).sum::<f64>())
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .sum();
    Ok(total / reference_front.rows() as f64)
}

/// The normalisation of a front for [`normalised_hypervolume`]: per objective the minimum and
/// the range (max − min), the range 1 where the front is flat in that objective.
pub fn normalisation_bounds(front: &Matrix) -> (Vec<f64>, Vec<f64>) {
    let m = front.cols();
    let lo: Vec<f64> = (0..m)
        .map(|k| front.column(k).into_iter().fold(f64::INFINITY, f64::min))
        .collect();
    let range: Vec<f64> = (0..m)
        .map(|k| {
            let hi = front
                .column(k)
                .into_iter()
                .fold(f64::NEG_INFINITY, f64::max);
            let r = hi - lo[k];
            if r > 1e-12 * lo[k].abs().max(1.0) {
                r
            } else {
                1.0
            }
        })
        .collect();
    (lo, range)
}

/// Hypervolume of `rows` after normalising each objective as `(f − lo) / range` (bounds from
/// [`normalisation_bounds`], typically of a final or reference front), with reference point 1.1
/// on every axis; rows beyond the reference (or not finite) do not count, and no row left gives
/// 0. This makes fronts of different generations or rounds comparable on one scale. `None` if
/// the hypervolume cannot be computed (rows of the wrong width).
pub fn normalised_hypervolume(rows: &[Vec<f64>], lo: &[f64], range: &[f64]) -> Option<f64> {
    let m = lo.len();
    let norm: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| {
            (0..m)
                .map(|k| (r[k] - lo[k]) / range[k])
                .collect::<Vec<f64>>()
        })
        .filter(|r| r.iter().all(|v| v.is_finite() && *v < 1.1))
        .collect();
    if norm.is_empty() {
        return Some(0.0);
    }
    let mat = Matrix::from_rows(&norm).ok()?;
    hypervolume(&mat, &vec![1.1; m]).ok()
}
