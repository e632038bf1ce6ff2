//! Fast non-dominated sorting and crowding distance, as pymoo 0.6.2 computes them.

use crate::error::Result;
use crate::matrix::Matrix;

/// Pareto relation of two objective vectors (minimisation, no epsilon).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dominance {
    /// The first vector dominates the second.
    First,
    /// The second vector dominates the first.
    Second,
    /// Neither dominates (incomparable or equal).
    Neither,
}

/// Pareto relation of `a` and `b`, pymoo's `Dominator.get_relation`: `a` dominates `b` when it
/// is no worse in every objective and strictly better in at least one.
pub fn dominance(a: &[f64], b: &[f64]) -> Dominance {
    let (mut a_better, mut b_better) = (false, false);
    for (&x, &y) in a.iter().zip(b) {
        if x < y {
            a_better = true;
        } else if y < x {
            b_better = true;
        }
        if a_better && b_better {
            return Dominance::Neither;
        }
    }
    match (a_better, b_better) {
        (true, false) => Dominance::First,
        (false, true) => Dominance::Second,
        _ => Dominance::Neither,
    }
}

/// Fast non-dominated sort (Deb et al. 2002) of the rows of `f`.
///
/// Returns the fronts, best first; each front lists row indices in ascending order (pymoo's
/// observed order, which matters for crowding ties). Sorting stops once at least `n_stop` rows
/// are ranked (`None` ranks everything). Errors on NaN objectives.
pub fn non_dominated_sort(f: &Matrix, n_stop: Option<usize>) -> Result<Vec<Vec<usize>>> {
    f.expect_finite("objectives F", true)?;
    let idx: Vec<usize> = (0..f.rows()).collect();
    Ok(fronts_of(f, &idx, n_stop.unwrap_or(usize::MAX)))
}

/// Rank of every row (0 = first front), pymoo's `rank` attribute. Errors on NaN.
pub fn ranks(f: &Matrix) -> Result<Vec<usize>> {
    let fronts = non_dominated_sort(f, None)?;
    let mut rank = vec![0; f.rows()];
    for (k, front) in fronts.iter().enumerate() {
        for &i in front {
            rank[i] = k;
        }
    }
    Ok(rank)
}

/// Lexicographic order of two objective vectors (`total_cmp` per component).
pub(crate) fn lex_cmp(a: &[f64], b: &[f64]) -> std::cmp::Ordering {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

/// `true` if `a` Pareto-dominates `b` (no worse everywhere, better somewhere).
#[inline]
fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut better = false;
    for (&x, &y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        better |= x < y;
    }
    better
}

/// Non-dominated sort of the rows `idx` of `f` (no NaN check). Fronts hold values from `idx`,
/// ordered by their position in `idx`.
///
/// The fronts are those of Deb's fast non-dominated sort (they are unique); they are computed
/// with the efficient non-dominated sort with sequential search (ENS-SS, Zhang et al. 2015):
/// rows are visited in lexicographic order of their objectives, so a row can only be dominated
/// by rows visited before it, and each row joins the first front none of whose members
/// dominates it. Fronts are then cut once `n_stop` rows are ranked.
pub(crate) fn fronts_of(f: &Matrix, idx: &[usize], n_stop: usize) -> Vec<Vec<usize>> {
    let n = idx.len();
    let m = f.cols();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| lex_cmp(f.row(idx[a]), f.row(idx[b])));
    // The rows in visiting order, contiguous.
    let mut buf = Vec::with_capacity(n * m);
    for &p in &order {
        buf.extend_from_slice(f.row(idx[p]));
    }
    let row = |s: usize| &buf[s * m..(s + 1) * m];
    // Fronts of sorted positions.
    let mut fronts: Vec<Vec<usize>> = Vec::new();
    for s in 0..n {
        let r = row(s);
        let k = fronts
            .iter()
            .position(|front| !front.iter().rev().any(|&q| dominates(row(q), r)));
        match k {
            Some(k) => fronts[k].push(s),
            None => fronts.push(vec![s]),
        }
    }
    let fronts: Vec<Vec<usize>> = fronts
        .into_iter()
        .map(|fr| fr.into_iter().map(|s| order[s]).collect())
        .collect();
    let mut n_ranked = 0;
    let mut out = Vec::with_capacity(fronts.len());
    for mut front in fronts {
        front.sort_unstable();
        n_ranked += front.len();
        out.push(front.into_iter().map(|p| idx[p]).collect());
        if n_ranked >= n_stop {
            break;
        }
    }
    out
}

/// Crowding distance of every row of `f`, which should be one front; pymoo's
/// `calc_crowding_distance` ("cd"), without duplicate filtering.
///
/// A front of ≤ 2 points gets `+inf` everywhere. Otherwise, per objective, the rows are sorted
/// stably, the gap to each neighbour is divided by the objective's range and the extremes get
/// `+inf`; an objective whose range is 0 contributes 0, extremes included. The distance is the
/// sum over objectives of both gaps divided by the number of objectives. Errors on NaN and on
/// infinite objectives.
pub fn crowding_distance(f: &Matrix) -> Result<Vec<f64>> {
    f.expect_finite("objectives F", false)?;
    let idx: Vec<usize> = (0..f.rows()).collect();
    Ok(crowding_of(f, &idx))
}

/// Crowding distance of the rows `idx` of `f` (no checks); result in the order of `idx`.
pub(crate) fn crowding_of(f: &Matrix, idx: &[usize]) -> Vec<f64> {
    let n = idx.len();
    if n <= 2 {
        return vec![f64::INFINITY; n];
    }
    let m = f.cols();
    let mut cd = vec![0.0; n];
    let mut order: Vec<usize> = (0..n).collect();
    for j in 0..m {
        let val = |k: usize| f.get(idx[k], j);
        order.clear();
        order.extend(0..n);
        // Stable sort, as numpy's mergesort.
        order.sort_by(|&a, &b| val(a).total_cmp(&val(b)));
        let lo = val(order[0]);
        let hi = val(order[n - 1]);
        let range = hi - lo;
        if range == 0.0 {
            continue;
        }
        cd[order[0]] = f64::INFINITY;
        cd[order[n - 1]] = f64::INFINITY;
        for w in 1..n - 1 {
            let (prev, cur, next) = (val(order[w - 1]), val(order[w]), val(order[w + 1]));
            // Two divisions, as pymoo (dist_to_last / norm + dist_to_next / norm).
            cd[order[w]] += (cur - prev) / range + (next - cur) / range;
        }
    }
    for v in &mut cd {
        *v /= m as f64;
    }
    cd
}
