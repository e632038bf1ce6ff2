//! The importer: reads and validates recordings (real or virtual), derives F_d(t) and F_p(t)
//! (physics-model.md §3.13) and resamples them onto the models' grid.
//!
//! Each problem names its file and, where it has one, its line ([`Problem`]). A data set with
//! bad trials is refused unless the caller asks to skip them; skipped trials are listed, never
//! silently dropped.
//!
//! Derivation (never stored as ground truth):
//!
//! * fz is tare-corrected: fz_c = fz − tare_N[2];
//! * t_switch = the first sample with photo_switch = 1; t_plate_ready from the meta events, or
//!   when module_pos_m first reaches its final value;
//! * F_d(t) = fz_c on [0, t_switch + 50 ms], F_p(t) = −fz_c on [t_plate_ready, t_end];
//! * both are resampled by linear interpolation onto n uniform instants over [0, T]
//!   (T = the trajectory's duration), and are 0 outside their windows (the foot is in the air);
//! * scalar features: max F_d and mean F_d on [0, t_switch], max F_p, f_s7 of the resampled F_d
//!   and max |a| of the IMU, from the full-rate data.

use crate::dataset::{Dataset, DatasetTrial, ScalarFeatures};
use crate::recording::{
    ForceTable, ImuTable, Manifest, Meta, Recording, TrajTable, TrajectoryType, content_hash,
};
use crate::reference::VerticalLift;
use ftfof_core::fileio::{MAX_SERIES_BYTES, MAX_TEXT_BYTES, read_capped, read_capped_to_string};
use ftfof_core::{
    Baseline, BaselineKind, BezierTrajectory, ControlPoints, FootCurve, Point3, SegmentDurations,
};
use std::fmt;
use std::path::{Path, PathBuf};

/// Window after the photo switch that still belongs to F_d, s.
pub const FD_WINDOW_AFTER_SWITCH_S: f64 = 0.05;

/// At most this many problems are reported per file.
const MAX_PROBLEMS_PER_FILE: usize = 20;

/// The kind of a validation problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProblemKind {
    /// A file is missing or unreadable.
    Missing,
    /// meta.json does not match the schema (unknown field, wrong type, missing field).
    Schema,
    /// The format version is not supported.
    FormatVersion,
    /// A column's unit suffix is wrong, or the sample rate disagrees with the time column.
    Units,
    /// A required column is missing.
    MissingColumn,
    /// A column is not part of the format.
    ExtraColumn,
    /// A row has too few fields, the file ends mid-line, or it stops before the trial ends.
    Truncated,
    /// A value is NaN or infinite.
    NonFinite,
    /// A value cannot be parsed or is out of range.
    Value,
    /// Time does not increase strictly.
    NonMonotonicTime,
    /// The files cover different time spans or lengths.
    LengthMismatch,
    /// The photo switch never fires.
    PhotoSwitchNeverFires,
    /// A file's content hash differs from the manifest.
    HashMismatch,
    /// A file is larger than the limit for its kind ([`ftfof_core::fileio`]).
    TooLarge,
}

/// One validation problem, with its file and line.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The file.
    pub file: PathBuf,
    /// 1-based line, if the problem has one.
    pub line: Option<usize>,
    /// Kind.
    pub kind: ProblemKind,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: {}", self.file.display(), l, self.message),
            None => write!(f, "{}: {}", self.file.display(), self.message),
        }
    }
}

fn problem(file: &Path, line: Option<usize>, kind: ProblemKind, message: String) -> Problem {
    Problem {
        file: file.to_path_buf(),
        line,
        kind,
        message,
    }
}

/// A column of a CSV file of the format: name and whether it is required.
struct ColumnSpec {
    name: &'static str,
    required: bool,
}

const TRAJ_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec {
        name: "t_s",
        required: true,
    },
    ColumnSpec {
        name: "x_cmd_m",
        required: true,
    },
    ColumnSpec {
        name: "z_cmd_m",
        required: true,
    },
    ColumnSpec {
        name: "phase",
        required: true,
    },
    ColumnSpec {
        name: "y_cmd_m",
        required: false,
    },
    ColumnSpec {
        name: "q1_cmd_rad",
        required: false,
    },
    ColumnSpec {
        name: "q2_cmd_rad",
        required: false,
    },
    ColumnSpec {
        name: "q3_cmd_rad",
        required: false,
    },
    ColumnSpec {
        name: "q1_meas_rad",
        required: false,
    },
    ColumnSpec {
        name: "q2_meas_rad",
        required: false,
    },
    ColumnSpec {
        name: "q3_meas_rad",
        required: false,
    },
];

const FORCE_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec {
        name: "t_s",
        required: true,
    },
    ColumnSpec {
        name: "fx_N",
        required: true,
    },
    ColumnSpec {
        name: "fy_N",
        required: true,
    },
    ColumnSpec {
        name: "fz_N",
        required: true,
    },
    ColumnSpec {
        name: "photo_switch",
        required: true,
    },
    ColumnSpec {
        name: "module_pos_m",
        required: true,
    },
];

const IMU_COLUMNS: &[ColumnSpec] = &[
    ColumnSpec {
        name: "t_s",
        required: true,
    },
    ColumnSpec {
        name: "ax_mps2",
        required: true,
    },
    ColumnSpec {
        name: "ay_mps2",
        required: true,
    },
    ColumnSpec {
        name: "az_mps2",
        required: true,
    },
    ColumnSpec {
        name: "gx_radps",
        required: false,
    },
    ColumnSpec {
        name: "gy_radps",
        required: false,
    },
    ColumnSpec {
        name: "gz_radps",
        required: false,
    },
];

/// The quantity part of a column name: "fz_N" → "fz", "x_cmd_m" → "x_cmd", "phase" → "phase".
fn base_of(name: &str) -> &str {
    match name.rfind('_') {
        Some(i) => &name[..i],
        None => name,
    }
}

/// A parsed numeric CSV: one vector per column of the header, and the file line of each row.
struct Table {
    columns: Vec<String>,
    data: Vec<Vec<f64>>,
    lines: Vec<usize>,
}

impl Table {
    fn col(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .position(|c| c == name)
            .map(|i| self.data[i].as_slice())
    }
}

/// Reads a whole file of a recording under `limit`, as one problem naming the file when it is
/// missing, unreadable or too large.
fn read_text(path: &Path, limit: u64, what: &'static str) -> Result<String, Vec<Problem>> {
    read_capped_to_string(path, limit, what).map_err(|e| {
        let (kind, message) = if e.is_too_large() {
            (ProblemKind::TooLarge, e.reason())
        } else {
            (ProblemKind::Missing, format!("cannot read: {}", e.reason()))
        };
        vec![problem(path, None, kind, message)]
    })
}

fn read_csv(path: &Path, spec: &[ColumnSpec]) -> Result<Table, Vec<Problem>> {
    let text = read_text(path, MAX_SERIES_BYTES, "a recording CSV file")?;
    let mut problems = Vec::new();
    let mut lines = text.split('\n').enumerate().peekable();
    let header = match lines.next() {
        Some((_, h)) if !h.trim().is_empty() => h.trim_end_matches('\r'),
        _ => {
            return Err(vec![problem(
                path,
                Some(1),
                ProblemKind::Truncated,
                "empty file: no header".into(),
            )]);
        }
    };
    let columns: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
    for (i, c) in columns.iter().enumerate() {
        if columns[..i].contains(c) {
            problems.push(problem(
                path,
                Some(1),
                ProblemKind::Schema,
                format!("column `{c}` appears twice"),
            ));
        }
        if spec.iter().any(|s| s.name == c) {
            continue;
        }
        if let Some(s) = spec
            .iter()
            .find(|s| base_of(s.name) == base_of(c) && s.name != base_of(s.name))
        {
            problems.push(problem(
                path,
                Some(1),
                ProblemKind::Units,
                format!(
                    "column `{c}` has the wrong unit: expected `{}` (SI units, the unit is the suffix)",
                    s.name
                ),
            ));
        } else {
            let known: Vec<&str> = spec.iter().map(|s| s.name).collect();
            problems.push(problem(
                path,
                Some(1),
                ProblemKind::ExtraColumn,
                format!(
                    "unexpected column `{c}`; the columns of this file are {}",
                    known.join(", ")
                ),
            ));
        }
    }
    for s in spec.iter().filter(|s| s.required) {
        if !columns.iter().any(|c| c == s.name)
            && !columns
                .iter()
                .any(|c| base_of(c) == base_of(s.name) && s.name != base_of(s.name))
        {
            problems.push(problem(
                path,
                Some(1),
                ProblemKind::MissingColumn,
                format!("missing column `{}`", s.name),
            ));
        }
    }
    if !problems.is_empty() {
        return Err(problems);
    }
    let ncol = columns.len();
    let mut data = vec![Vec::new(); ncol];
    let mut row_lines = Vec::new();
    let ends_with_newline = text.ends_with('\n');
    while let Some((idx, raw)) = lines.next() {
        let lineno = idx + 1;
        let is_last = lines.peek().is_none();
        if is_last && raw.is_empty() {
            break; // the final newline
        }
        if problems.len() >= MAX_PROBLEMS_PER_FILE {
            break;
        }
        let line = raw.trim_end_matches('\r');
        if line.trim().is_empty() {
            problems.push(problem(
                path,
                Some(lineno),
                ProblemKind::Value,
                "empty line inside the data".into(),
            ));
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != ncol {
            let truncated = fields.len() < ncol && is_last && !ends_with_newline;
            problems.push(problem(
                path,
                Some(lineno),
                if truncated || fields.len() < ncol {
                    ProblemKind::Truncated
                } else {
                    ProblemKind::Schema
                },
                format!(
                    "{} fields, expected {ncol}{}",
                    fields.len(),
                    if truncated {
                        " (the file ends mid-line: truncated)"
                    } else {
                        ""
                    }
                ),
            ));
            continue;
        }
        if is_last && !ends_with_newline {
            problems.push(problem(
                path,
                Some(lineno),
                ProblemKind::Truncated,
                "the file ends mid-line (no final newline): truncated".into(),
            ));
        }
        let mut ok = true;
        for (c, f) in fields.iter().enumerate() {
            match f.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => data[c].push(v),
                Ok(v) => {
                    ok = false;
                    problems.push(problem(
                        path,
                        Some(lineno),
                        ProblemKind::NonFinite,
                        format!(
                            "column `{}` is {v} (NaN and Inf are not allowed)",
                            columns[c]
                        ),
                    ));
                }
                Err(_) => {
                    ok = false;
                    problems.push(problem(
                        path,
                        Some(lineno),
                        ProblemKind::Value,
                        format!("column `{}`: `{}` is not a number", columns[c], f.trim()),
                    ));
                }
            }
        }
        if ok {
            row_lines.push(lineno);
        } else {
            // Keep the columns aligned: drop this row's partial values.
            let n = row_lines.len();
            for col in &mut data {
                col.truncate(n);
            }
        }
    }
    if !problems.is_empty() {
        return Err(problems);
    }
    if row_lines.len() < 2 {
        return Err(vec![problem(
            path,
            None,
            ProblemKind::Truncated,
            format!(
                "{} data rows: a recording needs at least 2",
                row_lines.len()
            ),
        )]);
    }
    Ok(Table {
        columns,
        data,
        lines: row_lines,
    })
}

fn check_time(path: &Path, t: &Table, problems: &mut Vec<Problem>) {
    let ts = t.col("t_s").expect("t_s is required");
    for i in 1..ts.len() {
        if ts[i] <= ts[i - 1] {
            problems.push(problem(
                path,
                Some(t.lines[i]),
                ProblemKind::NonMonotonicTime,
                format!(
                    "time goes from {} s (line {}) to {} s: t_s must increase strictly",
                    ts[i - 1],
                    t.lines[i - 1],
                    ts[i]
                ),
            ));
            return;
        }
    }
}

fn check_flags(path: &Path, t: &Table, name: &str, allowed: &[f64], problems: &mut Vec<Problem>) {
    if let Some(col) = t.col(name)
        && let Some(i) = col.iter().position(|v| !allowed.contains(v))
    {
        problems.push(problem(
            path,
            Some(t.lines[i]),
            ProblemKind::Value,
            format!(
                "column `{name}` is {}, allowed values are {allowed:?}",
                col[i]
            ),
        ));
    }
}

fn meta_line(text: &str, key: &str) -> Option<usize> {
    let pat = format!("\"{key}\"");
    text.lines().position(|l| l.contains(&pat)).map(|i| i + 1)
}

/// Reads and validates a recording's `meta.json` (size-capped), listing every problem.
pub fn read_meta(path: &Path) -> Result<Meta, Vec<Problem>> {
    let text = read_text(path, MAX_TEXT_BYTES, "a recording's meta.json")?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        vec![problem(
            path,
            Some(e.line()),
            ProblemKind::Schema,
            format!("not valid JSON: {e}"),
        )]
    })?;
    match value.get("format_version").and_then(|v| v.as_str()) {
        None => {
            return Err(vec![problem(
                path,
                None,
                ProblemKind::FormatVersion,
                "no `format_version` string".into(),
            )]);
        }
        Some(v) => {
            let major = v.split('.').next().unwrap_or("");
            if major != "1" {
                return Err(vec![problem(
                    path,
                    meta_line(&text, "format_version"),
                    ProblemKind::FormatVersion,
                    format!("format_version \"{v}\" is not supported: this importer reads 1.x"),
                )]);
            }
        }
    }
    serde_json::from_str::<Meta>(&text).map_err(|e| {
        vec![problem(
            path,
            Some(e.line()),
            ProblemKind::Schema,
            format!("does not match the recording schema: {e}"),
        )]
    })
}

fn span_problem(a: (&Path, &[f64]), b: (&Path, &[f64]), tol: f64, problems: &mut Vec<Problem>) {
    let (fa, ta) = a;
    let (fb, tb) = b;
    let (a0, a1) = (ta[0], ta[ta.len() - 1]);
    let (b0, b1) = (tb[0], tb[tb.len() - 1]);
    if (a0 - b0).abs() > tol || (a1 - b1).abs() > tol {
        problems.push(problem(
            fb,
            None,
            ProblemKind::LengthMismatch,
            format!(
                "covers t = {b0} … {b1} s ({} rows) but {} covers {a0} … {a1} s ({} rows)",
                tb.len(),
                fa.file_name()
                    .map(|n| n.to_string_lossy())
                    .unwrap_or_default(),
                ta.len()
            ),
        ));
    }
}

/// Reads and validates one trial folder. Every problem found is returned (up to 20 per file).
pub fn read_recording(dir: &Path) -> Result<Recording, Vec<Problem>> {
    let meta_path = dir.join("meta.json");
    let traj_path = dir.join("traj.csv");
    let force_path = dir.join("force.csv");
    let imu_path = dir.join("imu.csv");
    let mut problems = Vec::new();
    let meta = read_meta(&meta_path).map_err(|p| problems.extend(p)).ok();
    let traj = read_csv(&traj_path, TRAJ_COLUMNS)
        .map_err(|p| problems.extend(p))
        .ok();
    let force = read_csv(&force_path, FORCE_COLUMNS)
        .map_err(|p| problems.extend(p))
        .ok();
    let imu = if imu_path.exists() {
        read_csv(&imu_path, IMU_COLUMNS)
            .map_err(|p| problems.extend(p))
            .ok()
    } else {
        None
    };
    let (Some(meta), Some(traj), Some(force)) = (meta, traj, force) else {
        return Err(problems);
    };
    if imu_path.exists() && imu.is_none() {
        return Err(problems);
    }
    check_time(&traj_path, &traj, &mut problems);
    check_time(&force_path, &force, &mut problems);
    if let Some(imu) = &imu {
        check_time(&imu_path, imu, &mut problems);
    }
    check_flags(&traj_path, &traj, "phase", &[0.0, 1.0, 2.0], &mut problems);
    check_flags(
        &force_path,
        &force,
        "photo_switch",
        &[0.0, 1.0],
        &mut problems,
    );
    if !problems.is_empty() {
        return Err(problems);
    }
    let ft = force.col("t_s").expect("required");
    let tt = traj.col("t_s").expect("required");
    let fs = meta.sensor.fs_hz;
    if !(fs.is_finite() && fs > 0.0) {
        problems.push(problem(
            &meta_path,
            None,
            ProblemKind::Value,
            format!("sensor.fs_hz must be finite and > 0, got {fs}"),
        ));
        return Err(problems);
    }
    let mut dts: Vec<f64> = ft.windows(2).map(|w| w[1] - w[0]).collect();
    dts.sort_by(f64::total_cmp);
    let median_dt = dts[dts.len() / 2];
    if ((1.0 / median_dt) - fs).abs() > 0.05 * fs {
        problems.push(problem(
            &force_path,
            None,
            ProblemKind::Units,
            format!(
                "the time column steps by {median_dt} s ({:.1} Hz) but meta.json says sensor.fs_hz = {fs}: is t_s in seconds?",
                1.0 / median_dt
            ),
        ));
    }
    let tol = 2.0 / fs;
    span_problem((&force_path, ft), (&traj_path, tt), tol, &mut problems);
    if let Some(imu) = &imu {
        span_problem(
            (&force_path, ft),
            (&imu_path, imu.col("t_s").expect("required")),
            tol,
            &mut problems,
        );
    }
    if let Some(t_end) = meta.events.t_end
        && ft[ft.len() - 1] < t_end - tol
    {
        problems.push(problem(
            &force_path,
            Some(force.lines[force.lines.len() - 1]),
            ProblemKind::Truncated,
            format!(
                "ends at t = {} s but the recording's events.t_end is {t_end} s: truncated",
                ft[ft.len() - 1]
            ),
        ));
    }
    let duration = meta.trajectory.duration_s;
    if !(duration.is_finite() && duration > 0.0) {
        problems.push(problem(
            &meta_path,
            meta_line_from_file(&meta_path, "duration_s"),
            ProblemKind::Value,
            format!("trajectory.duration_s must be finite and > 0, got {duration}"),
        ));
    } else if ft[ft.len() - 1] < duration - tol {
        problems.push(problem(
            &force_path,
            Some(force.lines[force.lines.len() - 1]),
            ProblemKind::Truncated,
            format!(
                "ends at t = {} s, before the end of the trajectory (T = {duration} s): truncated",
                ft[ft.len() - 1]
            ),
        ));
    }
    let sw = force.col("photo_switch").expect("required");
    if !sw.contains(&1.0) {
        problems.push(problem(
            &force_path,
            None,
            ProblemKind::PhotoSwitchNeverFires,
            "the photo switch never fires (no row with photo_switch = 1): the pad did not detach, so there is no F_d window and no pre-pressure".into(),
        ));
    }
    if !problems.is_empty() {
        return Err(problems);
    }
    let u8col = |t: &Table, n: &str| -> Vec<u8> {
        t.col(n)
            .expect("required")
            .iter()
            .map(|v| *v as u8)
            .collect()
    };
    let rec = Recording {
        traj: TrajTable {
            t_s: tt.to_vec(),
            x_cmd_m: traj.col("x_cmd_m").expect("required").to_vec(),
            z_cmd_m: traj.col("z_cmd_m").expect("required").to_vec(),
            phase: u8col(&traj, "phase"),
        },
        force: ForceTable {
            t_s: ft.to_vec(),
            fx_n: force.col("fx_N").expect("required").to_vec(),
            fy_n: force.col("fy_N").expect("required").to_vec(),
            fz_n: force.col("fz_N").expect("required").to_vec(),
            photo_switch: u8col(&force, "photo_switch"),
            module_pos_m: force.col("module_pos_m").expect("required").to_vec(),
        },
        imu: imu.map(|t| ImuTable {
            t_s: t.col("t_s").expect("required").to_vec(),
            accel_mps2: [
                t.col("ax_mps2").expect("required").to_vec(),
                t.col("ay_mps2").expect("required").to_vec(),
                t.col("az_mps2").expect("required").to_vec(),
            ],
        }),
        meta,
    };
    Ok(rec)
}

fn meta_line_from_file(path: &Path, key: &str) -> Option<usize> {
    read_capped_to_string(path, MAX_TEXT_BYTES, "a recording's meta.json")
        .ok()
        .and_then(|t| meta_line(&t, key))
}

/// Linear interpolation of (t, y) at `x` (t increasing; clamped to the ends).
fn lerp_at(t: &[f64], y: &[f64], x: f64, hint: &mut usize) -> f64 {
    if x <= t[0] {
        return y[0];
    }
    let n = t.len();
    if x >= t[n - 1] {
        return y[n - 1];
    }
    let mut i = (*hint).min(n - 2);
    if t[i] > x {
        i = t.partition_point(|v| *v <= x).saturating_sub(1);
    }
    while i + 1 < n - 1 && t[i + 1] <= x {
        i += 1;
    }
    *hint = i;
    let f = (x - t[i]) / (t[i + 1] - t[i]);
    y[i] + f * (y[i + 1] - y[i])
}

/// Why [`curve_of`] cannot rebuild the commanded curve from a recording's `meta.json`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CurveError {
    /// A baseline or vertical lift without `trajectory.params.lift_height_m`.
    #[error("trajectory.params needs `lift_height_m` for this type")]
    MissingLiftHeight,
    /// The segment end times do not increase strictly from above 0.
    #[error("trajectory.segment_end_times_s [{t1}, {t2}, {t3}] must increase strictly from > 0")]
    SegmentTimesNotIncreasing {
        /// End of detachment, s.
        t1: f64,
        /// End of swing, s.
        t2: f64,
        /// End of adhesion, s.
        t3: f64,
    },
    /// The last segment end time is not the trajectory's duration.
    #[error(
        "trajectory.segment_end_times_s ends at {t3} s but trajectory.duration_s is {duration_s} s"
    )]
    SegmentTimesEnd {
        /// The last segment end time, s.
        t3: f64,
        /// `trajectory.duration_s`, s.
        duration_s: f64,
    },
    /// A Bezier trajectory without control points.
    #[error("a Bezier trajectory needs control_points_m")]
    MissingControlPoints,
    /// A Bezier trajectory with another number of control points than 16.
    #[error("control_points_m has {got} points, expected 16")]
    ControlPointCount {
        /// The number given.
        got: usize,
    },
    /// A trajectory type that needs segment end times has none.
    #[error("{what} needs segment_end_times_s")]
    MissingSegmentTimes {
        /// "a Bezier trajectory" or "a vertical lift".
        what: &'static str,
    },
    /// The trajectory core refused the curve (a baseline's or Bezier's own checks).
    #[error(transparent)]
    Core(#[from] ftfof_core::CoreError),
}

/// Why [`derive()`] cannot turn a validated recording into a data-set trial.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeriveError {
    /// The model grid is shorter than 3 samples.
    #[error("the model grid needs at least 3 samples, got {n_steps}")]
    GridTooShort {
        /// The grid asked for.
        n_steps: usize,
    },
    /// The force table's columns have different lengths, or fewer than 2 rows.
    #[error("force table: {n} time samples and columns of other lengths (or fewer than 2 rows)")]
    ForceTableShape {
        /// Time samples of the table.
        n: usize,
    },
    /// The trajectory table's columns have different lengths, or fewer than 2 rows.
    #[error(
        "trajectory table: {n} time samples and columns of other lengths (or fewer than 2 rows)"
    )]
    TrajectoryTableShape {
        /// Time samples of the table.
        n: usize,
    },
    /// The IMU table's columns have different lengths.
    #[error("imu table: columns of different lengths")]
    ImuTableShape,
    /// Time or force values are not finite, or time does not increase.
    #[error("time or force values are not finite, or time does not increase")]
    TimeOrForce,
    /// The photo switch never fires.
    #[error("the photo switch never fires")]
    PhotoSwitchNeverFires,
    /// No `events.t_plate_ready` and the module never settles.
    #[error("cannot find when the plate was ready (no events.t_plate_ready, module never settles)")]
    PlateReadyUnknown,
    /// The recording ends before the plate was ready.
    #[error(
        "no force sample after the plate was ready (t_plate_ready = {t_ready} s, t_end = {t_end} s)"
    )]
    NoForceAfterPlateReady {
        /// When the plate was ready, s.
        t_ready: f64,
        /// The last force sample, s.
        t_end: f64,
    },
    /// The commanded curve cannot be rebuilt from `meta.json`.
    #[error(transparent)]
    Curve(#[from] CurveError),
    /// The trajectory is not finite on the model grid.
    #[error("the trajectory is not finite on the model grid")]
    TrajectoryNotFinite,
    /// The derived body acceleration is not finite.
    #[error(
        "derived body acceleration on the model grid is not finite at step {step} (t = {t} s): the values of imu.csv are too large"
    )]
    BodyNotFinite {
        /// Grid step.
        step: usize,
        /// Its instant, s.
        t: f64,
    },
    /// A derived force series is not finite.
    #[error(
        "derived {what} on the model grid is not finite at step {step} (t = {t} s): the values of force.csv are too large"
    )]
    ForceNotFinite {
        /// "F_d" or "F_p".
        what: &'static str,
        /// Grid step.
        step: usize,
        /// Its instant, s.
        t: f64,
    },
    /// A derived scalar feature is not finite.
    #[error("derived feature {name} is {value}: the values of {file} are too large")]
    FeatureNotFinite {
        /// The feature, e.g. `max_fd_n`.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The file it comes from.
        file: &'static str,
    },
    /// f_s7 could not be computed (the trajectory core's error).
    #[error(transparent)]
    Core(#[from] ftfof_core::CoreError),
}

/// The commanded curve of a recording, when its metadata defines one analytically.
pub fn curve_of(meta: &Meta) -> Result<Option<Box<dyn FootCurve + Send + Sync>>, CurveError> {
    let tr = &meta.trajectory;
    let start = Point3::xz(tr.start_point_m[0], tr.start_point_m[1]);
    let landing = Point3::xz(tr.landing_point_m[0], tr.landing_point_m[1]);
    let lift = || {
        tr.params
            .get("lift_height_m")
            .copied()
            .ok_or(CurveError::MissingLiftHeight)
    };
    let baseline = |kind| -> Result<Option<Box<dyn FootCurve + Send + Sync>>, CurveError> {
        Ok(Some(Box::new(Baseline::new(
            kind,
            start,
            landing,
            lift()?,
            tr.duration_s,
        )?)))
    };
    if let Some([t1, t2, t3]) = tr.segment_end_times_s {
        if !(t1 > 0.0 && t2 > t1 && t3 > t2 && t1.is_finite() && t3.is_finite()) {
            return Err(CurveError::SegmentTimesNotIncreasing { t1, t2, t3 });
        }
        if (t3 - tr.duration_s).abs() > 1e-9 * tr.duration_s.max(1.0) {
            return Err(CurveError::SegmentTimesEnd {
                t3,
                duration_s: tr.duration_s,
            });
        }
    }
    match tr.kind {
        TrajectoryType::FtfofBezier5x3 | TrajectoryType::RandomBezier => {
            let cps = tr
                .control_points_m
                .as_ref()
                .ok_or(CurveError::MissingControlPoints)?;
            if cps.len() != 16 {
                return Err(CurveError::ControlPointCount { got: cps.len() });
            }
            let [t1, t2, t3] = tr
                .segment_end_times_s
                .ok_or(CurveError::MissingSegmentTimes {
                    what: "a Bezier trajectory",
                })?;
            let d = SegmentDurations {
                detachment_s: t1,
                swing_s: t2 - t1,
                adhesion_s: t3 - t2,
            };
            let cp = ControlPoints(std::array::from_fn(|i| Point3::xz(cps[i][0], cps[i][1])));
            Ok(Some(Box::new(BezierTrajectory::new(cp, d)?)))
        }
        TrajectoryType::Cycloid => baseline(BaselineKind::Cycloid),
        TrajectoryType::Polynomial => baseline(BaselineKind::Polynomial),
        TrajectoryType::LowImpactCycloid => baseline(BaselineKind::LowImpactCycloid),
        TrajectoryType::MitBezier => baseline(BaselineKind::MitCheetah),
        TrajectoryType::VerticalLift => {
            let end_times = tr
                .segment_end_times_s
                .ok_or(CurveError::MissingSegmentTimes {
                    what: "a vertical lift",
                })?;
            let height_m = lift()?;
            // Recordings written before the documented curve (issue 14 §6) have no apex: their
            // swing was flat at the lift height, which is the apex = lift case.
            let apex_m = tr.params.get("apex_height_m").copied().unwrap_or(height_m);
            Ok(Some(Box::new(VerticalLift {
                start,
                landing,
                height_m,
                apex_m,
                end_times,
            })))
        }
        TrajectoryType::Custom => Ok(None),
    }
}

/// Derives the model series and scalar features of one validated recording on `n_steps`
/// uniform instants over [0, T]. `jitter_sigma` is f_s7's threshold m.
pub fn derive(
    rec: &Recording,
    n_steps: usize,
    jitter_sigma: f64,
) -> Result<DatasetTrial, DeriveError> {
    if n_steps < 3 {
        return Err(DeriveError::GridTooShort { n_steps });
    }
    let meta = &rec.meta;
    let f = &rec.force;
    let n = f.t_s.len();
    if n < 2
        || [
            f.fx_n.len(),
            f.fy_n.len(),
            f.fz_n.len(),
            f.module_pos_m.len(),
        ]
        .iter()
        .any(|l| *l != n)
        || f.photo_switch.len() != n
    {
        return Err(DeriveError::ForceTableShape { n });
    }
    let nt = rec.traj.t_s.len();
    if nt < 2 || rec.traj.x_cmd_m.len() != nt || rec.traj.z_cmd_m.len() != nt {
        return Err(DeriveError::TrajectoryTableShape { n: nt });
    }
    if let Some(imu) = &rec.imu
        && imu.accel_mps2.iter().any(|c| c.len() != imu.t_s.len())
    {
        return Err(DeriveError::ImuTableShape);
    }
    let all_finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !(all_finite(&f.t_s) && all_finite(&f.fz_n) && all_finite(&rec.traj.t_s))
        || f.t_s.windows(2).any(|w| w[1] <= w[0])
        || rec.traj.t_s.windows(2).any(|w| w[1] <= w[0])
    {
        return Err(DeriveError::TimeOrForce);
    }
    let tare = meta.sensor.tare_n[2];
    let fzc: Vec<f64> = f.fz_n.iter().map(|v| v - tare).collect();
    let i_sw = f
        .photo_switch
        .iter()
        .position(|v| *v == 1)
        .ok_or(DeriveError::PhotoSwitchNeverFires)?;
    let t_switch = f.t_s[i_sw];
    let t_ready = match meta.events.t_plate_ready {
        Some(t) => t,
        None => {
            let last = f.module_pos_m[f.module_pos_m.len() - 1];
            let i = f
                .module_pos_m
                .iter()
                .enumerate()
                .position(|(i, p)| i >= i_sw && (p - last).abs() <= 1e-4)
                .ok_or(DeriveError::PlateReadyUnknown)?;
            f.t_s[i]
        }
    };
    let t_end = f.t_s[f.t_s.len() - 1];
    let duration = meta.trajectory.duration_s;
    let fd_end = t_switch + FD_WINDOW_AFTER_SWITCH_S;

    // Scalars from the full-rate data.
    let mut max_fd = f64::NEG_INFINITY;
    let mut sum_fd = 0.0;
    let mut n_fd = 0usize;
    let mut max_fp = f64::NEG_INFINITY;
    for (i, &t) in f.t_s.iter().enumerate() {
        if t <= fd_end {
            max_fd = max_fd.max(fzc[i]);
        }
        if t <= t_switch {
            sum_fd += fzc[i];
            n_fd += 1;
        }
        if t >= t_ready {
            max_fp = max_fp.max(-fzc[i]);
        }
    }
    if !max_fp.is_finite() {
        return Err(DeriveError::NoForceAfterPlateReady { t_ready, t_end });
    }

    // The grid and the trajectory on it.
    // The same instants as `FootCurve::sample`: t_k = k·(T/(n − 1)), the last exactly T, the
    // joins exactly the phase end times.
    let curve = curve_of(meta)?;
    let ends = curve.as_ref().and_then(|c| c.phase_end_times());
    let grid: Vec<f64> = (0..n_steps)
        .map(|k| ftfof_core::curve::grid_instant(k, n_steps, duration, ends.as_ref()))
        .collect();
    let (position, velocity): (Vec<[f64; 2]>, Vec<[f64; 2]>) = match &curve {
        Some(c) => grid
            .iter()
            .map(|&t| {
                let s = c.state(t);
                ([s.position.x, s.position.z], [s.velocity.x, s.velocity.z])
            })
            .unzip(),
        None => {
            // Custom trajectory: positions from traj.csv, velocities by central differences on
            // the grid (documented fallback; analytic derivatives are preferred).
            let mut h = 0;
            let pos: Vec<[f64; 2]> = grid
                .iter()
                .map(|&t| {
                    let x = lerp_at(&rec.traj.t_s, &rec.traj.x_cmd_m, t, &mut h);
                    let mut h2 = 0;
                    let z = lerp_at(&rec.traj.t_s, &rec.traj.z_cmd_m, t, &mut h2);
                    [x, z]
                })
                .collect();
            let dtg = duration / (n_steps - 1) as f64;
            let vel = (0..n_steps)
                .map(|k| {
                    let (a, b) = (k.saturating_sub(1), (k + 1).min(n_steps - 1));
                    let span = (b - a) as f64 * dtg;
                    [
                        (pos[b][0] - pos[a][0]) / span,
                        (pos[b][1] - pos[a][1]) / span,
                    ]
                })
                .collect();
            (pos, vel)
        }
    };
    if !position
        .iter()
        .chain(&velocity)
        .all(|p| p[0].is_finite() && p[1].is_finite())
    {
        return Err(DeriveError::TrajectoryNotFinite);
    }
    let mut h = 0;
    let mut fd = Vec::with_capacity(n_steps);
    let mut fp = Vec::with_capacity(n_steps);
    for &t in &grid {
        let v = lerp_at(&f.t_s, &fzc, t, &mut h);
        fd.push(if t <= fd_end { v } else { 0.0 });
        fp.push(if t >= t_ready { -v } else { 0.0 });
    }
    let fs7 = ftfof_core::objectives::jitter(&fd, jitter_sigma)?;
    let accel_max_until = |t_until: f64| {
        rec.imu.as_ref().map(|imu| {
            (0..imu.t_s.len())
                .filter(|&i| imu.t_s[i] <= t_until)
                .map(|i| {
                    let [ax, ay, az] = &imu.accel_mps2;
                    (ax[i] * ax[i] + ay[i] * ay[i] + az[i] * az[i]).sqrt()
                })
                .fold(0.0, f64::max)
        })
    };
    let max_abs_accel = accel_max_until(f64::INFINITY);
    let max_abs_accel_detachment = accel_max_until(fd_end);
    let fb = rec.imu.as_ref().map(|imu| body_envelope(imu, &grid));
    if let Some(fb) = &fb
        && let Some(k) = fb.iter().position(|v| !v.is_finite())
    {
        return Err(DeriveError::BodyNotFinite {
            step: k,
            t: grid[k],
        });
    }
    let flags = match meta.simulator.as_ref() {
        Some(s) => s.flags,
        // A real recording: what can be told from the files. (No complete detachment means no
        // photo switch, which the validation already reports.)
        None => {
            let [vxl, vzl] = meta.robot.v_pl_mps;
            crate::sim::TrialFlags {
                velocity_limit_exceeded: velocity
                    .iter()
                    .any(|v| v[0].abs() > vxl * (1.0 + 1e-9) || v[1].abs() > vzl * (1.0 + 1e-9)),
                ..Default::default()
            }
        }
    };
    // Finite inputs can still give non-finite derived values (a squared acceleration near
    // f64::MAX overflows): refuse the trial here, naming the quantity, rather than write a NaN
    // or infinity into derived/ and the training set.
    if let Some(k) = fd.iter().chain(&fp).position(|v| !v.is_finite()) {
        let (what, k) = if k < fd.len() {
            ("F_d", k)
        } else {
            ("F_p", k - fd.len())
        };
        return Err(DeriveError::ForceNotFinite {
            what,
            step: k,
            t: grid[k],
        });
    }
    let mean_fd = if n_fd > 0 { sum_fd / n_fd as f64 } else { 0.0 };
    // The measured f_b2, on the same envelope and window as the objective.
    let max_abs_accel_landing = fb.as_ref().zip(ends).and_then(|(fb, e)| {
        ftfof_core::objectives::landing_body_acceleration(fb, &grid, e[1]).ok()
    });
    for (name, file, v) in [
        ("max_fd_n", "force.csv", Some(max_fd)),
        ("mean_fd_n", "force.csv", Some(mean_fd)),
        ("fd_jitter_fs7", "force.csv", Some(fs7)),
        ("max_abs_accel_mps2", "imu.csv", max_abs_accel),
        (
            "max_abs_accel_detachment_mps2",
            "imu.csv",
            max_abs_accel_detachment,
        ),
    ] {
        if let Some(v) = v.filter(|v| !v.is_finite()) {
            return Err(DeriveError::FeatureNotFinite {
                name,
                value: v,
                file,
            });
        }
    }
    Ok(DatasetTrial {
        id: meta.recording_id.clone(),
        source: meta.source,
        trajectory_type: meta.trajectory.kind,
        control_points_m: meta.trajectory.control_points_m.clone(),
        decision_m: meta.trajectory.decision_m.clone(),
        t_s: grid,
        position_m: position,
        velocity_mps: velocity,
        fd_n: fd,
        fp_n: fp,
        fb_mps2: fb,
        features: ScalarFeatures {
            max_fd_n: max_fd,
            mean_fd_n: mean_fd,
            max_fp_n: max_fp,
            fd_jitter_fs7: fs7,
            max_abs_accel_mps2: max_abs_accel,
            max_abs_accel_detachment_mps2: max_abs_accel_detachment,
            max_abs_accel_landing_mps2: max_abs_accel_landing,
            t_switch_s: t_switch,
            t_plate_ready_s: t_ready,
            min_film_bend_radius_m: meta
                .simulator
                .as_ref()
                .and_then(|s| s.diagnostics.min_film_bend_radius_m),
        },
        flags,
    })
}

/// The body-acceleration target of the `fb` model on the model grid: per grid instant t_k, the
/// largest IMU magnitude |a| = √(ax² + ay² + az²) (m/s²) among the IMU samples nearer to t_k
/// than to any other grid instant (the bin between the midpoints to its neighbours; the first
/// bin reaches back to the recording's start and the last forward to its end, so it covers the
/// dwell after T3).
///
/// An envelope rather than a resampling: the landing impact lasts a few ms, shorter than the
/// model grid's step (10 ms for the built-ins), and interpolation at the grid instants would miss
/// it. With it, the series' maximum is exactly the trial's max |a| (the whole-trial body jitter
/// of `ftfof compare`). A bin with no IMU sample (an IMU slower than the grid) takes |a|
/// interpolated linearly at t_k.
pub fn body_envelope(imu: &ImuTable, grid: &[f64]) -> Vec<f64> {
    let [ax, ay, az] = &imu.accel_mps2;
    // Columns of unequal length (refused by `derive`) are cut to the shortest, never indexed
    // past their end.
    let len = imu.t_s.len().min(ax.len()).min(ay.len()).min(az.len());
    let t_s = &imu.t_s[..len];
    let mag: Vec<f64> = (0..len)
        .map(|i| (ax[i] * ax[i] + ay[i] * ay[i] + az[i] * az[i]).sqrt())
        .collect();
    let n = grid.len();
    if n == 0 {
        return Vec::new();
    }
    let mut out = vec![f64::NEG_INFINITY; n];
    let mut k = 0;
    for (&t, &m) in t_s.iter().zip(&mag) {
        // Advance to the bin of t: the bins' right edges are the midpoints between grid instants.
        while k + 1 < n && t >= 0.5 * (grid[k] + grid[k + 1]) {
            k += 1;
        }
        out[k] = out[k].max(m);
    }
    let mut h = 0;
    for (o, &t) in out.iter_mut().zip(grid) {
        if *o == f64::NEG_INFINITY {
            *o = if t_s.is_empty() {
                0.0
            } else {
                lerp_at(t_s, &mag, t, &mut h)
            };
        }
    }
    out
}

/// How the importer treats flagged trials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FlagPolicy {
    /// Exclude trials whose flags invalidate the measurement
    /// ([`crate::sim::TrialFlags::invalidates_measurement`]) from the data set, and list them.
    #[default]
    ExcludeInvalid,
    /// Keep every valid recording, flagged or not.
    KeepAll,
}

/// Options of [`import_dataset`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImportOptions {
    /// Skip bad trials (and list them) instead of refusing the data set.
    pub skip_bad: bool,
    /// Number of uniform samples over [0, T] of the model grid (the profile's `samples`).
    pub n_steps: usize,
    /// f_s7 threshold m (the profile's `jitter_threshold_sigma`).
    pub jitter_sigma: f64,
    /// Flagged trials.
    pub flag_policy: FlagPolicy,
}

impl ImportOptions {
    /// The options that import recordings onto `profile`'s model grid (its `samples` and
    /// f_s7 threshold `jitter_threshold_sigma`).
    pub fn for_profile(
        profile: &ftfof_profile::Profile,
        skip_bad: bool,
        flag_policy: FlagPolicy,
    ) -> Self {
        ImportOptions {
            skip_bad,
            n_steps: profile.samples,
            jitter_sigma: profile.jitter_threshold_sigma,
            flag_policy,
        }
    }
}

/// The id prefix of a baseline trial (`baseline-polynomial`, `baseline-paper-optimum`, …): the
/// runs `ftfof acquire --baselines` adds for the comparison, never part of a training set.
pub const BASELINE_TRIAL_PREFIX: &str = "baseline-";

/// Whether trial `id` is a baseline run ([`BASELINE_TRIAL_PREFIX`]).
pub fn is_baseline_trial(id: &str) -> bool {
    id.starts_with(BASELINE_TRIAL_PREFIX)
}

/// A trial that was not imported, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SkippedTrial {
    /// Folder.
    pub dir: PathBuf,
    /// Every problem found.
    pub problems: Vec<Problem>,
}

/// What [`import_dataset`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportReport {
    /// The imported trials.
    pub dataset: Dataset,
    /// Bad trials skipped (only with `skip_bad`).
    pub skipped: Vec<SkippedTrial>,
    /// Valid recordings left out by the flag policy: (id, flag names).
    pub excluded_flagged: Vec<(String, Vec<&'static str>)>,
    /// Data-set-level notes (no manifest, …).
    pub warnings: Vec<String>,
}

/// Why a data set was not imported.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImportError {
    /// The folder cannot be read or holds no trial.
    #[error("{0}")]
    Folder(String),
    /// The manifest is unreadable. (A file that fails its hash is a problem of its trial:
    /// [`ImportError::Refused`], or skipped with `skip_bad`.)
    #[error("the data set's manifest does not match its files:\n{}", list(.0))]
    Manifest(Vec<Problem>),
    /// Some trials are bad and `skip_bad` was not given.
    #[error(
        "{} trial(s) have problems, the first at {}; the data set is refused (skip bad trials to import the others):\n{}",
        .0.len(),
        first_place(.0),
        list(&.0.iter().flat_map(|s| s.problems.iter().cloned()).collect::<Vec<_>>())
    )]
    Refused(Vec<SkippedTrial>),
    /// No trial is left to make a data set.
    #[error(
        "no usable trial: {} skipped as bad, {} excluded by flags",
        skipped.len(),
        excluded_flagged.len()
    )]
    Empty {
        /// Trials skipped as bad.
        skipped: Vec<SkippedTrial>,
        /// Trials excluded by flags.
        excluded_flagged: Vec<(String, Vec<&'static str>)>,
    },
}

/// `file:line` (or `file`) of the first problem of the first bad trial.
fn first_place(bad: &[SkippedTrial]) -> String {
    match bad.first().and_then(|s| s.problems.first()) {
        Some(p) => match p.line {
            Some(l) => format!("{}:{l}", p.file.display()),
            None => p.file.display().to_string(),
        },
        None => "?".into(),
    }
}

fn list(ps: &[Problem]) -> String {
    ps.iter().map(|p| format!("  {p}\n")).collect()
}

/// Lists the trial folders of a data set: from `manifest.json` when present (checking every
/// content hash: a file that fails its hash, or cannot be read, is a problem of its trial),
/// otherwise every sub-folder holding a `meta.json`, in name order.
type TrialDirs = Vec<(PathBuf, Vec<Problem>)>;

fn trial_dirs(dir: &Path, warnings: &mut Vec<String>) -> Result<TrialDirs, ImportError> {
    let mpath = dir.join("manifest.json");
    if mpath.exists() {
        let text = read_capped_to_string(&mpath, MAX_TEXT_BYTES, "a data-set manifest")
            .map_err(|e| ImportError::Folder(e.to_string()))?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| {
            ImportError::Manifest(vec![problem(
                &mpath,
                Some(e.line()),
                ProblemKind::Schema,
                format!("not a valid manifest: {e}"),
            )])
        })?;
        let mut dirs = Vec::new();
        for e in &m.trials {
            let tdir = dir.join(&e.dir);
            let mut problems = Vec::new();
            for (name, hash) in &e.files {
                let p = tdir.join(name);
                // Every file a manifest lists is a recording file; the series limit covers the
                // largest of them (force.csv).
                match read_capped(&p, MAX_SERIES_BYTES, "a file of a recording") {
                    Ok(bytes) => {
                        let h = content_hash(&bytes);
                        if &h != hash {
                            problems.push(problem(
                                &p,
                                None,
                                ProblemKind::HashMismatch,
                                format!("content hash {h} differs from the manifest's {hash}: the file changed after it was written"),
                            ));
                        }
                    }
                    Err(err) if err.is_too_large() => {
                        problems.push(problem(&p, None, ProblemKind::TooLarge, err.reason()))
                    }
                    Err(err) => problems.push(problem(
                        &p,
                        None,
                        ProblemKind::Missing,
                        format!(
                            "listed in the manifest but cannot be read: {}",
                            err.reason()
                        ),
                    )),
                }
            }
            dirs.push((tdir, problems));
        }
        return Ok(dirs);
    }
    warnings.push(format!(
        "{} has no manifest.json: importing every sub-folder with a meta.json, without hash checks",
        dir.display()
    ));
    let rd = std::fs::read_dir(dir)
        .map_err(|e| ImportError::Folder(format!("{}: {e}", dir.display())))?;
    let mut dirs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir() && p.join("meta.json").exists())
        .collect();
    dirs.sort();
    Ok(dirs.into_iter().map(|d| (d, Vec::new())).collect())
}

/// Imports a data set folder (or a single trial folder).
pub fn import_dataset(dir: &Path, opts: &ImportOptions) -> Result<ImportReport, ImportError> {
    if !dir.is_dir() {
        return Err(ImportError::Folder(format!(
            "{} is not a folder",
            dir.display()
        )));
    }
    let mut warnings = Vec::new();
    let dirs = if dir.join("meta.json").exists() && !dir.join("manifest.json").exists() {
        vec![(dir.to_path_buf(), Vec::new())]
    } else {
        trial_dirs(dir, &mut warnings)?
    };
    if dirs.is_empty() {
        return Err(ImportError::Folder(format!(
            "{} holds no trial (no manifest.json and no sub-folder with a meta.json)",
            dir.display()
        )));
    }
    let mut bad = Vec::new();
    let mut trials = Vec::new();
    let mut excluded = Vec::new();
    for (d, file_problems) in &dirs {
        let recording = read_recording(d);
        if !file_problems.is_empty() {
            // A file that fails its hash: the trial is bad; its parse problems (with their
            // lines) come first, as they say what is wrong with the file.
            let mut problems = recording.err().unwrap_or_default();
            problems.extend(file_problems.iter().cloned());
            bad.push(SkippedTrial {
                dir: d.clone(),
                problems,
            });
            continue;
        }
        match recording {
            // A well-formed recording of a pad that never detached is a failed trial, not a bad
            // file: under the default policy it is excluded and listed like a flagged one.
            Err(problems)
                if opts.flag_policy == FlagPolicy::ExcludeInvalid
                    && problems
                        .iter()
                        .all(|p| p.kind == ProblemKind::PhotoSwitchNeverFires) =>
            {
                let meta = read_meta(&d.join("meta.json")).ok();
                let mut names = meta
                    .as_ref()
                    .and_then(|m| m.simulator.as_ref())
                    .map(|s| s.flags.names())
                    .unwrap_or_default();
                // The simulator may already say why (and say it once).
                if !names.contains(&"no_complete_detachment")
                    && !names.contains(&"photo_switch_not_fired")
                {
                    names.push("photo_switch_not_fired");
                }
                let id = meta.map(|m| m.recording_id).unwrap_or_else(|| {
                    d.file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default()
                });
                excluded.push((id, names));
            }
            Err(problems) => bad.push(SkippedTrial {
                dir: d.clone(),
                problems,
            }),
            Ok(rec) => match derive(&rec, opts.n_steps, opts.jitter_sigma) {
                Err(m) => bad.push(SkippedTrial {
                    dir: d.clone(),
                    problems: vec![problem(
                        &d.join("meta.json"),
                        None,
                        ProblemKind::Value,
                        m.to_string(),
                    )],
                }),
                Ok(t) => {
                    if opts.flag_policy == FlagPolicy::ExcludeInvalid
                        && t.flags.invalidates_measurement()
                    {
                        excluded.push((t.id.clone(), t.flags.names()));
                    } else {
                        trials.push(t);
                    }
                }
            },
        }
    }
    if !bad.is_empty() && !opts.skip_bad {
        return Err(ImportError::Refused(bad));
    }
    if trials.is_empty() {
        return Err(ImportError::Empty {
            skipped: bad,
            excluded_flagged: excluded,
        });
    }
    Ok(ImportReport {
        dataset: Dataset {
            n_steps: opts.n_steps,
            trials,
        },
        skipped: bad,
        excluded_flagged: excluded,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_body_envelope_keeps_short_peaks_the_grid_would_miss() {
        // 1 kHz IMU over 0..=45 ms, grid at 0, 10, 20, 30, 40 ms: bins [0, 5), [5, 15), …,
        // [35 ms, end].
        let t: Vec<f64> = (0..=45).map(|i| i as f64 * 1e-3).collect();
        let mut az = vec![1.0; t.len()];
        az[13] = -50.0; // a 1 ms spike at 13 ms, in the bin of 10 ms
        az[44] = 9.0; // in the dwell after the last grid instant: the last bin
        let mut ax = vec![0.0; t.len()];
        ax[22] = 3.0; // |(3, 0, 1)| = √10 at 22 ms, in the bin of 20 ms
        let imu = ImuTable {
            t_s: t,
            accel_mps2: [ax, vec![0.0; 46], az],
        };
        let grid = [0.0, 0.01, 0.02, 0.03, 0.04];
        let env = body_envelope(&imu, &grid);
        assert_eq!(env, vec![1.0, 50.0, 10f64.sqrt(), 1.0, 9.0]);
        // An IMU slower than the grid: empty bins interpolate |a| at their instant.
        let slow = ImuTable {
            t_s: vec![0.0, 0.04],
            accel_mps2: [vec![0.0; 2], vec![0.0; 2], vec![2.0, 6.0]],
        };
        assert!(body_envelope(&slow, &[]).is_empty());
        let ragged = ImuTable {
            t_s: vec![0.0, 0.02, 0.04],
            accel_mps2: [vec![0.0; 3], vec![0.0; 3], vec![2.0]],
        };
        assert_eq!(body_envelope(&ragged, &grid), vec![2.0; 5]);
        let env = body_envelope(&slow, &grid);
        for (e, want) in env.iter().zip([2.0, 3.0, 4.0, 5.0, 6.0]) {
            assert!((e - want).abs() < 1e-12, "{env:?}");
        }
    }
}
