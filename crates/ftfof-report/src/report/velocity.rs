//! Section "Velocity profiles".

use super::*;

/// One curve of the velocity figures: name, colour, line width, times (s), [v_x, v_z] (m/s).
pub(super) type VelocityCurve<'a> = (String, &'a str, f64, Vec<f64>, Vec<[f64; 2]>);

pub(super) fn velocity(run: &Run<'_>) -> String {
    let mut s = para(
        "Commanded foot velocity against time for the optimum (red) and the baselines, with the \
         velocity limits ±V_pl of the profile (dashed).",
    );
    let mut notes = String::new();
    let mut curves: Vec<VelocityCurve<'_>> = Vec::new();
    for (k, t) in run.baselines().iter().enumerate() {
        match &t.velocity {
            Some(v) => curves.push((t.id.clone(), baseline_color(k), 1.5, t.t.clone(), v.clone())),
            None => notes.push_str(&na(&format!(
                "the velocity of {} (a custom curve without an analytic form)",
                t.id
            ))),
        }
    }
    if let Err(e) = &run.compare_runs {
        notes.push_str(&na(&format!("the baselines' velocities ({e})")));
    }
    let mut duration = curves
        .iter()
        .filter_map(|c| c.3.last().copied())
        .fold(0.0, f64::max);
    match run.optimum.as_ref().map(|tr| tr.sample(CURVE_SAMPLES)) {
        Ok(Ok(smp)) => {
            duration = duration.max(smp.t.last().copied().unwrap_or(0.0));
            curves.push((
                "optimum".into(),
                OPTIMUM,
                2.6,
                smp.t.clone(),
                smp.velocity.iter().map(|v| [v.x, v.z]).collect(),
            ));
        }
        Ok(Err(e)) => notes.push_str(&na(&format!("the optimum cannot be sampled: {e}"))),
        Err(e) => notes.push_str(&na(&format!("the optimum ({e})"))),
    }
    if curves.is_empty() {
        return s + &notes;
    }
    let limits = match &run.profile {
        Ok(p) => Some(p.limits.velocity_mps),
        Err(e) => {
            notes.push_str(&na(&format!("the velocity limits ({e})")));
            None
        }
    };
    s.push_str("<div class=\"figs\">\n");
    for (axis, name) in [(0usize, "v_x"), (1, "v_z")] {
        let mut chart = Chart::new(
            format!("{name}(t)"),
            Axis::new("t", "s"),
            Axis::new(name, "m/s"),
        )
        .size(580.0, 360.0);
        if let Some(l) = limits {
            let v = l[axis];
            chart = chart.series(
                Series::line(
                    format!("±V_pl,{} = {v:.2} m/s", if axis == 0 { "x" } else { "z" }),
                    vec![
                        (0.0, v),
                        (duration, v),
                        (f64::NAN, f64::NAN),
                        (0.0, -v),
                        (duration, -v),
                    ],
                )
                .color("#777777")
                .dashed()
                .width(1.2),
            );
        }
        for (id, color, w, t, v) in &curves {
            chart = chart.series(
                Series::line(
                    id.clone(),
                    t.iter().zip(v).map(|(t, v)| (*t, v[axis])).collect(),
                )
                .color(color)
                .width(*w),
            );
        }
        s.push_str(&chart_or_na(
            line_chart(&chart),
            &format!("{name} of the foot; the limit applies to |{name}|."),
        ));
    }
    s.push_str("</div>\n");
    s + &notes
}
