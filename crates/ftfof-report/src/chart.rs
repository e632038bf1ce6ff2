//! Generic charts as self-contained, deterministic SVG: line charts and scatter plots of named
//! (x, y) series, and grouped bar charts — with axes, "nice" ticks, grid, axis labels with units
//! and a legend laid out below the plot (so it never covers data).
//!
//! The axis ranges always contain every finite data point (and the values listed in
//! [`Axis::include`]), so nothing is clipped. Non-finite points are skipped: a line is broken
//! there. The same chart always gives the same bytes.

use crate::ReportError;
use crate::svg::{Svg, TextStyle, esc};

/// The default colours of series without their own (matplotlib's "tab10").
pub const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A line through the points.
    Line,
    /// A marker at every point.
    Points,
    /// A line with a marker at every point.
    LinePoints,
}

/// A named series of (x, y) points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Name shown in the legend and the tooltips.
    pub name: String,
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// CSS colour; empty for the next colour of [`PALETTE`].
    pub color: String,
    /// Line, markers or both.
    pub mark: Mark,
    /// Dashed line.
    pub dashed: bool,
    /// Line width, px (markers have radius `width + 1.5`).
    pub width: f64,
    /// Tooltip of every marker (empty, or one per point; default "name: x = …, y = …").
    pub point_labels: Vec<String>,
}

impl Series {
    /// A solid line series.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
            color: String::new(),
            mark: Mark::Line,
            dashed: false,
            width: 1.8,
            point_labels: Vec::new(),
        }
    }

    /// A marker-only series.
    pub fn points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            mark: Mark::Points,
            width: 1.5,
            ..Series::line(name, points)
        }
    }

    /// Sets the colour.
    pub fn color(mut self, c: &str) -> Self {
        self.color = c.to_string();
        self
    }

    /// Draws the line dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }

    /// Sets the mark.
    pub fn mark(mut self, m: Mark) -> Self {
        self.mark = m;
        self
    }

    /// Sets the line width.
    pub fn width(mut self, w: f64) -> Self {
        self.width = w;
        self
    }

    /// Sets one tooltip per point.
    pub fn point_labels(mut self, labels: Vec<String>) -> Self {
        self.point_labels = labels;
        self
    }
}

/// An axis: its label, its unit and values its range must contain.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Quantity, e.g. "t".
    pub label: String,
    /// Unit, e.g. "s" (empty for none).
    pub unit: String,
    /// Values the range must contain besides the data (e.g. 0).
    pub include: Vec<f64>,
    /// Integer-valued quantity (epochs, generations, counts): ticks at least 1 apart.
    pub integer: bool,
}

impl Axis {
    /// An axis with a label and a unit.
    pub fn new(label: impl Into<String>, unit: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            unit: unit.into(),
            include: Vec::new(),
            integer: false,
        }
    }

    /// Marks the quantity as integer-valued (ticks at least 1 apart).
    pub fn integer(mut self) -> Self {
        self.integer = true;
        self
    }

    /// Makes the range contain `v`.
    pub fn including(mut self, v: f64) -> Self {
        self.include.push(v);
        self
    }

    /// "label (unit)", or the label alone.
    pub fn title(&self) -> String {
        if self.unit.is_empty() {
            self.label.clone()
        } else {
            format!("{} ({})", self.label, self.unit)
        }
    }
}

/// A line chart or scatter plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// The series, drawn in order (later ones on top).
    pub series: Vec<Series>,
    /// Width of the figure, px.
    pub width: f64,
    /// Height of the figure without the legend, px (an equal-aspect chart may be shorter).
    pub height: f64,
    /// Same scale on both axes (for paths in a plane).
    pub equal_aspect: bool,
}

impl Chart {
    /// A 560 × 340 px chart without series.
    pub fn new(title: impl Into<String>, x: Axis, y: Axis) -> Self {
        Chart {
            title: title.into(),
            x,
            y,
            series: Vec::new(),
            width: 560.0,
            height: 340.0,
            equal_aspect: false,
        }
    }

    /// Adds a series.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Sets the figure size, px.
    pub fn size(mut self, width: f64, height: f64) -> Self {
        self.width = width;
        self.height = height;
        self
    }

    /// Same scale on both axes.
    pub fn equal_aspect(mut self) -> Self {
        self.equal_aspect = true;
        self
    }
}

/// Tick positions of an axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Ticks {
    /// Lower end of the axis.
    pub lo: f64,
    /// Upper end of the axis.
    pub hi: f64,
    /// Distance between ticks (1, 2 or 5 × 10^k).
    pub step: f64,
    /// The tick values, ascending, all in [lo, hi].
    pub values: Vec<f64>,
}

fn nice_num(x: f64, round: bool) -> f64 {
    let e = x.log10().floor();
    let p = 10f64.powf(e);
    let f = x / p;
    let nf = if round {
        if f < 1.5 {
            1.0
        } else if f < 3.0 {
            2.0
        } else if f < 7.0 {
            5.0
        } else {
            10.0
        }
    } else if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    };
    nf * p
}

/// Nice ticks (about `target` of them, 1/2/5 × 10^k apart) for data in [`lo`, `hi`]: the axis
/// runs from the last tick at or below `lo` to the first at or above `hi`. A degenerate range
/// (lo = hi) is widened by 10 % of |lo| (or by 1 around 0). Inputs must be finite.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Ticks {
    ticks_min_step(lo, hi, target, 0.0)
}

/// [`nice_ticks`] with a step of at least `min_step`.
fn ticks_min_step(lo: f64, hi: f64, target: usize, min_step: f64) -> Ticks {
    let (mut lo, mut hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    let scale = lo.abs().max(hi.abs());
    if hi - lo <= scale * 1e-12 {
        let pad = if scale > 0.0 { scale * 0.1 } else { 1.0 };
        lo -= pad;
        hi += pad;
    }
    let target = target.max(2);
    let step = nice_num((hi - lo) / (target - 1) as f64, true).max(min_step);
    let k0 = (lo / step).floor();
    let k1 = (hi / step).ceil();
    if !(step.is_finite() && step > 0.0 && (k1 - k0).is_finite() && k1 - k0 <= 1000.0) {
        return plain_ticks(lo, hi);
    }
    let values = ((k0 as i64)..=(k1 as i64))
        .map(|k| k as f64 * step)
        .collect();
    Ticks {
        lo: k0 * step,
        hi: k1 * step,
        step,
        values,
    }
}

/// Ticks at the two ends only, for ranges too extreme for nice steps (e.g. spanning ±1e308).
fn plain_ticks(lo: f64, hi: f64) -> Ticks {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() && lo < hi {
        (lo, hi)
    } else {
        (-1.0, 1.0)
    };
    Ticks {
        lo,
        hi,
        step: (hi - lo).min(f64::MAX),
        values: vec![lo, hi],
    }
}

/// Ticks `step` apart inside an axis that runs over [lo, hi] (not snapped to ticks).
fn ticks_within(lo: f64, hi: f64, target: usize, min_step: f64) -> Ticks {
    let step = nice_num((hi - lo) / (target.max(2) - 1) as f64, true).max(min_step);
    let eps = step * 1e-9;
    let (k0, k1) = (((lo - eps) / step).ceil(), ((hi + eps) / step).floor());
    if !(step.is_finite() && step > 0.0 && (k1 - k0).is_finite() && k1 - k0 <= 1000.0) {
        return plain_ticks(lo, hi);
    }
    let (k0, k1) = (k0 as i64, k1 as i64);
    Ticks {
        lo,
        hi,
        step,
        values: (k0..=k1).map(|k| k as f64 * step).collect(),
    }
}

/// A tick label: as many decimals as the step needs; scientific notation for huge or tiny values.
pub fn tick_label(v: f64, step: f64) -> String {
    let mag = v.abs();
    let s = if v != 0.0 && !(1e-4..1e6).contains(&mag) {
        let digits = ((mag.log10().floor() - step.log10().floor()).max(0.0) as usize).min(6);
        format!("{v:.digits$e}")
    } else {
        let decimals = (-step.log10().floor()).clamp(0.0, 12.0) as usize;
        format!("{v:.decimals$}")
    };
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// A number with `digits` significant digits (scientific notation outside 1e-4 … 1e6; integers
/// below 1e6 without decimals), "–" when it is not finite. Deterministic.
pub fn fmt_sig(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    if v.fract() == 0.0 && v.abs() < 1e6 {
        return format!("{v:.0}");
    }
    let digits = digits.max(1);
    let mag = v.abs().log10().floor();
    if !(-4.0..6.0).contains(&mag) {
        return format!("{v:.prec$e}", prec = digits - 1);
    }
    let decimals = (digits as f64 - 1.0 - mag).max(0.0) as usize;
    format!("{v:.decimals$}")
}

/// Estimated width of `s` at font size `size` in a sans-serif font, px.
fn text_width(s: &str, size: f64) -> f64 {
    s.chars().count() as f64 * size * 0.58
}

const MARGIN_TOP: f64 = 44.0;
const MARGIN_RIGHT: f64 = 24.0;
const LEGEND_ROW: f64 = 18.0;

/// Legend entries laid out in rows across `width`: (x, row) per entry, and the number of rows.
fn legend_layout(names: &[&str], left: f64, width: f64) -> (Vec<(f64, usize)>, usize) {
    let mut out = Vec::with_capacity(names.len());
    let (mut x, mut row) = (left, 0);
    for name in names {
        let w = 30.0 + text_width(name, 11.0) + 16.0;
        if x > left && x + w > width - 8.0 {
            x = left;
            row += 1;
        }
        out.push((x, row));
        x += w;
    }
    let rows = if names.is_empty() { 0 } else { row + 1 };
    (out, rows)
}

fn draw_legend_entry(svg: &mut Svg, x: f64, y: f64, s: &Series, color: &str) {
    if s.mark != Mark::Points {
        svg.polyline(
            &[(x, y), (x + 24.0, y)],
            color,
            s.width.max(1.5),
            s.dashed,
            None,
        );
    }
    if s.mark != Mark::Line {
        svg.circle(x + 12.0, y, s.width + 1.5, color, "none", None);
    }
    svg.text(x + 30.0, y + 4.0, 11.0, "start", &s.name);
}

fn data_extent(vals: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let mut ext: Option<(f64, f64)> = None;
    for v in vals.filter(|v| v.is_finite()) {
        ext = Some(match ext {
            None => (v, v),
            Some((a, b)) => (a.min(v), b.max(v)),
        });
    }
    ext
}

/// Ticks whose labels do not overlap along a horizontal axis of `len` px.
fn horizontal_ticks(lo: f64, hi: f64, len: f64, min_step: f64) -> Ticks {
    let mut target = 8;
    loop {
        let t = ticks_min_step(lo, hi, target, min_step);
        let widest = t
            .values
            .iter()
            .map(|v| text_width(&tick_label(*v, t.step), 11.0))
            .fold(0.0, f64::max);
        let gap = len / (t.values.len().max(2) - 1) as f64;
        if widest + 10.0 <= gap || target <= 2 {
            return t;
        }
        target -= 1;
    }
}

/// Frame, grid, ticks, tick labels and axis titles of a plot area.
struct Frame {
    left: f64,
    top: f64,
    pw: f64,
    ph: f64,
}

impl Frame {
    fn draw_y_grid(&self, svg: &mut Svg, yt: &Ticks) {
        for v in &yt.values {
            let y = self.py(*v, yt);
            svg.line(self.left, y, self.left + self.pw, y, "#e6e6e6", 1.0);
            svg.line(self.left - 4.0, y, self.left, y, "#444444", 1.0);
            svg.text(
                self.left - 7.0,
                y + 4.0,
                11.0,
                "end",
                &tick_label(*v, yt.step),
            );
        }
    }

    fn py(&self, v: f64, t: &Ticks) -> f64 {
        self.top + self.ph - (v - t.lo) / (t.hi - t.lo) * self.ph
    }

    fn px(&self, v: f64, t: &Ticks) -> f64 {
        self.left + (v - t.lo) / (t.hi - t.lo) * self.pw
    }

    fn draw_box(&self, svg: &mut Svg) {
        let (l, t, r, b) = (self.left, self.top, self.left + self.pw, self.top + self.ph);
        svg.polyline(
            &[(l, t), (r, t), (r, b), (l, b), (l, t)],
            "#444444",
            1.0,
            false,
            None,
        );
    }

    fn draw_y_title(&self, svg: &mut Svg, title: &str) {
        svg.text_styled(
            16.0,
            self.top + self.ph / 2.0,
            12.0,
            "middle",
            TextStyle {
                rotate: -90.0,
                ..TextStyle::default()
            },
            title,
        );
    }
}

fn left_margin(yt: &Ticks) -> f64 {
    let widest = yt
        .values
        .iter()
        .map(|v| text_width(&tick_label(*v, yt.step), 11.0))
        .fold(0.0, f64::max);
    (widest + 36.0).max(56.0)
}

fn color_of(s: &Series, i: usize) -> &str {
    if s.color.is_empty() {
        PALETTE[i % PALETTE.len()]
    } else {
        &s.color
    }
}

fn check_size(title: &str, width: f64, height: f64) -> Result<(), ReportError> {
    if !(width.is_finite() && height.is_finite() && width >= 160.0 && height >= 120.0) {
        return Err(ReportError::Data(format!(
            "{title}: a chart must be at least 160 × 120 px, got {width} × {height}"
        )));
    }
    Ok(())
}

/// Draws a line chart (each series as its [`Mark`] says). Errors when no series has a finite
/// point, when a series has a number of point labels other than 0 or its number of points, or
/// when the size is too small.
pub fn line_chart(c: &Chart) -> Result<String, ReportError> {
    check_size(&c.title, c.width, c.height)?;
    for s in &c.series {
        if !s.point_labels.is_empty() && s.point_labels.len() != s.points.len() {
            return Err(ReportError::Data(format!(
                "{}: series `{}` has {} points but {} point labels",
                c.title,
                s.name,
                s.points.len(),
                s.point_labels.len()
            )));
        }
    }
    let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let pts = || c.series.iter().flat_map(|s| s.points.iter().filter(finite));
    let (Some(xe), Some(ye)) = (
        data_extent(pts().map(|p| p.0).chain(c.x.include.iter().copied())),
        data_extent(pts().map(|p| p.1).chain(c.y.include.iter().copied())),
    ) else {
        return Err(ReportError::Data(format!(
            "{}: no finite data to plot",
            c.title
        )));
    };
    if pts().next().is_none() {
        return Err(ReportError::Data(format!(
            "{}: no finite data to plot",
            c.title
        )));
    }
    let names: Vec<&str> = c.series.iter().map(|s| s.name.as_str()).collect();
    let min_step = |a: &Axis| if a.integer { 1.0 } else { 0.0 };
    let mut yt = ticks_min_step(ye.0, ye.1, 6, min_step(&c.y));
    let left = left_margin(&yt);
    let pw = c.width - left - MARGIN_RIGHT;
    let bottom = 50.0;
    let mut ph = c.height - MARGIN_TOP - bottom;
    let mut xt = horizontal_ticks(xe.0, xe.1, pw, min_step(&c.x));
    if c.equal_aspect {
        let scale = pw / (xt.hi - xt.lo);
        let needed = (yt.hi - yt.lo) * scale;
        let min_h = 140.0_f64.min(ph);
        if needed > ph {
            // Too tall: keep the height, widen x around its centre.
            let span = pw * (yt.hi - yt.lo) / ph;
            let mid = 0.5 * (xt.lo + xt.hi);
            xt = ticks_within(mid - span / 2.0, mid + span / 2.0, 8, min_step(&c.x));
        } else if needed < min_h {
            // Too flat: use the minimum height, widen y around its centre.
            ph = min_h;
            let span = ph / scale;
            let mid = 0.5 * (yt.lo + yt.hi);
            yt = ticks_within(mid - span / 2.0, mid + span / 2.0, 6, min_step(&c.y));
        } else {
            ph = needed;
        }
    }
    let (legend, rows) = legend_layout(&names, left, c.width);
    let legend_top = MARGIN_TOP + ph + bottom + 2.0;
    let height = legend_top + rows as f64 * LEGEND_ROW + 6.0;
    let mut svg = Svg::new(c.width, height);
    let f = Frame {
        left,
        top: MARGIN_TOP,
        pw,
        ph,
    };
    svg.text_styled(
        c.width / 2.0,
        24.0,
        14.0,
        "middle",
        TextStyle {
            bold: true,
            ..TextStyle::default()
        },
        &c.title,
    );
    f.draw_y_grid(&mut svg, &yt);
    for v in &xt.values {
        let x = f.px(*v, &xt);
        svg.line(x, f.top, x, f.top + ph, "#e6e6e6", 1.0);
        svg.line(x, f.top + ph, x, f.top + ph + 4.0, "#444444", 1.0);
        svg.text(
            x,
            f.top + ph + 17.0,
            11.0,
            "middle",
            &tick_label(*v, xt.step),
        );
    }
    f.draw_box(&mut svg);
    svg.text(
        left + pw / 2.0,
        f.top + ph + 38.0,
        12.0,
        "middle",
        &c.x.title(),
    );
    f.draw_y_title(&mut svg, &c.y.title());
    for (i, s) in c.series.iter().enumerate() {
        let color = color_of(s, i);
        if s.mark != Mark::Points {
            let mut run: Vec<(f64, f64)> = Vec::new();
            for p in s.points.iter().chain([(f64::NAN, f64::NAN)].iter()) {
                if p.0.is_finite() && p.1.is_finite() {
                    run.push((f.px(p.0, &xt), f.py(p.1, &yt)));
                } else {
                    svg.polyline(&run, color, s.width, s.dashed, Some(&s.name));
                    run.clear();
                }
            }
        }
        if s.mark != Mark::Line {
            for (k, p) in s.points.iter().enumerate() {
                if !(p.0.is_finite() && p.1.is_finite()) {
                    continue;
                }
                let tip = s.point_labels.get(k).cloned().unwrap_or_else(|| {
                    format!(
                        "{}: x = {}, y = {}",
                        s.name,
                        fmt_sig(p.0, 4),
                        fmt_sig(p.1, 4)
                    )
                });
                svg.circle(
                    f.px(p.0, &xt),
                    f.py(p.1, &yt),
                    s.width + 1.5,
                    color,
                    "none",
                    Some(&tip),
                );
            }
        }
    }
    for ((x, row), (i, s)) in legend.iter().zip(c.series.iter().enumerate()) {
        let y = legend_top + *row as f64 * LEGEND_ROW + 8.0;
        draw_legend_entry(&mut svg, *x, y, s, color_of(s, i));
    }
    Ok(svg.finish())
}

/// Draws a scatter plot: like [`line_chart`], with every series drawn as markers only.
pub fn scatter_chart(c: &Chart) -> Result<String, ReportError> {
    let mut c = c.clone();
    for s in &mut c.series {
        s.mark = Mark::Points;
    }
    line_chart(&c)
}

/// One group of bars (one bar per category).
#[derive(Debug, Clone, PartialEq)]
pub struct BarGroup {
    /// Name in the legend.
    pub name: String,
    /// CSS colour; empty for the palette's.
    pub color: String,
    /// One value per category; `None` (or non-finite) for no bar.
    pub values: Vec<Option<f64>>,
}

/// A grouped bar chart: categories along x, one bar per group in each.
#[derive(Debug, Clone, PartialEq)]
pub struct BarChart {
    /// Title above the plot.
    pub title: String,
    /// Category names along the horizontal axis.
    pub categories: Vec<String>,
    /// The groups.
    pub groups: Vec<BarGroup>,
    /// The value axis (its range always contains 0).
    pub y: Axis,
    /// Width of the figure, px.
    pub width: f64,
    /// Height of the figure without the legend, px.
    pub height: f64,
}

/// Draws a grouped bar chart with value labels. Errors when a group's number of values differs
/// from the number of categories, when there is no finite value, or when the size is too small.
pub fn bar_chart(c: &BarChart) -> Result<String, ReportError> {
    check_size(&c.title, c.width, c.height)?;
    let nc = c.categories.len();
    for g in &c.groups {
        if g.values.len() != nc {
            return Err(ReportError::Data(format!(
                "{}: group `{}` has {} values for {nc} categories",
                c.title,
                g.name,
                g.values.len()
            )));
        }
    }
    let vals = || {
        c.groups
            .iter()
            .flat_map(|g| g.values.iter().flatten().copied())
            .filter(|v| v.is_finite())
    };
    if nc == 0 || vals().next().is_none() {
        return Err(ReportError::Data(format!(
            "{}: no finite value to plot",
            c.title
        )));
    }
    let Some(ye) = data_extent(vals().chain([0.0]).chain(c.y.include.iter().copied())) else {
        return Err(ReportError::Data(format!("{}: no finite value", c.title)));
    };
    // Headroom for the value labels above the bars.
    let yt = ticks_min_step(
        ye.0,
        ye.1 + 0.06 * (ye.1 - ye.0),
        6,
        if c.y.integer { 1.0 } else { 0.0 },
    );
    let left = left_margin(&yt);
    let pw = c.width - left - MARGIN_RIGHT;
    let slot = pw / nc as f64;
    let widest = c
        .categories
        .iter()
        .map(|s| text_width(s, 11.0))
        .fold(0.0, f64::max);
    let rotate = widest > slot - 6.0;
    let bottom = if rotate { 20.0 + 0.5 * widest } else { 26.0 };
    let ph = c.height - MARGIN_TOP - bottom;
    if ph < 60.0 {
        return Err(ReportError::Data(format!(
            "{}: the category labels leave no room for the plot",
            c.title
        )));
    }
    let names: Vec<&str> = c.groups.iter().map(|g| g.name.as_str()).collect();
    let (legend, rows) = legend_layout(&names, left, c.width);
    let legend_top = MARGIN_TOP + ph + bottom + 2.0;
    let mut svg = Svg::new(c.width, legend_top + rows as f64 * LEGEND_ROW + 6.0);
    let f = Frame {
        left,
        top: MARGIN_TOP,
        pw,
        ph,
    };
    svg.text_styled(
        c.width / 2.0,
        24.0,
        14.0,
        "middle",
        TextStyle {
            bold: true,
            ..TextStyle::default()
        },
        &c.title,
    );
    f.draw_y_grid(&mut svg, &yt);
    let ng = c.groups.len().max(1) as f64;
    let bar_w = slot * 0.8 / ng;
    let y0 = f.py(0.0, &yt);
    for (i, cat) in c.categories.iter().enumerate() {
        let cx = left + (i as f64 + 0.5) * slot;
        for (gi, g) in c.groups.iter().enumerate() {
            let Some(v) = g.values[i].filter(|v| v.is_finite()) else {
                continue;
            };
            let color = if g.color.is_empty() {
                PALETTE[gi % PALETTE.len()]
            } else {
                &g.color
            };
            let x = left + i as f64 * slot + slot * 0.1 + gi as f64 * bar_w;
            let yv = f.py(v, &yt);
            svg.rect(
                x,
                yv.min(y0),
                bar_w * 0.92,
                (yv - y0).abs(),
                color,
                "none",
                Some(&format!("{cat}, {}: {}", g.name, fmt_sig(v, 4))),
            );
            if bar_w >= 16.0 {
                let ly = if v >= 0.0 { yv - 3.0 } else { yv + 11.0 };
                svg.text_styled(
                    x + bar_w * 0.46,
                    ly,
                    9.0,
                    "middle",
                    TextStyle {
                        fill: Some("#333333"),
                        ..TextStyle::default()
                    },
                    &fmt_sig(v, 3),
                );
            }
        }
        let ly = f.top + ph + 15.0;
        if rotate {
            svg.text_styled(
                cx + 4.0,
                ly,
                11.0,
                "end",
                TextStyle {
                    rotate: -30.0,
                    ..TextStyle::default()
                },
                cat,
            );
        } else {
            svg.text(cx, ly, 11.0, "middle", cat);
        }
    }
    svg.line(left, y0, left + pw, y0, "#444444", 1.0);
    f.draw_box(&mut svg);
    f.draw_y_title(&mut svg, &c.y.title());
    for ((x, row), (gi, g)) in legend.iter().zip(c.groups.iter().enumerate()) {
        let y = legend_top + *row as f64 * LEGEND_ROW + 8.0;
        let color = if g.color.is_empty() {
            PALETTE[gi % PALETTE.len()]
        } else {
            &g.color
        };
        svg.rect(*x + 4.0, y - 6.0, 16.0, 12.0, color, "none", None);
        svg.text(*x + 30.0, y + 4.0, 11.0, "start", &g.name);
    }
    Ok(svg.finish())
}

/// An HTML table with escaped cells; cells that parse as numbers get `class="num"`
/// (right-aligned by the report's style sheet).
pub fn html_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table>\n<thead><tr>");
    for h in header {
        s.push_str(&format!("<th>{}</th>", esc(h)));
    }
    s.push_str("</tr></thead>\n<tbody>\n");
    for r in rows {
        s.push_str("<tr>");
        for cell in r {
            let numeric = cell
                .trim_start_matches(['+', '-'])
                .trim_end_matches([' ', '%'])
                .parse::<f64>()
                .is_ok();
            if numeric {
                s.push_str(&format!("<td class=\"num\">{}</td>", esc(cell)));
            } else {
                s.push_str(&format!("<td>{}</td>", esc(cell)));
            }
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody>\n</table>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_chart() -> Chart {
        Chart::new(
            "v <x> & \"y\"",
            Axis::new("t", "s"),
            Axis::new("v_x", "m/s"),
        )
        .series(Series::line(
            "optimum",
            vec![(0.0, 0.0), (0.5, 0.62), (1.0, -0.1)],
        ))
        .series(
            Series::line("+V_pl", vec![(0.0, 0.8), (1.0, 0.8)])
                .color("#888888")
                .dashed(),
        )
    }

    #[test]
    fn ticks_are_nice_and_cover_the_data() {
        let t = nice_ticks(0.03, 0.97, 6);
        assert_eq!(t.step, 0.2);
        assert_eq!((t.lo, t.hi), (0.0, 1.0));
        assert_eq!(t.values.len(), 6);
        let t = nice_ticks(-7.3, 112.0, 6);
        assert_eq!(t.step, 20.0);
        assert_eq!((t.lo, t.hi), (-20.0, 120.0));
        // Degenerate ranges are widened, not divided by zero.
        let t = nice_ticks(5.0, 5.0, 6);
        assert!(t.lo < 5.0 && t.hi > 5.0 && t.step > 0.0);
        let t = nice_ticks(0.0, 0.0, 6);
        assert!(t.lo <= -1.0 && t.hi >= 1.0);
        assert_eq!(tick_label(0.30000000000000004, 0.1), "0.3");
        assert_eq!(tick_label(-0.0, 0.1), "0.0");
        assert_eq!(tick_label(120.0, 20.0), "120");
        assert_eq!(tick_label(2e-5, 1e-5), "2e-5");
        assert_eq!(fmt_sig(0.0123456, 3), "0.0123");
        assert_eq!(fmt_sig(1234.4, 3), "1234");
        assert_eq!(fmt_sig(f64::NAN, 3), "–");
        assert_eq!(fmt_sig(3.2e-7, 2), "3.2e-7");
        assert_eq!(fmt_sig(3.0, 4), "3");
        // An integer axis over 1..3 gets ticks 1 apart, not 0.2.
        let t = ticks_min_step(1.0, 3.0, 8, 1.0);
        assert_eq!(t.values, vec![1.0, 2.0, 3.0]);
        assert_eq!(nice_ticks(1.0, 3.0, 8).step, 0.2);
        // Extreme ranges give a usable axis, not a hang or a panic.
        let t = nice_ticks(-1.7e308, 1.7e308, 6);
        assert!(t.values.len() >= 2 && t.values.len() <= 1001 && t.lo < t.hi);
        let c = Chart::new("huge", Axis::new("a", ""), Axis::new("b", "")).series(Series::line(
            "h",
            vec![(-1.7e308, f64::MIN_POSITIVE), (1.7e308, 1e-300)],
        ));
        assert!(line_chart(&c).unwrap().contains("</svg>"));
    }

    #[test]
    fn line_chart_is_deterministic_escaped_and_spans_the_data() {
        let c = sample_chart();
        let a = line_chart(&c).unwrap();
        assert_eq!(a, line_chart(&c).unwrap());
        assert!(a.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
        assert!(a.contains("v &lt;x&gt; &amp; &quot;y&quot;"), "{a}");
        assert!(!a.contains("<x>"));
        // The y axis runs from -0.2 to 0.8 (contains -0.1 and +V_pl = 0.8): its end labels exist.
        assert!(
            a.contains(">-0.2</text>") && a.contains(">0.8</text>"),
            "{a}"
        );
        assert!(a.contains(">1.0</text>") && a.contains(">0.0</text>"));
        assert!(a.contains(">t (s)</text>") && a.contains(">v_x (m/s)</text>"));
        assert!(a.contains("rotate(-90.00"));
        // Two series lines + two legend swatches, the dashed one twice.
        assert_eq!(a.matches("<polyline").count(), 2 + 2 + 1);
        assert_eq!(a.matches("stroke-dasharray").count(), 2);
        assert!(a.contains(">optimum</text>") && a.contains(">+V_pl</text>"));
        assert_eq!(a.matches("<svg").count(), 1);
        assert_eq!(a.matches("</svg>").count(), 1);
        // The same data drawn with a different name gives different bytes.
        let mut d = c.clone();
        d.series[0].name = "other".into();
        assert_ne!(a, line_chart(&d).unwrap());
    }

    #[test]
    fn points_lines_and_bad_input() {
        let c = Chart::new("s", Axis::new("a", ""), Axis::new("b", ""))
            .series(Series::line(
                "gappy",
                vec![
                    (0.0, 1.0),
                    (1.0, 2.0),
                    (2.0, f64::NAN),
                    (3.0, 1.0),
                    (4.0, 0.5),
                ],
            ))
            .series(
                Series::points("pts", vec![(1.0, 1.0), (2.0, 2.0)])
                    .point_labels(vec!["P<1>".into(), "P2".into()]),
            );
        let s = line_chart(&c).unwrap();
        // The NaN splits the line in two (plus the legend swatch).
        assert_eq!(s.matches("<polyline").count(), 2 + 1 + 1);
        assert!(s.contains("<title>P&lt;1&gt;</title>"));
        let sc = scatter_chart(&c).unwrap();
        assert!(!sc.contains("<title>gappy</title></polyline>"));
        assert!(sc.contains("gappy: x = 4, y = 0.5000"), "{sc}");

        let empty = Chart::new("e", Axis::new("a", ""), Axis::new("b", ""))
            .series(Series::line("nan", vec![(f64::NAN, 1.0)]));
        assert!(line_chart(&empty).is_err());
        assert!(line_chart(&Chart::new("none", Axis::new("a", ""), Axis::new("b", ""))).is_err());
        let bad = Chart::new("b", Axis::new("a", ""), Axis::new("b", ""))
            .series(Series::points("p", vec![(1.0, 1.0)]).point_labels(vec![]))
            .series(
                Series::points("q", vec![(1.0, 1.0)]).point_labels(vec!["a".into(), "b".into()]),
            );
        assert!(line_chart(&bad).is_err());
        assert!(line_chart(&sample_chart().size(10.0, 10.0)).is_err());
    }

    #[test]
    fn equal_aspect_uses_one_scale() {
        // x spans 0..160, z spans 0..60: with equal aspect the plot is shorter than asked.
        let c = Chart::new("path", Axis::new("x", "mm"), Axis::new("z", "mm"))
            .series(Series::line(
                "p",
                vec![(0.0, 0.0), (80.0, 60.0), (160.0, 0.0)],
            ))
            .size(800.0, 600.0)
            .equal_aspect();
        let s = line_chart(&c).unwrap();
        let h: f64 = s
            .split("height=\"")
            .nth(1)
            .and_then(|r| r.split('"').next())
            .and_then(|v| v.parse().ok())
            .unwrap();
        assert!(h < 600.0, "{h}");
        let free = line_chart(&Chart {
            equal_aspect: false,
            ..c
        })
        .unwrap();
        assert!(free.contains("height=\"626.00\""), "{free}");
    }

    #[test]
    fn bar_chart_draws_every_value() {
        let c = BarChart {
            title: "max F_d".into(),
            categories: vec!["optimal".into(), "polynomial".into(), "cycloid".into()],
            groups: vec![
                BarGroup {
                    name: "ours".into(),
                    color: String::new(),
                    values: vec![Some(5.4), Some(7.49), Some(-1.0)],
                },
                BarGroup {
                    name: "paper".into(),
                    color: "#999999".into(),
                    values: vec![Some(5.0), None, Some(f64::NAN)],
                },
            ],
            y: Axis::new("F_d", "N"),
            width: 520.0,
            height: 300.0,
        };
        let s = bar_chart(&c).unwrap();
        assert_eq!(s, bar_chart(&c).unwrap());
        // Four bars + two legend swatches + the background rect.
        assert_eq!(s.matches("<rect").count(), 4 + 2 + 1);
        assert!(s.contains("polynomial, ours: 7.490"));
        assert!(s.contains(">-2</text>") || s.contains(">-1</text>"), "{s}");
        let mut bad = c.clone();
        bad.groups[0].values.pop();
        assert!(bar_chart(&bad).is_err());
        let mut none = c;
        for g in &mut none.groups {
            g.values = vec![None; 3];
        }
        assert!(bar_chart(&none).is_err());
    }

    #[test]
    fn tables_escape_and_align() {
        let t = html_table(
            &["name", "F (N)"],
            &[
                vec!["<b>".into(), "-1.5".into()],
                vec!["a&b".into(), "+8 %".into()],
            ],
        );
        assert!(t.contains("<td>&lt;b&gt;</td><td class=\"num\">-1.5</td>"));
        assert!(t.contains("<td>a&amp;b</td><td class=\"num\">+8 %</td>"));
        assert!(t.contains("<th>F (N)</th>"));
    }
}
