//! Section "Pareto front in star coordinates", and the objective helpers (units, the front
//! table, the chosen row) the summary uses too.

use super::*;

/// The unit of an objective by its code (f_s7, the jitter z-score excess, has none).
pub(super) fn objective_unit(code: &str) -> &'static str {
    match code {
        "f_s1" | "f_s2" | "f_s3" => "N",
        "f_s4" | "f_s5" | "data_distance" => "m",
        "f_s6" => "rad",
        _ => "",
    }
}

/// `code (unit)`, or the code alone when it has no unit.
pub(super) fn with_unit(code: &str) -> String {
    match objective_unit(code) {
        "" => code.to_string(),
        u => format!("{code} ({u})"),
    }
}

/// The front's objective matrix and names from pareto.csv.
pub(super) fn front(run: &Run<'_>) -> Result<(Matrix, Vec<String>), String> {
    let (h, rows) = read_csv(run.dir, "optimize/pareto.csv").map_err(|e| e.to_string())?;
    let names = run.objective_names(&h);
    if names.is_empty() {
        return Err("optimize/pareto.csv has no objective columns".into());
    }
    let cols: Vec<Vec<f64>> = names
        .iter()
        .map(|n| column(&h, &rows, n).unwrap_or_default())
        .collect();
    if rows.is_empty() {
        return Err("optimize/pareto.csv has no rows".into());
    }
    let m: Vec<Vec<f64>> = (0..rows.len())
        .map(|i| {
            cols.iter()
                .map(|c| c.get(i).copied().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    if m.iter().flatten().any(|v| !v.is_finite()) {
        return Err("optimize/pareto.csv has a non-numeric objective value".into());
    }
    let mat = Matrix::from_rows(&m).map_err(|e| format!("optimize/pareto.csv: {e}"))?;
    Ok((mat, names))
}

pub(super) fn chosen_row(run: &Run<'_>, rows: usize) -> Option<usize> {
    let r = run.selected.as_ref().ok()?["row"].as_u64()? as usize;
    (r < rows).then_some(r)
}

pub(super) fn pareto(run: &Run<'_>) -> String {
    let mut s = para(
        "The non-dominated trajectories of the final population in pymoo's star coordinates \
         (objective i along the axis at angle 2πi/M, each min–max normalised over the front), \
         the trajectory chosen by the RHS in red; beside it, the first two objectives in their \
         own units.",
    );
    let (f, names) = match front(run) {
        Ok(v) => v,
        Err(e) => return s + &na(&e),
    };
    let chosen = chosen_row(run, f.rows());
    if chosen.is_none() {
        s.push_str(&na(&match &run.selected {
            Ok(_) => "the pick (selected.json's row is not a row of the front)".to_string(),
            Err(e) => format!("the pick ({e})"),
        }));
    }
    s.push_str("<div class=\"figs\">\n");
    s.push_str(&chart_or_na(
        star_coordinates_svg(
            &f,
            &names,
            chosen,
            &format!("{}: Pareto front in star coordinates", run.profile_name()),
        ),
        &format!(
            "{} trajectories, objectives {}.",
            f.rows(),
            names
                .iter()
                .map(|n| with_unit(n))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    ));
    if names.len() >= 2 {
        let pts: Vec<(f64, f64)> = (0..f.rows()).map(|i| (f.get(i, 0), f.get(i, 1))).collect();
        let labels: Vec<String> = (0..f.rows())
            .map(|i| {
                format!(
                    "row {i}: {} = {} {}, {} = {} {}",
                    names[0],
                    fmt_sig(f.get(i, 0), 5),
                    objective_unit(&names[0]),
                    names[1],
                    fmt_sig(f.get(i, 1), 5),
                    objective_unit(&names[1])
                )
            })
            .collect();
        let mut chart = Chart::new(
            format!("{} vs {}", names[1], names[0]),
            Axis::new(names[0].clone(), objective_unit(&names[0])),
            Axis::new(names[1].clone(), objective_unit(&names[1])),
        )
        .size(560.0, 420.0)
        .series(
            Series::points("front", pts)
                .color("#8a8a8a")
                .point_labels(labels),
        );
        if let Some(c) = chosen {
            chart = chart.series(
                Series::points("chosen by the RHS", vec![(f.get(c, 0), f.get(c, 1))])
                    .color(OPTIMUM)
                    .width(3.5),
            );
        }
        s.push_str(&chart_or_na(
            scatter_chart(&chart),
            "The front projected on the two highest-priority objectives.",
        ));
    }
    s.push_str("</div>\n");
    s
}
