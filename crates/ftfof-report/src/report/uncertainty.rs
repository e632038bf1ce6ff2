//! Section "Uncertainty at the pick".

use super::*;

pub(super) fn uncertainty(run: &Run<'_>) -> String {
    let mut s = para(
        "How far to trust the pick (beyond the paper). With an ensemble of surrogates (`ftfof \
         train --ensemble K`: member 0 the plain model, the others with other seeds on bootstrap \
         resamples of the same training split), each objective is scored as mean + κ·spread over \
         the members (sample standard deviation; κ from the profile's [uncertainty]); one model \
         pair has no spread. The distance to data is the RMS distance, over the model grid, of \
         the pick's foot path in the x–z plane to the nearest training trajectory.",
    );
    let u: PickUncertainty = match read_json(run.dir, "optimize/selected.uncertainty.json")
        .map_err(|e| e.to_string())
        .and_then(|v| {
            serde_json::from_value(v).map_err(|e| {
                format!("optimize/selected.uncertainty.json: not an uncertainty record of this tool: {e}")
            })
        }) {
        Ok(u) => u,
        Err(e) => return s + &na(&e),
    };
    let f = |v: f64| fmt_sig(v, 4);
    let mm = |v: Option<f64>| v.map(|d| fmt_sig(d * 1e3, 3)).unwrap_or_else(|| "—".into());
    s.push_str(&para(&format!(
        "{} ensemble member(s), κ = {}. Distance of the pick to the nearest training trajectory \
         ({}): {} mm RMS; over the whole front: {} mm (min / median / max){}.",
        u.members,
        f(u.kappa),
        esc(u.nearest_trial.as_deref().unwrap_or("—")),
        mm(u.data_distance_m),
        u.front_data_distance_m
            .map(|a| {
                a.iter()
                    .map(|&d| fmt_sig(d * 1e3, 3))
                    .collect::<Vec<_>>()
                    .join(" / ")
            })
            .unwrap_or_else(|| "—".into()),
        match u.max_data_distance_m {
            Some(m) => format!("; the optimiser was held within {} mm", fmt_sig(m * 1e3, 3)),
            None => "; not constrained".into(),
        }
    )));
    if u.failures_known > 0 {
        s.push_str(&para(&format!(
            "{} trajectories gave no valid force measurement on the platform (did not detach, …); \
             the nearest of them ({}) is {} mm RMS from the pick; the failure guard (pick nearer \
             to a trajectory that detached than to any failed one) was {}.",
            u.failures_known,
            esc(u.nearest_failure.as_deref().unwrap_or("—")),
            mm(u.failure_distance_m),
            if u.failure_guard { "on" } else { "off" }
        )));
    }
    let rows: Vec<Vec<String>> = u
        .objectives
        .iter()
        .map(|o| vec![esc(&o.code), f(o.mean), f(o.spread), f(o.pessimistic)])
        .collect();
    s.push_str(&html_table(
        &["objective", "mean", "spread", "mean + κ·spread"],
        &rows,
    ));
    if let Ok((h, rows)) = read_csv(run.dir, "optimize/selected.forces.csv")
        && let Some(t) = column(&h, &rows, "t_s")
    {
        s.push_str("<div class=\"figs\">\n");
        for (key, name) in [("fd", "F_d"), ("fp", "F_p")] {
            let (Some(m), Some(sd)) = (
                column(&h, &rows, &format!("{key}_mean_n")),
                column(&h, &rows, &format!("{key}_spread_n")),
            ) else {
                continue;
            };
            let line = |sign: f64| -> Vec<(f64, f64)> {
                t.iter()
                    .zip(m.iter().zip(&sd))
                    .map(|(&t, (&m, &sd))| (t, m + sign * sd))
                    .collect()
            };
            s.push_str(&chart_or_na(
                line_chart(
                    &Chart::new(
                        format!("{name} of the pick, ensemble mean ± spread"),
                        Axis::new("t", "s"),
                        Axis::new(name, "N"),
                    )
                    .size(580.0, 300.0)
                    // The band first, the mean on top (with one model the band is the mean).
                    .series(
                        Series::line("mean + spread", line(1.0))
                            .color("#d62728")
                            .dashed(),
                    )
                    .series(
                        Series::line("mean − spread", line(-1.0))
                            .color("#2ca02c")
                            .dashed(),
                    )
                    .series(Series::line("mean", line(0.0)).color("#1f77b4").width(2.2)),
                ),
                "Predicted by the surrogates; with one model pair the band is empty.",
            ));
        }
        s.push_str("</div>\n");
    }
    s
}
