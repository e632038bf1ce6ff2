//! Section "Comparison with the baselines".

use super::*;

/// One comparison row's smallest film bend radius against f_c, in mm.
/// The row's set (pick, reference, like-for-like, random, paper) with the baselines' lift and
/// duration; tables written before the fixed reference set have no `set`.
pub(super) fn set_cell(r: &CompareRow) -> String {
    let set = r.set.as_deref().unwrap_or("–");
    match (r.lift_height_m, r.duration_s) {
        (Some(l), Some(d)) => format!("{set} ({} mm, {} s)", fmt_sig(l * 1e3, 3), fmt_sig(d, 4)),
        _ => set.to_string(),
    }
}

pub(super) fn film_radius_cell(r: Option<f64>, fc: Option<f64>) -> String {
    match (r, fc) {
        (Some(r), Some(fc)) if r < fc => format!("{:.2} < f_c (over-bent)", r * 1e3),
        (Some(r), Some(_)) => format!("{:.2} ≥ f_c", r * 1e3),
        (Some(r), None) => format!("{:.2}", r * 1e3),
        (None, _) => "–".into(),
    }
}

pub(super) fn comparison(run: &Run<'_>) -> String {
    let mut s = String::new();
    let t = match &run.compare {
        Ok(t) => t,
        Err(e) => return na(e),
    };
    if let (Some(l), Some(apex)) = (t.reference_lift_m, t.pick_apex_m) {
        s.push_str(&para(&format!(
            "The changes in % are against the fixed reference polynomial: lift {} mm ({}), \
             duration {} s, the same for every seed. The like-for-like baselines (`-at-apex`) \
             run at the pick's own apex, {} mm, and duration; the last columns are against \
             that polynomial.",
            fmt_sig(l * 1e3, 3),
            t.reference_lift_source.as_deref().unwrap_or("?"),
            t.reference_duration_s
                .map(|v| fmt_sig(v, 4))
                .unwrap_or_else(|| "?".into()),
            fmt_sig(apex * 1e3, 3)
        )));
    }
    s.push_str(&para(&format!(
        "{} on the virtual platform (surface {}, duration {} s). {}",
        if t.profile.is_empty() {
            "?"
        } else {
            &t.profile
        },
        if t.surface.is_empty() {
            "?"
        } else {
            &t.surface
        },
        t.duration_s
            .map(|v| fmt_sig(v, 4))
            .unwrap_or_else(|| "?".into()),
        t.note
    )));
    let rows = &t.rows;
    let paper = t.paper.as_ref();
    let paper_of = |name: &str, figure: fn(&PaperRow) -> f64| -> Option<f64> {
        // The paper's Table 2 "optimal" is its P_f, our row `paper-optimum` (and the one our
        // pick is read against); the like-for-like baselines have no counterpart there.
        let name = if name == "paper-optimum" {
            "optimal"
        } else {
            name
        };
        paper?.iter().find(|r| r.trajectory == name).map(figure)
    };
    let f = |v: Option<f64>, d: usize| v.map(|x| format!("{x:.d$}")).unwrap_or_else(|| "–".into());
    let pct = |v: Option<f64>| {
        v.map(|x| {
            let s = format!("{x:+.0} %");
            if s == "-0 %" || s == "+0 %" {
                "0 %".to_string()
            } else {
                s
            }
        })
        .unwrap_or_else(|| "–".into())
    };
    // The film's minimum bend radius f_c (tables written before issue 23 have none).
    let fc = t.film_min_bend_radius_m;
    let film_header = match fc {
        Some(v) => format!("film bend radius (mm) vs f_c = {} mm", fmt_sig(v * 1e3, 3)),
        None => "film bend radius (mm)".to_string(),
    };
    let mut table = Vec::new();
    let mut cats = Vec::new();
    type Figures = (fn(&CompareRow) -> Option<f64>, fn(&PaperRow) -> f64);
    let keys: [(Figures, &str, &str); 3] = [
        (
            (|r| r.max_detachment_force_n, |p| p.max_detachment_force_n),
            "max F_d",
            "N",
        ),
        (
            (|r| r.max_prepressure_n, |p| p.max_prepressure_n),
            "max F_p",
            "N",
        ),
        (
            (|r| r.max_body_jitter_mps2, |p| p.max_body_jitter_mps2),
            "max body jitter",
            "m/s²",
        ),
    ];
    let mut ours: Vec<Vec<Option<f64>>> = vec![Vec::new(); 3];
    let mut theirs: Vec<Vec<Option<f64>>> = vec![Vec::new(); 3];
    for r in rows {
        let name = r.trajectory.clone();
        let cons = if r.meets_profile_constraints {
            "met".to_string()
        } else {
            format!("violated: {}", r.violated.join(", "))
        };
        table.push(vec![
            name.clone(),
            f(r.max_detachment_force_n, 2),
            f(paper_of(&name, |p| p.max_detachment_force_n), 2),
            f(r.max_prepressure_n, 2),
            f(paper_of(&name, |p| p.max_prepressure_n), 2),
            f(r.max_body_jitter_mps2, 1),
            f(paper_of(&name, |p| p.max_body_jitter_mps2), 1),
            f(r.max_detachment_jitter_mps2, 1),
            f(r.max_landing_jitter_mps2, 1),
            pct(r.fd_change_vs_polynomial_pct),
            pct(r.jitter_change_vs_polynomial_pct),
            pct(r.detachment_jitter_change_vs_polynomial_pct),
            film_radius_cell(r.min_film_bend_radius_m, fc),
            cons,
            r.flags.join(", "),
            set_cell(r),
            pct(r.fd_change_vs_polynomial_at_apex_pct),
            pct(r.jitter_change_vs_polynomial_at_apex_pct),
        ]);
        for (i, ((ours_of, theirs_of), _, _)) in keys.iter().enumerate() {
            ours[i].push(ours_of(r));
            theirs[i].push(paper_of(&name, *theirs_of));
        }
        cats.push(name);
    }
    let mut header = vec![
        "trajectory",
        "max F_d (N)",
        "paper (N)",
        "max F_p (N)",
        "paper (N)",
        "max jitter (m/s²)",
        "paper (m/s²)",
        "jitter in detachment (m/s²)",
        "jitter in landing window, t ≥ T2 (m/s²)",
        "F_d change vs polynomial (%)",
        "jitter change vs polynomial (%)",
        "detachment jitter change vs polynomial (%)",
        film_header.as_str(),
        "profile constraints",
        "platform flags",
        "set",
        "F_d change vs polynomial at the pick's apex (%)",
        "jitter change vs polynomial at the pick's apex (%)",
    ];
    // Tables written before the landing-window column (issue 17) have none: drop it.
    if rows.iter().all(|r| r.max_landing_jitter_mps2.is_none()) {
        header.remove(8);
        for r in &mut table {
            r.remove(8);
        }
    }
    if paper.is_none() {
        // No paper figures for this profile: drop the empty "paper" columns.
        for c in [6, 4, 2] {
            header.remove(c);
            for r in &mut table {
                r.remove(c);
            }
        }
    }
    s.push_str(&html_table(&header, &table));
    for sentence in contradictions(rows, paper) {
        s.push_str(&format!("<p>{}</p>\n", esc(&sentence)));
    }
    if paper.is_none() {
        s.push_str(&na(
            "the paper's figures (the paper reports Table 2 for MST-M3F only)",
        ));
    }
    s.push_str("<div class=\"figs\">\n");
    for (i, (_, label, unit)) in keys.iter().enumerate() {
        let mut groups = vec![BarGroup {
            name: "ours (virtual platform)".into(),
            color: "#1f77b4".into(),
            values: ours[i].clone(),
        }];
        if paper.is_some() {
            groups.push(BarGroup {
                name: "paper (hardware)".into(),
                color: "#bbbbbb".into(),
                values: theirs[i].clone(),
            });
        }
        s.push_str(&chart_or_na(
            crate::chart::bar_chart(&BarChart {
                title: (*label).to_string(),
                categories: cats.clone(),
                groups,
                y: Axis::new(*label, *unit),
                width: 380.0,
                height: 320.0,
            }),
            &format!("{label} per trajectory."),
        ));
    }
    s.push_str("</div>\n");
    s
}

/// A sentence of interpretation for each headline result (the optimum against the polynomial:
/// max F_d, whole-trial body jitter) whose sign contradicts the paper's, from the run's numbers.
pub(super) fn contradictions(rows: &[CompareRow], paper: Option<&Vec<PaperRow>>) -> Vec<String> {
    let Some(paper) = paper else {
        return Vec::new();
    };
    let row = |name: &str| rows.iter().find(|r| r.trajectory == name);
    let paper_value = |name: &str, figure: fn(&PaperRow) -> f64| {
        paper.iter().find(|r| r.trajectory == name).map(figure)
    };
    let (Some(opt), Some(poly)) = (row("optimal"), row("polynomial")) else {
        return Vec::new();
    };
    let pct = |x: f64| format!("{x:+.0} %");
    let mut out = Vec::new();
    type Change = (fn(&PaperRow) -> f64, fn(&CompareRow) -> Option<f64>);
    let jitter: Change = (
        |p| p.max_body_jitter_mps2,
        |r| r.jitter_change_vs_polynomial_pct,
    );
    let fd: Change = (
        |p| p.max_detachment_force_n,
        |r| r.fd_change_vs_polynomial_pct,
    );
    for ((paper_figure, change), is_jitter, what, unit) in [
        (fd, false, "maximum detachment force", "N"),
        (jitter, true, "whole-trial body jitter", "m/s²"),
    ] {
        let (Some(ours), Some(p_opt), Some(p_poly)) = (
            change(opt),
            paper_value("optimal", paper_figure),
            paper_value("polynomial", paper_figure),
        ) else {
            continue;
        };
        let theirs = 100.0 * (p_opt - p_poly) / p_poly;
        if ours.round() == 0.0 || ours.signum() == theirs.signum() {
            continue;
        }
        let mut s = format!(
            "The optimum's {what} is {} against the polynomial here, while the paper reports {}.",
            pct(ours),
            pct(theirs)
        );
        if is_jitter
            && let (Some(whole), Some(det)) =
                (opt.max_body_jitter_mps2, opt.max_detachment_jitter_mps2)
        {
            let det_change = opt.detachment_jitter_change_vs_polynomial_pct;
            if det < whole * (1.0 - 1e-9) {
                s.push_str(&format!(
                    " The optimum's maximum ({} {unit}) occurs at the landing, after the detachment window; during detachment, the jitter the paper discusses, it is {} {unit}{}.",
                    fmt_sig(whole, 3),
                    fmt_sig(det, 3),
                    det_change
                        .map(|c| format!(" ({} against the polynomial)", pct(c)))
                        .unwrap_or_default()
                ));
            } else {
                s.push_str(&format!(
                    " The optimum's maximum ({} {unit}) occurs during detachment, so it is not the landing impact of the virtual platform.",
                    fmt_sig(whole, 3)
                ));
            }
            if let Some(pw) = poly.max_body_jitter_mps2 {
                s.push_str(&format!(
                    " The polynomial's maximum is {} {unit}.",
                    fmt_sig(pw, 3)
                ));
            }
        }
        out.push(s);
    }
    out
}
