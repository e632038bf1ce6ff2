//! Section "Raw data".

use super::*;

pub(super) fn raw_data(run: &Run<'_>) -> String {
    let mut s = para(
        "The Pareto front (optimize/pareto.csv, as a JSON string), the selection \
         (optimize/selected.json) and the comparison (compare/table.json) are embedded as \
         <script type=\"application/json\"> elements, to re-plot without rerunning. In Python: \
         parse the page, take the element with id \"pareto-csv\", then \
         pandas.read_csv(io.StringIO(json.loads(text))).",
    );
    match read_text(run.dir, "optimize/pareto.csv") {
        Ok(csv) => {
            let json = serde_json::to_string(&csv).unwrap_or_default();
            let _ = writeln!(
                s,
                "<script type=\"application/json\" id=\"pareto-csv\">{}</script>",
                script_safe(&json)
            );
        }
        Err(e) => s.push_str(&na(&e.to_string())),
    }
    for (id, v, what) in [
        ("selected-json", &run.selected, "optimize/selected.json"),
        ("compare-json", &run.compare_json, "compare/table.json"),
    ] {
        match v {
            Ok(v) => {
                let json = serde_json::to_string(v).unwrap_or_default();
                let _ = writeln!(
                    s,
                    "<script type=\"application/json\" id=\"{id}\">{}</script>",
                    script_safe(&json)
                );
            }
            Err(e) => s.push_str(&na(&format!("{what} ({e})"))),
        }
    }
    s
}
