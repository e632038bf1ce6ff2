//! Section "Configuration".

use super::*;

pub(super) fn config(run: &Run<'_>) -> String {
    let mut s = String::from("<h3>manifest.json</h3>\n");
    // A manifest that is already pretty-printed is shown as written (its key order); a compact
    // one is re-indented.
    let pretty = if run.manifest_text.trim().lines().count() > 1 {
        run.manifest_text.trim_end().to_string()
    } else {
        serde_json::to_string_pretty(&run.manifest).unwrap_or_else(|_| run.manifest_text.clone())
    };
    let _ = writeln!(s, "<pre>{}</pre>", esc(&pretty));
    s.push_str("<h3>profile.toml</h3>\n");
    match &run.profile_text {
        Ok(t) => {
            let _ = writeln!(s, "<pre>{}</pre>", esc(t));
            if let Err(e) = &run.profile {
                s.push_str(&na(&format!("a validated profile ({e})")));
            }
        }
        Err(e) => {
            s.push_str(&na(e));
            if let Ok(p) = &run.profile {
                s.push_str(&para(&format!(
                    "The figures use the built-in profile {} named by the manifest.",
                    p.name
                )));
            }
        }
    }
    s
}
