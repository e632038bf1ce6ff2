//! Section "DILATE vs MSE".

use super::*;

pub(super) fn metric_unit(k: &str) -> &'static str {
    match k {
        "mse" | "dtw" => "N²",
        "peak_error" => "N",
        "peak_error_pct" => "%",
        "peak_time_error" => "s",
        _ => "",
    }
}

pub(super) fn dilate_vs_mse(run: &Run<'_>) -> String {
    let mut s = para(
        "Validation metrics of the two loss functions, from the models' sidecars (computed by \
         `ftfof train` on its held-out split, in physical units). val_loss is each model's own \
         training loss, so it does not compare across losses; MSE, DTW, TDI and the peak errors \
         do. The predictions of both pairs are overlaid in the force figures above.",
    );
    let mut cols: Vec<(String, serde_json::Map<String, Value>)> = Vec::new();
    let mut notes = String::new();
    for (dir, label) in [("models", "DILATE"), ("models-mse", "MSE")] {
        for (stem, target) in [("fd", "F_d"), ("fp", "F_p")] {
            match read_json(run.dir, &format!("{dir}/{stem}.json")) {
                Ok(v) => {
                    let kind = v["loss"]["kind"].as_str().unwrap_or(label).to_uppercase();
                    let metrics = v["metrics"].as_object().cloned().unwrap_or_default();
                    cols.push((format!("{target}, {kind} ({dir}/)"), metrics));
                }
                Err(e) => notes.push_str(&na(&if dir == "models-mse" {
                    format!("{e} (train the MSE pair with `ftfof train --loss mse --out RUN/models-mse`)")
                } else {
                    e.to_string()
                })),
            }
        }
    }
    if cols.is_empty() {
        return s + &notes;
    }
    let mut keys: Vec<String> = cols.iter().flat_map(|c| c.1.keys().cloned()).collect();
    keys.sort();
    keys.dedup();
    let rows: Vec<Vec<String>> = keys
        .iter()
        .map(|k| {
            let unit = metric_unit(k);
            let mut r = vec![if unit.is_empty() {
                k.clone()
            } else {
                format!("{k} ({unit})")
            }];
            r.extend(cols.iter().map(|c| {
                c.1.get(k)
                    .and_then(Value::as_f64)
                    .map(|v| fmt_sig(v, 4))
                    .unwrap_or_else(|| "–".into())
            }));
            r
        })
        .collect();
    let mut header: Vec<&str> = vec!["validation metric"];
    header.extend(cols.iter().map(|c| c.0.as_str()));
    s.push_str(&html_table(&header, &rows));
    if let Some(sentence) = dilate_trade_off(&cols) {
        s.push_str(&para(&sentence));
    }
    s + &notes
}

/// One sentence on what the DILATE-vs-MSE figures of this run show: per target, DILATE's MSE
/// against the MSE model's, and its peak-force and peak-timing errors (from the sidecars).
pub(super) fn dilate_trade_off(
    cols: &[(String, serde_json::Map<String, Value>)],
) -> Option<String> {
    let metric = |target: &str, dir: &str, k: &str| {
        cols.iter()
            .find(|(label, _)| {
                label.starts_with(&format!("{target},")) && label.ends_with(&format!("({dir}/)"))
            })
            .and_then(|(_, m)| m.get(k))
            .and_then(Value::as_f64)
            .filter(|v| v.is_finite())
    };
    let cmp = |d: f64, m: f64| {
        if d < m {
            "lower"
        } else if d > m {
            "higher"
        } else {
            "equal"
        }
    };
    let mut parts = Vec::new();
    let (mut wins, mut losses): (Vec<String>, Vec<String>) = (Vec::new(), Vec::new());
    for target in ["F_d", "F_p"] {
        let (Some(dm), Some(mm)) = (
            metric(target, "models", "mse"),
            metric(target, "models-mse", "mse"),
        ) else {
            continue;
        };
        let ratio = if mm > 0.0 { dm / mm } else { f64::INFINITY };
        let mut p = if ratio >= 1.5 {
            format!(
                "{target}: DILATE's MSE is {}× the MSE model's ({} vs {} N²)",
                fmt_sig(ratio, 2),
                fmt_sig(dm, 3),
                fmt_sig(mm, 3)
            )
        } else if ratio <= 1.0 / 1.5 {
            format!(
                "{target}: DILATE's MSE is 1/{} of the MSE model's ({} vs {} N²)",
                fmt_sig(1.0 / ratio, 2),
                fmt_sig(dm, 3),
                fmt_sig(mm, 3)
            )
        } else {
            format!(
                "{target}: DILATE's MSE is close to the MSE model's ({} vs {} N²)",
                fmt_sig(dm, 3),
                fmt_sig(mm, 3)
            )
        };
        tally(dm, mm, format!("{target} MSE"), &mut wins, &mut losses);
        if let (Some(dp), Some(mp)) = (
            metric(target, "models", "peak_error"),
            metric(target, "models-mse", "peak_error"),
        ) {
            p.push_str(&format!(
                ", its peak error {} ({} vs {} N)",
                cmp(dp, mp),
                fmt_sig(dp, 3),
                fmt_sig(mp, 3)
            ));
            tally(
                dp,
                mp,
                format!("{target} peak error"),
                &mut wins,
                &mut losses,
            );
        }
        if let (Some(dt), Some(mt)) = (
            metric(target, "models", "peak_time_error"),
            metric(target, "models-mse", "peak_time_error"),
        ) {
            p.push_str(&format!(
                ", its peak timing error {} ({:.0} vs {:.0} ms)",
                cmp(dt, mt),
                dt * 1e3,
                mt * 1e3
            ));
            tally(
                dt,
                mt,
                format!("{target} peak timing"),
                &mut wins,
                &mut losses,
            );
        }
        parts.push(p);
    }
    if parts.is_empty() {
        return None;
    }
    let verdict = match (wins.is_empty(), losses.is_empty()) {
        (true, _) => "in this run DILATE is better than MSE on none of these figures, although the paper chose it for the shape and timing of the force curves".to_string(),
        (false, true) => "in this run DILATE is at least as good as MSE on every one of these figures".to_string(),
        (false, false) => format!(
            "the paper chose DILATE for the shape and timing of the force curves; in this run it trades {} for {}",
            losses.join(", "),
            wins.join(", ")
        ),
    };
    Some(format!(
        "What the figures show: {}; {verdict}.",
        parts.join("; ")
    ))
}

/// Counts one DILATE-vs-MSE figure (lower is better) as a win or a loss for DILATE.
pub(super) fn tally(
    dilate: f64,
    mse: f64,
    what: String,
    wins: &mut Vec<String>,
    losses: &mut Vec<String>,
) {
    if dilate < mse {
        wins.push(what);
    } else if dilate > mse {
        losses.push(what);
    }
}
