//! Section "Optimisation history".

use super::*;

pub(super) fn history(run: &Run<'_>) -> String {
    let mut s = para(
        "Per generation of NSGA-II: the hypervolume of the feasible front (objectives normalised \
         by the first feasible population's range, reference point 1.1; computed every few \
         generations), and the sizes of the front and of the feasible set.",
    );
    let (h, rows) = match read_csv(run.dir, "optimize/history.csv") {
        Ok(v) => v,
        Err(e) => return s + &na(&e.to_string()),
    };
    let Some(gen_) = column(&h, &rows, "generation") else {
        return s + &na("optimize/history.csv has no generation column");
    };
    s.push_str("<div class=\"figs\">\n");
    match column(&h, &rows, "hypervolume") {
        Some(hv) => {
            let pts: Vec<(f64, f64)> = gen_
                .iter()
                .copied()
                .zip(hv)
                .filter(|p| p.1.is_finite())
                .collect();
            s.push_str(&chart_or_na(
                line_chart(
                    &Chart::new(
                        "Hypervolume",
                        Axis::new("generation", "").integer(),
                        Axis::new("hypervolume", ""),
                    )
                    .size(580.0, 340.0)
                    .series(
                        Series::line("hypervolume", pts)
                            .mark(Mark::LinePoints)
                            .width(1.5),
                    ),
                ),
                "Generations without a value are skipped.",
            ));
        }
        None => s.push_str(&na("optimize/history.csv has no hypervolume column")),
    }
    let mut chart = Chart::new(
        "Front and feasible set",
        Axis::new("generation", "").integer(),
        Axis::new("trajectories", "").including(0.0).integer(),
    )
    .size(580.0, 340.0);
    // The front is a subset of the feasible set, so the two lines often coincide: the feasible
    // count is drawn first and wide, the front size on top, dashed.
    for (col, name, color, width, dashed) in [
        ("n_feasible", "feasible", "#98df8a", 4.0, false),
        ("front_size", "front size", "#1f77b4", 1.8, true),
    ] {
        if let Some(v) = column(&h, &rows, col) {
            let mut ser = Series::line(name, gen_.iter().copied().zip(v).collect())
                .color(color)
                .width(width);
            if dashed {
                ser = ser.dashed();
            }
            chart = chart.series(ser);
        }
    }
    s.push_str(&chart_or_na(
        line_chart(&chart),
        "Counts in the population.",
    ));
    s.push_str("</div>\n");
    s
}
