//! Section "Redundancy hierarchical strategy".

use super::*;

pub(super) fn rhs(run: &Run<'_>) -> String {
    let mut s = para(
        "Each level examines one objective (in priority order, cycling) over the rows still in \
         play: rows above V_r = V_mi + (V_ma − V_mi)·α are removed, and α decays by β.",
    );
    let sel = match &run.selected {
        Ok(v) => v,
        Err(e) => return s + &na(e),
    };
    let names: Vec<String> = match &run.profile {
        Ok(p) => p.objectives.iter().map(|o| o.code().to_string()).collect(),
        Err(_) => Vec::new(),
    };
    let Some(levels) = sel["rhs"]["levels"].as_array() else {
        return s + &na("optimize/selected.json has no rhs.levels");
    };
    let f = |v: &Value| v.as_f64().map(|x| fmt_sig(x, 6)).unwrap_or_default();
    let count = |v: &Value| {
        v.as_array()
            .map(|a| a.len().to_string())
            .unwrap_or_default()
    };
    let rows: Vec<Vec<String>> = levels
        .iter()
        .map(|l| {
            let col = l["column"].as_u64().map(|c| c as usize);
            let obj = match col {
                Some(c) => names
                    .get(c)
                    .cloned()
                    .unwrap_or_else(|| format!("column {c}")),
                None => String::new(),
            };
            vec![
                l["level"]
                    .as_u64()
                    .map(|v| v.to_string())
                    .unwrap_or_default(),
                obj,
                f(&l["v_mi"]),
                f(&l["v_ma"]),
                f(&l["v_r"]),
                f(&l["alpha"]),
                count(&l["kept"]),
                count(&l["removed"]),
            ]
        })
        .collect();
    if rows.is_empty() {
        s.push_str(&na("no RHS level was run (the front has a single row)"));
    } else {
        s.push_str(&html_table(
            &[
                "level",
                "objective",
                "V_mi",
                "V_ma",
                "V_r",
                "α",
                "kept",
                "removed",
            ],
            &rows,
        ));
    }
    s.push_str(&para(&format!(
        "Chosen row: {}; stop: {}.",
        sel["rhs"]["chosen"]
            .as_u64()
            .or(sel["row"].as_u64())
            .map(|v| v.to_string())
            .unwrap_or_else(|| "?".into()),
        sel["rhs"]["stop"].as_str().unwrap_or("?")
    )));
    s
}
