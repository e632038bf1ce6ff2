//! Star-coordinate projection of objective vectors to 2-D, as pymoo's `StarCoordinate` plot.

use crate::error::{MooError, Result};
use crate::matrix::Matrix;

/// Projects every row of `f` (`n × M`) to a point `(x, y)` of pymoo's star-coordinate plot.
///
/// Axis `i` points along `V_i = (cos(2πi/M), sin(2πi/M))`. Each objective is normalised with
/// the column's minimum and maximum over all rows, `f̂_i = (f_i − min_i)/(max_i − min_i)` (an
/// axis with `max = min` is not divided, so `f̂ = 0`), and the point is `Σ_i f̂_i · V_i` (no
/// division by `Σ f̂`, unlike RadViz). Errors on an empty matrix or non-finite values.
pub fn star_coordinates(f: &Matrix) -> Result<Vec<[f64; 2]>> {
    star_coordinates_with_bounds(f, None)
}

/// As [`star_coordinates`], but with explicit normalisation bounds `(lo, hi)`, one value per
/// objective (pymoo's `bounds=`); `None` takes them from the rows of `f`.
pub fn star_coordinates_with_bounds(
    f: &Matrix,
    bounds: Option<(&[f64], &[f64])>,
) -> Result<Vec<[f64; 2]>> {
    f.expect_nonempty("star-coordinate input")?;
    f.expect_finite("star-coordinate input", false)?;
    let m = f.cols();
    let (lo, hi) = match bounds {
        Some((lo, hi)) => {
            if lo.len() != m || hi.len() != m {
                return Err(crate::error::shape_err(
                    "star-coordinate bounds",
                    format!("{m} values each"),
                    format!("{} and {}", lo.len(), hi.len()),
                ));
            }
            (lo.to_vec(), hi.to_vec())
        }
        None => {
            let mut lo = vec![f64::INFINITY; m];
            let mut hi = vec![f64::NEG_INFINITY; m];
            for row in f.iter_rows() {
                for j in 0..m {
                    lo[j] = lo[j].min(row[j]);
                    hi[j] = hi[j].max(row[j]);
                }
            }
            (lo, hi)
        }
    };
    if let Some(j) = (0..m).find(|&j| !(lo[j].is_finite() && hi[j].is_finite())) {
        return Err(MooError::NonFinite {
            what: "star-coordinate bounds".into(),
            row: 0,
            col: j,
            value: if lo[j].is_finite() { hi[j] } else { lo[j] },
        });
    }
    let axes: Vec<(f64, f64)> = (0..m)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / m as f64;
            (a.cos(), a.sin())
        })
        .collect();
    Ok(f.iter_rows()
        .map(|row| {
            let mut p = [0.0, 0.0];
            for j in 0..m {
                let range = hi[j] - lo[j];
                let v = if range == 0.0 {
                    row[j] - lo[j]
                } else {
                    (row[j] - lo[j]) / range
                };
                p[0] += v * axes[j].0;
                p[1] += v * axes[j].1;
            }
            p
        })
        .collect())
}
