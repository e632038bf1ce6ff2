//! HTML pieces every section uses: notes, lead paragraphs, figures, colours.

use super::*;

/// A short "not available: …" note.
pub(super) fn na(msg: &str) -> String {
    format!("<p class=\"na\">not available: {}</p>\n", esc(msg))
}

pub(super) fn para(text: &str) -> String {
    format!("<p class=\"lead\">{}</p>\n", esc(text))
}

pub(super) fn figure(svg: &str, caption: &str) -> String {
    format!(
        "<figure>\n{svg}<figcaption>{}</figcaption>\n</figure>\n",
        esc(caption)
    )
}

/// A chart as a figure, or the chart's error as a note.
pub(super) fn chart_or_na(r: Result<String, ReportError>, caption: &str) -> String {
    match r {
        Ok(svg) => figure(&svg, caption),
        Err(e) => na(&e.to_string()),
    }
}

/// JSON text that is safe inside a `<script>` element (every `<` escaped as `\u003c`).
pub(super) fn script_safe(json: &str) -> String {
    json.replace('<', "\\u003c")
}

/// The colour of the `k`-th baseline (the optimum's red is skipped).
pub(super) fn baseline_color(k: usize) -> &'static str {
    let pal: Vec<&str> = PALETTE.iter().copied().filter(|c| *c != OPTIMUM).collect();
    pal[k % pal.len()]
}
