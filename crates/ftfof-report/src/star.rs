//! The Pareto front in star coordinates.

use crate::ReportError;
use crate::svg::Svg;
use ftfof_moo::{Matrix, star_coordinates};

/// Draws the rows of `front` (objectives as columns, named by `objective_names`) in pymoo's
/// star coordinates — axis i at angle 2πi/M, each objective min–max normalised over the front —
/// as grey points, with row `chosen` (if any) in red and labelled. Returns the SVG text.
pub fn star_coordinates_svg(
    front: &Matrix,
    objective_names: &[String],
    chosen: Option<usize>,
    title: &str,
) -> Result<String, ReportError> {
    let m = front.cols();
    if objective_names.len() != m {
        return Err(ReportError::Data(format!(
            "{} objective names for {m} columns",
            objective_names.len()
        )));
    }
    if let Some(c) = chosen.filter(|c| *c >= front.rows()) {
        return Err(ReportError::Data(format!(
            "chosen row {c} is outside the front ({} rows)",
            front.rows()
        )));
    }
    let pts = star_coordinates(front)?;
    let (w, h) = (520.0, 560.0);
    // A point can lie beyond the unit circle (several objectives near their maxima): shrink the
    // axes so that every point stays inside the 200 px radius, clear of the title and footer.
    let reach = pts
        .iter()
        .map(|p| p[0].hypot(p[1]))
        .filter(|v| v.is_finite())
        .fold(1.0_f64, f64::max);
    let (cx, cy, r) = (w / 2.0, 300.0, 200.0 / reach);
    let mut svg = Svg::new(w, h);
    svg.text(w / 2.0, 28.0, 16.0, "middle", title);
    svg.text(
        w / 2.0,
        48.0,
        11.0,
        "middle",
        &format!(
            "{} non-dominated trajectories; each objective min-max normalised over the front",
            front.rows()
        ),
    );
    for (i, name) in objective_names.iter().enumerate() {
        let a = 2.0 * std::f64::consts::PI * i as f64 / m as f64;
        // SVG y grows downwards: flip so that the plot matches pymoo's orientation.
        let (ex, ey) = (cx + r * a.cos(), cy - r * a.sin());
        svg.line(cx, cy, ex, ey, "#888888", 1.0);
        svg.circle(ex, ey, 2.5, "#444444", "none", None);
        let (lx, ly) = (cx + (r + 18.0) * a.cos(), cy - (r + 18.0) * a.sin() + 4.0);
        svg.text(lx, ly, 13.0, "middle", name);
    }
    // Tooltip text: a row's objective values.
    let values = |i: usize| {
        front
            .row(i)
            .iter()
            .map(|v| format!("{v:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (i, p) in pts.iter().enumerate() {
        if Some(i) == chosen {
            continue;
        }
        let label = format!("row {i}: {}", values(i));
        svg.circle(
            cx + r * p[0],
            cy - r * p[1],
            3.0,
            "#9a9a9a",
            "none",
            Some(&label),
        );
    }
    if let Some(c) = chosen {
        let p = pts[c];
        let label = format!("chosen (row {c}): {}", values(c));
        svg.circle(
            cx + r * p[0],
            cy - r * p[1],
            6.0,
            "#d62728",
            "black",
            Some(&label),
        );
        svg.text(
            w / 2.0,
            h - 16.0,
            12.0,
            "middle",
            "red: the trajectory chosen by the redundancy hierarchical strategy",
        );
    }
    Ok(svg.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_land_where_pymoo_puts_them() {
        // Three objectives; row 0 is the minimum of every column → the centre; row 1 the
        // maximum of objective 0 only → the end of axis 0 (to the right of the centre).
        let f = Matrix::from_rows(&[
            vec![0.0, 0.0, 0.0],
            vec![1.0, 0.0, 0.0],
            vec![0.5, 1.0, 1.0],
        ])
        .unwrap();
        let names: Vec<String> = ["f_s1", "f_s3", "f_s7"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let svg = star_coordinates_svg(&f, &names, Some(2), "front").unwrap();
        assert!(
            svg.contains(r#"<circle cx="260.00" cy="300.00" r="3.00""#),
            "{svg}"
        );
        assert!(
            svg.contains(r#"<circle cx="460.00" cy="300.00" r="3.00""#),
            "{svg}"
        );
        assert!(svg.contains("#d62728") && svg.contains("chosen (row 2)"));
        assert!(svg.contains(">f_s7</text>"));
        // Deterministic bytes.
        assert_eq!(
            svg,
            star_coordinates_svg(&f, &names, Some(2), "front").unwrap()
        );
        assert!(star_coordinates_svg(&f, &names[..2], None, "x").is_err());
        // Two objectives at their maxima put a point beyond the unit circle: the axes shrink so
        // that it stays within 200 px of the centre.
        let f = Matrix::from_rows(&[vec![0.0, 0.0, 0.0, 0.0], vec![1.0, 1.0, 0.0, 0.0]]).unwrap();
        let names: Vec<String> = (1..=4).map(|i| format!("f{i}")).collect();
        let svg = star_coordinates_svg(&f, &names, None, "far").unwrap();
        // (1, 0) + (0, 1) has length √2: the axis of f1 ends at 260 + 200/√2 = 401.42.
        assert!(svg.contains(r#"x2="401.42" y2="300.00""#), "{svg}");
        assert!(
            svg.contains(r#"<circle cx="401.42" cy="158.58" r="3.00""#),
            "{svg}"
        );
        assert!(star_coordinates_svg(&f, &names, Some(3), "x").is_err());
    }
}
