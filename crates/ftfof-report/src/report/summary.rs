//! Section "Run summary": the manifest's stages, times and settings.

use super::*;

pub(super) fn summary(run: &Run<'_>) -> String {
    let mut s = String::new();
    let Some(obj) = run.manifest.as_object() else {
        return na("manifest.json is not an object");
    };
    let rows: Vec<Vec<String>> = obj
        .iter()
        .filter_map(|(k, v)| {
            scalar_text(v).map(|t| match v.as_u64() {
                // A date a reader can use, with the raw value for scripts.
                Some(secs) if k == "started_unix_s" => {
                    vec![k.clone(), format!("{} ({t})", crate::date::utc_date(secs))]
                }
                _ => vec![k.clone(), t],
            })
        })
        .collect();
    if rows.is_empty() {
        s.push_str(&na("the manifest has no top-level scalar fields"));
    } else {
        s.push_str(&html_table(&["manifest field", "value"], &rows));
    }
    match obj.get("stages").and_then(Value::as_array) {
        Some(stages) if !stages.is_empty() => {
            s.push_str("<h3>Stages</h3>\n");
            let rows: Vec<Vec<String>> = stages
                .iter()
                .map(|st| {
                    let field = |k: &str| st.get(k).and_then(scalar_text).unwrap_or_default();
                    let wall = st
                        .get("wall_time_s")
                        .and_then(num)
                        .map(|v| format!("{v:.3}"))
                        .unwrap_or_default();
                    let other: Vec<String> = st
                        .as_object()
                        .map(|o| {
                            o.iter()
                                .filter(|(k, _)| {
                                    !["name", "status", "wall_time_s"].contains(&k.as_str())
                                })
                                .filter_map(|(k, v)| scalar_text(v).map(|t| format!("{k} = {t}")))
                                .collect()
                        })
                        .unwrap_or_default();
                    vec![field("name"), field("status"), wall, other.join("; ")]
                })
                .collect();
            s.push_str(&html_table(
                &["stage", "status", "wall time (s)", "other fields"],
                &rows,
            ));
        }
        _ => s.push_str(&na("the manifest lists no stages")),
    }
    if let Err(e) = &run.profile {
        s.push_str(&na(&format!(
            "the profile ({e}); the limits and objective names are left out of the figures"
        )));
    }
    s.push_str("<h3>Chosen trajectory</h3>\n");
    match &run.selected {
        Ok(sel) => {
            let names = match &run.profile {
                Ok(p) => p.objectives.iter().map(|o| o.code().to_string()).collect(),
                Err(_) => Vec::new(),
            };
            let objs: Vec<String> = sel["objectives"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .enumerate()
                        .map(|(i, v)| {
                            let name = names.get(i).cloned().unwrap_or_else(|| format!("f{i}"));
                            format!(
                                "{name} = {} {}",
                                v.as_f64().map(|x| fmt_sig(x, 5)).unwrap_or_default(),
                                objective_unit(&name)
                            )
                            .trim_end()
                            .to_string()
                        })
                        .collect()
                })
                .unwrap_or_default();
            let decision: Vec<String> = sel["decision"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(Value::as_f64)
                        .map(|v| format!("{:.2}", v * 1e3))
                        .collect()
                })
                .unwrap_or_default();
            let row = sel["row"]
                .as_u64()
                .map(|r| r.to_string())
                .unwrap_or_default();
            s.push_str(&html_table(
                &[
                    "front row",
                    "objectives (priority order)",
                    "decision vector (mm)",
                ],
                &[vec![row, objs.join(", "), decision.join(", ")]],
            ));
        }
        Err(e) => s.push_str(&na(e)),
    }
    s
}
