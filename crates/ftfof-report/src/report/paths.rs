//! Section "Foot paths in the x–z plane".

use super::*;

pub(super) fn mm(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    points.map(|(x, z)| (x * 1e3, z * 1e3)).collect()
}

pub(super) fn paths(run: &Run<'_>) -> String {
    let mut s = para(
        "The commanded foot paths of the optimum (red, with its 16 Bezier control points and their \
         polygon) and of the baselines as they were run in the comparison, in the trajectory frame \
         (x along the wall, z away from it), same scale on both axes. The dashed box is the \
         position limit from the start point P0 to P_pl.",
    );
    let mut notes = String::new();
    let mut chart = Chart::new(
        "Foot paths (x–z)",
        Axis::new("x", "mm"),
        Axis::new("z", "mm"),
    )
    .size(1180.0, 620.0)
    .equal_aspect();
    match &run.profile {
        Ok(p) => {
            let (x0, z0) = (p.start.x * 1e3, p.start.z * 1e3);
            let [px, pz] = p.limits.position_m;
            let (px, pz) = (px * 1e3, pz * 1e3);
            chart = chart.series(
                Series::line(
                    format!("position box P0 … P_pl = ({px:.0}, {pz:.0}) mm"),
                    vec![(x0, z0), (px, z0), (px, pz), (x0, pz), (x0, z0)],
                )
                .color("#999999")
                .dashed()
                .width(1.2),
            );
        }
        Err(e) => notes.push_str(&na(&format!("the position box ({e})"))),
    }
    match &run.compare_runs {
        Err(e) => notes.push_str(&na(&format!("the baselines' paths ({e})"))),
        Ok((_, problems)) => {
            for p in problems {
                notes.push_str(&na(&format!("a comparison run ({p})")));
            }
        }
    }
    let baselines = run.baselines();
    for (k, t) in baselines.iter().enumerate() {
        // A like-for-like baseline (`…-at-apex`) is drawn dashed in its reference's colour.
        let reference = t.id.strip_suffix("-at-apex");
        let colour = reference
            .and_then(|r| baselines.iter().position(|b| b.id == r))
            .unwrap_or(k);
        let mut s = Series::line(t.id.clone(), mm(t.position.iter().map(|p| (p[0], p[1]))))
            .color(baseline_color(colour))
            .width(1.5);
        if reference.is_some() {
            s = s.dashed();
        }
        chart = chart.series(s);
    }
    match &run.optimum {
        Ok(tr) => {
            match tr.sample(CURVE_SAMPLES) {
                Ok(smp) => {
                    chart = chart.series(
                        Series::line("optimum", mm(smp.position.iter().map(|p| (p.x, p.z))))
                            .color(OPTIMUM)
                            .width(2.6),
                    );
                }
                Err(e) => notes.push_str(&na(&format!("the optimum cannot be sampled: {e}"))),
            }
            let cps = &tr.control_points().0;
            let labels: Vec<String> = cps
                .iter()
                .enumerate()
                .map(|(i, c)| format!("P{i} = ({:.2}, {:.2}) mm", c.x * 1e3, c.z * 1e3))
                .collect();
            chart = chart.series(
                Series::line(
                    "optimum's control points",
                    mm(cps.iter().map(|c| (c.x, c.z))),
                )
                .color("#b03030")
                .mark(Mark::LinePoints)
                .dashed()
                .width(1.0)
                .point_labels(labels),
            );
        }
        Err(e) => notes.push_str(&na(&format!("the optimum ({e})"))),
    }
    if chart.series.is_empty() {
        return s + &notes;
    }
    s.push_str(&chart_or_na(
        line_chart(&chart),
        "Hover over a control point for its coordinates.",
    ));
    s + &notes
}
