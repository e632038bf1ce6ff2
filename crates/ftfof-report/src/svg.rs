//! A minimal SVG writer with deterministic number formatting.

use std::fmt::Write as _;

/// Formats a coordinate with two decimals (deterministic, compact).
pub fn n(v: f64) -> String {
    let s = format!("{v:.2}");
    if s == "-0.00" { "0.00".into() } else { s }
}

/// Escapes text for XML content and attribute values.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// An SVG document being built.
#[derive(Debug, Clone)]
pub struct Svg {
    body: String,
    width: f64,
    height: f64,
}

impl Svg {
    /// An empty document of `width` × `height` px.
    pub fn new(width: f64, height: f64) -> Self {
        Svg {
            body: String::new(),
            width,
            height,
        }
    }

    /// A line segment.
    pub fn line(&mut self, x1: f64, y1: f64, x2: f64, y2: f64, stroke: &str, width: f64) {
        let _ = writeln!(
            self.body,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="{}"/>"#,
            n(x1),
            n(y1),
            n(x2),
            n(y2),
            esc(stroke),
            n(width)
        );
    }

    /// A filled circle with an optional tooltip.
    pub fn circle(
        &mut self,
        cx: f64,
        cy: f64,
        r: f64,
        fill: &str,
        stroke: &str,
        title: Option<&str>,
    ) {
        let t = title
            .map(|t| format!("<title>{}</title>", esc(t)))
            .unwrap_or_default();
        let _ = writeln!(
            self.body,
            r#"<circle cx="{}" cy="{}" r="{}" fill="{}" stroke="{}">{t}</circle>"#,
            n(cx),
            n(cy),
            n(r),
            esc(fill),
            esc(stroke)
        );
    }

    /// An open polyline through `points` (no fill), optionally dashed, with an optional tooltip.
    /// Fewer than two points draw nothing.
    pub fn polyline(
        &mut self,
        points: &[(f64, f64)],
        stroke: &str,
        width: f64,
        dashed: bool,
        title: Option<&str>,
    ) {
        if points.len() < 2 {
            return;
        }
        let pts: Vec<String> = points
            .iter()
            .map(|(x, y)| format!("{},{}", n(*x), n(*y)))
            .collect();
        let dash = if dashed {
            r#" stroke-dasharray="6 4""#
        } else {
            ""
        };
        let t = title
            .map(|t| format!("<title>{}</title>", esc(t)))
            .unwrap_or_default();
        let _ = writeln!(
            self.body,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{}" stroke-linejoin="round" stroke-linecap="round"{dash}>{t}</polyline>"#,
            pts.join(" "),
            esc(stroke),
            n(width)
        );
    }

    /// A rectangle (top-left corner `x`, `y`), with an optional tooltip.
    #[allow(clippy::too_many_arguments)]
    pub fn rect(
        &mut self,
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: &str,
        stroke: &str,
        title: Option<&str>,
    ) {
        let t = title
            .map(|t| format!("<title>{}</title>", esc(t)))
            .unwrap_or_default();
        let _ = writeln!(
            self.body,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{}" stroke="{}">{t}</rect>"#,
            n(x),
            n(y),
            n(w.max(0.0)),
            n(h.max(0.0)),
            esc(fill),
            esc(stroke)
        );
    }

    /// Text anchored at (x, y): `anchor` is "start", "middle" or "end".
    pub fn text(&mut self, x: f64, y: f64, size: f64, anchor: &str, s: &str) {
        self.text_styled(x, y, size, anchor, TextStyle::default(), s);
    }

    /// Text anchored at (x, y) with a weight, a colour and a rotation about the anchor.
    pub fn text_styled(
        &mut self,
        x: f64,
        y: f64,
        size: f64,
        anchor: &str,
        style: TextStyle<'_>,
        s: &str,
    ) {
        let mut extra = String::new();
        if style.bold {
            extra.push_str(r#" font-weight="bold""#);
        }
        if let Some(c) = style.fill {
            let _ = write!(extra, r#" fill="{}""#, esc(c));
        }
        if style.rotate != 0.0 {
            let _ = write!(
                extra,
                r#" transform="rotate({} {} {})""#,
                n(style.rotate),
                n(x),
                n(y)
            );
        }
        let _ = writeln!(
            self.body,
            r#"<text x="{}" y="{}" font-family="sans-serif" font-size="{}" text-anchor="{}"{extra}>{}</text>"#,
            n(x),
            n(y),
            n(size),
            esc(anchor),
            esc(s)
        );
    }

    /// The finished document.
    pub fn finish(self) -> String {
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n{}</svg>\n",
            self.body,
            w = n(self.width),
            h = n(self.height)
        )
    }
}

/// Optional styling of [`Svg::text_styled`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TextStyle<'a> {
    /// Bold text.
    pub bold: bool,
    /// Fill colour (default: black).
    pub fill: Option<&'a str>,
    /// Rotation in degrees about the anchor point (negative: counter-clockwise).
    pub rotate: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_escaping() {
        assert_eq!(n(-0.001), "0.00");
        assert_eq!(n(1.005), "1.00");
        assert_eq!(n(-2.5), "-2.50");
        assert_eq!(esc(r#"a<b>&"c""#), "a&lt;b&gt;&amp;&quot;c&quot;");
        let mut s = Svg::new(10.0, 10.0);
        s.text_styled(
            1.0,
            2.0,
            3.0,
            "end",
            TextStyle {
                bold: true,
                fill: Some("red"),
                rotate: -90.0,
            },
            "<x>",
        );
        s.polyline(&[(0.0, 0.0)], "black", 1.0, false, None);
        s.polyline(&[(0.0, 0.0), (1.0, 1.0)], "black", 1.0, true, Some("a&b"));
        let out = s.finish();
        assert!(
            out.contains(r#"transform="rotate(-90.00 1.00 2.00)""#),
            "{out}"
        );
        assert!(out.contains("&lt;x&gt;</text>"));
        assert_eq!(out.matches("<polyline").count(), 1);
        assert!(out.contains(r#"stroke-dasharray="6 4"><title>a&amp;b</title>"#));
    }
}
