//! Section "Closed-loop refinement".

use super::*;

pub(super) fn refinement(run: &Run<'_>) -> String {
    let mut s = para(
        "Closed-loop refinement (`ftfof refine`, beyond the paper): each round runs K diverse \
         candidates of the current front (the RHS pick first) on the platform, retrains the \
         surrogates on the grown data set (warm start), re-optimises from the front and measures \
         the new pick and front on the platform. Round 0 is one-shot FTFOF. Every pick and front \
         is measured with one platform seed, so rounds differ by the trajectory, not by the noise \
         draw; hypervolumes use the one-shot front's normalisation (reference 1.1). The model \
         error at the new points is that of the previous round's models, before they learn \
         from them.",
    );
    let (h, rows) = match read_csv(run.dir, "refine/rounds.csv") {
        Ok(v) => v,
        Err(_) => {
            return s + &na("no refinement in this run folder (run `ftfof refine --run DIR`)");
        }
    };
    let cols = [
        ("round", "round", 0),
        ("training_trials", "training trials", 0),
        ("candidates_detached", "new trials", 0),
        (
            "new_points_fd_peak_error_n",
            "F_d peak error at new points (N)",
            3,
        ),
        ("pick_max_detachment_force_n", "pick: max F_d (N)", 3),
        (
            "pick_max_detachment_jitter_mps2",
            "pick: detachment jitter (m/s²)",
            3,
        ),
        ("pick_max_body_jitter_mps2", "pick: max jitter (m/s²)", 3),
        ("pick_fd_peak_error_n", "F_d peak error at the pick (N)", 3),
        ("hv_surrogate", "HV (surrogate)", 4),
        ("hv_platform", "HV (platform)", 4),
        ("best_id", "best measured so far", 0),
        ("best_max_detachment_force_n", "best so far: max F_d (N)", 3),
        (
            "best_max_body_jitter_mps2",
            "best so far: max jitter (m/s²)",
            3,
        ),
    ];
    let idx: Vec<Option<usize>> = cols
        .iter()
        .map(|(c, _, _)| h.iter().position(|x| x == c))
        .collect();
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            cols.iter()
                .zip(&idx)
                .map(|((_, _, sig), i)| {
                    let cell = i.and_then(|i| r.get(i)).map(String::as_str).unwrap_or("");
                    match cell.parse::<f64>() {
                        Ok(v) if *sig > 0 => fmt_sig(v, *sig),
                        _ if cell.is_empty() => "—".into(),
                        _ => esc(cell),
                    }
                })
                .collect()
        })
        .collect();
    let header: Vec<&str> = cols.iter().map(|(_, label, _)| *label).collect();
    s.push_str(&html_table(&header, &table));
    // The pick's objectives per round: measured on the platform against what the surrogates
    // predicted (the optimiser's view).
    let codes: Vec<String> = h
        .iter()
        .filter_map(|c| c.strip_prefix("pick_measured_").map(String::from))
        .collect();
    if !codes.is_empty() {
        let mut header = vec!["round".to_string()];
        for c in &codes {
            header.push(format!("{c} measured"));
            header.push(format!("{c} predicted"));
        }
        let cell = |r: &Vec<String>, name: &str| -> String {
            h.iter()
                .position(|x| x == name)
                .and_then(|i| r.get(i))
                .and_then(|v| v.parse::<f64>().ok())
                .map(|v| fmt_sig(v, 4))
                .unwrap_or_else(|| "—".into())
        };
        let table: Vec<Vec<String>> = rows
            .iter()
            .map(|r| {
                let mut row = vec![esc(r.first().map(String::as_str).unwrap_or(""))];
                for c in &codes {
                    row.push(cell(r, &format!("pick_measured_{c}")));
                    row.push(cell(r, &format!("pick_predicted_{c}")));
                }
                row
            })
            .collect();
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        s.push_str(&para(
            "The pick's objectives per round, measured on the platform (from the resampled F_d and \
             F_p) and as the surrogates predicted them (pessimistic values with an ensemble).",
        ));
        s.push_str(&html_table(&header, &table));
    }
    if let Some(round) = column(&h, &rows, "round") {
        let mut chart = Chart::new(
            "The pick per round, measured on the platform",
            Axis::new("round", "").integer(),
            Axis::new("force", "N").including(0.0),
        )
        .size(580.0, 300.0);
        for (c, name, color) in [
            ("pick_max_detachment_force_n", "max F_d", "#1f77b4"),
            (
                "best_max_detachment_force_n",
                "max F_d of the best measured so far",
                "#2ca02c",
            ),
            (
                "pick_fd_peak_error_n",
                "F_d peak error of the models",
                "#d62728",
            ),
        ] {
            if let Some(v) = column(&h, &rows, c) {
                let pts: Vec<(f64, f64)> = round
                    .iter()
                    .copied()
                    .zip(v)
                    .filter(|p| p.1.is_finite())
                    .collect();
                chart = chart.series(Series::line(name, pts).color(color).mark(Mark::LinePoints));
            }
        }
        s.push_str(&chart_or_na(
            line_chart(&chart),
            "Round 0 is one-shot FTFOF. The best measured so far is chosen among every \
             trajectory measured up to that round (the picks and the candidates) that is at least \
             as good as the previous best in the first-priority objective, by the RHS on the \
             measured objectives; the last is written as refine/best.trajectory.json.",
        ));
    }
    s
}
