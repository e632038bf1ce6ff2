//! `report.html`: one self-contained page (inline SVG and CSS, no script, no network) that
//! assembles a run folder — see [`build_report`] and the crate README for the sections.

use crate::ReportError;
use crate::chart::{
    Axis, BarChart, BarGroup, Chart, Mark, PALETTE, Series, fmt_sig, html_table, line_chart,
    scatter_chart,
};
use crate::star::star_coordinates_svg;
use crate::svg::esc;
use ftfof_core::{BezierTrajectory, FootCurve};
use ftfof_model::folder::{
    BODY_STEM, DETACHMENT_STEM, PREPRESSURE_STEM, dataset_hash, loss_csv_file_name, model_file_name,
};
use ftfof_model::gru::GruWorkspace;
use ftfof_model::surrogate::{Surrogate, series_metrics};
use ftfof_model::train::split_indices;
use ftfof_moo::Matrix;
use ftfof_platform::{
    Dataset, FlagPolicy, ImportOptions, Meta, Target, import::curve_of, import_dataset,
};
use ftfof_profile::{Profile, ProfileOrigin, TrajectoryFile};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The sections of the page, in order: (HTML id, heading).
pub const SECTIONS: [(&str, &str); 15] = [
    ("summary", "Run summary"),
    ("paths", "Foot paths in the x–z plane"),
    ("velocity", "Velocity profiles"),
    ("forces", "Predicted vs measured forces"),
    ("dilate-mse", "DILATE vs MSE"),
    ("loss", "Training loss curves"),
    ("pareto", "Pareto front in star coordinates"),
    ("rhs", "Redundancy hierarchical strategy"),
    ("compare", "Comparison with the baselines"),
    ("history", "Optimisation history"),
    ("uncertainty", "Uncertainty at the pick"),
    ("refine", "Closed-loop refinement"),
    ("export", "Controller export"),
    ("config", "Configuration"),
    ("data", "Raw data"),
];

/// Samples of the analytic optimum and of the re-sampled baseline runs in the path and velocity
/// figures.
const CURVE_SAMPLES: usize = 400;
/// How many validation trajectories the force figures show.
const FORCE_TRAJECTORIES: usize = 3;
/// Colour of the optimum in every figure.
const OPTIMUM: &str = "#d62728";

const STYLE: &str = "body{font-family:sans-serif;margin:0 auto;max-width:1240px;padding:16px 24px;color:#222;line-height:1.45}
h1{font-size:26px;margin-bottom:4px}h2{font-size:20px;border-bottom:1px solid #ccc;padding-bottom:4px;margin-top:40px}
h3{font-size:15px;margin:18px 0 6px}nav ol{columns:3;font-size:14px}
.figs{display:flex;flex-wrap:wrap;gap:14px;align-items:flex-start}figure{margin:0}
figcaption{font-size:12px;color:#555;max-width:600px}svg{max-width:100%;height:auto;border:1px solid #eee}
table{border-collapse:collapse;font-size:13px;margin:8px 0}th,td{border:1px solid #ccc;padding:3px 8px;vertical-align:top}
th{background:#f2f2f2;text-align:left}td.num{text-align:right;font-variant-numeric:tabular-nums}
pre{background:#f7f7f7;border:1px solid #ddd;padding:8px;overflow:auto;max-height:520px;font-size:12px}
.na{color:#7a4f00;background:#fff6e0;border-left:4px solid #e0a000;padding:4px 8px}
.lead{color:#444;font-size:14px}
.failed{color:#8a1010;background:#fdecec;border-left:4px solid #c02020;padding:6px 10px}";

/// The manifest's stages that failed or were interrupted: (name, status, message).
fn unfinished_stages(manifest: &Value) -> Vec<(String, String, String)> {
    manifest
        .get("stages")
        .and_then(Value::as_array)
        .map(|stages| {
            stages
                .iter()
                .filter_map(|st| {
                    let status = st.get("status")?.as_str()?;
                    (status == "failed" || status == "running").then(|| {
                        let text = |k: &str| {
                            st.get(k)
                                .and_then(Value::as_str)
                                .unwrap_or_default()
                                .to_string()
                        };
                        (text("name"), status.to_string(), text("message"))
                    })
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The banner at the top of the page for each stage that failed or was interrupted.
fn failure_banner(run: &Run<'_>) -> String {
    let mut s = String::new();
    for (name, status, message) in unfinished_stages(&run.manifest) {
        let what = if status == "failed" {
            format!("Stage `{name}` failed")
        } else {
            format!("Stage `{name}` was interrupted (rerun `ftfof run` to continue it)")
        };
        let why = if message.is_empty() {
            String::new()
        } else {
            format!(": {}", relative_msg(run.dir, &message))
        };
        let _ = writeln!(
            s,
            "<p class=\"failed\"><strong>{}</strong>{}. The sections of the stages after it are \
             missing or stale.</p>",
            esc(&what),
            esc(&why)
        );
    }
    s
}

/// The banner at the top of the page when the pick gave no valid measurement on the platform
/// (`pick_warning` of compare/table.json: it did not detach, the photo switch never fired, or
/// the foot was low when the plate arrived); without it the page would lead with a pick that
/// cannot be used.
fn pick_banner(run: &Run<'_>) -> String {
    let Ok(t) = &run.compare else {
        return String::new();
    };
    let Some(w) = t.get("pick_warning").filter(|w| !w.is_null()) else {
        return String::new();
    };
    let causes: Vec<&str> = w["causes"]
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    format!(
        "<p class=\"failed\" id=\"pick-warning\"><strong>The pick does not give a valid measurement on the platform ({}).</strong> {}</p>\n",
        esc(&causes.join(", ")),
        esc(w["message"].as_str().unwrap_or(""))
    )
}

/// A short "not available: …" note.
fn na(msg: &str) -> String {
    format!("<p class=\"na\">not available: {}</p>\n", esc(msg))
}

fn para(text: &str) -> String {
    format!("<p class=\"lead\">{}</p>\n", esc(text))
}

fn figure(svg: &str, caption: &str) -> String {
    format!(
        "<figure>\n{svg}<figcaption>{}</figcaption>\n</figure>\n",
        esc(caption)
    )
}

/// A chart as a figure, or the chart's error as a note.
fn chart_or_na(r: Result<String, ReportError>, caption: &str) -> String {
    match r {
        Ok(svg) => figure(&svg, caption),
        Err(e) => na(&e.to_string()),
    }
}

fn rel(dir: &Path, p: &Path) -> String {
    p.strip_prefix(dir)
        .unwrap_or(p)
        .display()
        .to_string()
        .replace('\\', "/")
}

fn read_text(dir: &Path, rel_path: &str) -> Result<String, String> {
    use ftfof_core::fileio::{MAX_SERIES_BYTES, ReadError, read_capped_to_string};
    let p = dir.join(rel_path);
    // The run's largest files are the derived series of the data set: the series limit.
    match read_capped_to_string(&p, MAX_SERIES_BYTES, "a run-folder file") {
        Ok(t) => Ok(t),
        Err(ReadError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
            Err(format!("{rel_path} is missing"))
        }
        Err(e @ ReadError::TooLarge { .. }) => Err(format!("{rel_path}: {}", e.reason())),
        Err(ReadError::Io { source, .. }) => Err(format!("cannot read {rel_path}: {source}")),
    }
}

fn read_json(dir: &Path, rel_path: &str) -> Result<Value, String> {
    let text = read_text(dir, rel_path)?;
    serde_json::from_str(&text).map_err(|e| format!("{rel_path} is not valid JSON: {e}"))
}

/// A CSV file as its header and rows of cells.
fn read_csv(dir: &Path, rel_path: &str) -> Result<(Vec<String>, Vec<Vec<String>>), String> {
    let text = read_text(dir, rel_path)?;
    let mut rd = csv::ReaderBuilder::new()
        .flexible(false)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rd
        .headers()
        .map_err(|e| format!("{rel_path}: {e}"))?
        .iter()
        .map(String::from)
        .collect();
    let mut rows = Vec::new();
    for (i, r) in rd.records().enumerate() {
        let r = r.map_err(|e| format!("{rel_path}: line {}: {e}", i + 2))?;
        rows.push(r.iter().map(String::from).collect());
    }
    Ok((header, rows))
}

/// A numeric column of a CSV (NaN for empty or unparsable cells).
fn column(header: &[String], rows: &[Vec<String>], name: &str) -> Option<Vec<f64>> {
    let c = header.iter().position(|h| h == name)?;
    Some(
        rows.iter()
            .map(|r| {
                r.get(c)
                    .and_then(|v| v.trim().parse::<f64>().ok())
                    .unwrap_or(f64::NAN)
            })
            .collect(),
    )
}

fn num(v: &Value) -> Option<f64> {
    v.as_f64()
}

fn scalar_text(v: &Value) -> Option<String> {
    match v {
        Value::String(s) => Some(s.clone()),
        Value::Number(n) => Some(n.to_string()),
        Value::Bool(b) => Some(b.to_string()),
        Value::Null => Some("null".into()),
        _ => None,
    }
}

/// A message with the run folder's path removed, so notes name files relative to it (and the
/// page does not depend on where the folder is).
fn relative_msg(dir: &Path, msg: &str) -> String {
    let d = dir.display().to_string();
    if d.is_empty() {
        return msg.to_string();
    }
    msg.replace(&format!("{d}/"), "").replace(&d, ".")
}

/// JSON text that is safe inside a `<script>` element (every `<` escaped as `\u003c`).
fn script_safe(json: &str) -> String {
    json.replace('<', "\\u003c")
}

/// Everything read once from the run folder.
struct Run<'a> {
    dir: &'a Path,
    manifest: Value,
    manifest_text: String,
    profile_text: Result<String, String>,
    profile: Result<Profile, String>,
    selected: Result<Value, String>,
    optimum: Result<BezierTrajectory, String>,
    compare: Result<Value, String>,
    /// The comparison's commanded curves, and problems with individual recordings.
    compare_runs: Result<(Vec<RunCurve>, Vec<String>), String>,
}

impl<'a> Run<'a> {
    fn load(dir: &'a Path, manifest: Value, manifest_text: String) -> Self {
        let profile_text = read_text(dir, "profile.toml");
        let profile = match &profile_text {
            Ok(t) => Profile::from_toml(
                t,
                ProfileOrigin::File(dir.join("profile.toml").display().to_string()),
            )
            .map_err(|e| format!("profile.toml: {e}")),
            Err(e) => match manifest.get("profile").and_then(Value::as_str) {
                Some(name) => ftfof_profile::builtin(name).map_err(|b| {
                    format!("{e}, and the manifest's profile `{name}` is not built in: {b}")
                }),
                None => Err(e.clone()),
            },
        };
        let selected = read_json(dir, "optimize/selected.json");
        let optimum = read_text(dir, "optimize/selected.trajectory.json").and_then(|t| {
            TrajectoryFile::from_json(&t)
                .and_then(|f| f.to_trajectory())
                .map_err(|e| format!("optimize/selected.trajectory.json: {e}"))
        });
        let compare = read_json(dir, "compare/table.json");
        let compare_runs = comparison_curves(dir);
        Run {
            dir,
            manifest,
            manifest_text,
            profile_text,
            profile,
            selected,
            optimum,
            compare,
            compare_runs,
        }
    }

    /// Objective codes in priority order: those `optimize.json` lists (the profile's, then
    /// `data_distance` when it was an objective), else the profile's, else the `f_*` columns of
    /// `header`.
    fn objective_names(&self, header: &[String]) -> Vec<String> {
        if let Ok(v) = read_json(self.dir, "optimize/optimize.json")
            && let Some(list) = v["objectives"].as_array()
        {
            let names: Vec<String> = list
                .iter()
                .filter_map(|n| n.as_str().map(String::from))
                .collect();
            if !names.is_empty() && names.iter().all(|n| header.contains(n)) {
                return names;
            }
        }
        if let Ok(p) = &self.profile {
            let names: Vec<String> = p.objectives.iter().map(|o| o.code().to_string()).collect();
            if names.iter().all(|n| header.contains(n)) {
                return names;
            }
        }
        header
            .iter()
            .filter(|h| h.starts_with("f_"))
            .cloned()
            .collect()
    }

    fn profile_name(&self) -> String {
        match &self.profile {
            Ok(p) => p.name.clone(),
            Err(_) => self
                .manifest
                .get("profile")
                .and_then(scalar_text)
                .unwrap_or_else(|| "unknown profile".into()),
        }
    }

    /// The baseline runs of the comparison (not the optimum), in the table's order.
    fn baselines(&self) -> Vec<&RunCurve> {
        let Ok((runs, _)) = &self.compare_runs else {
            return Vec::new();
        };
        let mut out: Vec<&RunCurve> = Vec::new();
        if let Ok(rows) = self.compare.as_ref().map(|c| &c["rows"])
            && let Some(rows) = rows.as_array()
        {
            for r in rows {
                if let Some(name) = r["trajectory"].as_str()
                    && let Some(t) = runs.iter().find(|t| t.id == name && t.id != "optimal")
                {
                    out.push(t);
                }
            }
        }
        for t in runs {
            if t.id != "optimal" && !out.iter().any(|o| o.id == t.id) {
                out.push(t);
            }
        }
        out
    }
}

/// One commanded curve of the comparison, sampled.
struct RunCurve {
    /// Recording id ("polynomial", …).
    id: String,
    /// Times, s.
    t: Vec<f64>,
    /// [x, z], m.
    position: Vec<[f64; 2]>,
    /// [v_x, v_z], m/s, when the recording defines its curve analytically.
    velocity: Option<Vec<[f64; 2]>>,
}

/// The commanded curves of `compare/recordings`: from each recording's `meta.json` (the analytic
/// curve, as the platform ran it) or, for custom curves, from its `traj.csv`. Recordings that
/// cannot be read are listed, not fatal. The force files are not read, so runs that did not
/// detach (which the importer refuses) are drawn too.
fn comparison_curves(dir: &Path) -> Result<(Vec<RunCurve>, Vec<String>), String> {
    let rec = dir.join("compare").join("recordings");
    let rd = std::fs::read_dir(&rec)
        .map_err(|_| "compare/recordings is missing (run `ftfof compare`)".to_string())?;
    let mut subdirs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.join("meta.json").is_file())
        .collect();
    subdirs.sort();
    let (mut curves, mut problems) = (Vec::new(), Vec::new());
    for sub in subdirs {
        let name = rel(dir, &sub);
        let meta: Meta = match read_text(dir, &format!("{name}/meta.json"))
            .and_then(|t| serde_json::from_str(&t).map_err(|e| format!("meta.json: {e}")))
        {
            Ok(m) => m,
            Err(e) => {
                problems.push(format!("{name}: {e}"));
                continue;
            }
        };
        let id = meta.recording_id.clone();
        match curve_of(&meta) {
            Ok(Some(c)) => match c.sample(CURVE_SAMPLES) {
                Ok(smp) => curves.push(RunCurve {
                    id,
                    t: smp.t.clone(),
                    position: smp.position.iter().map(|p| [p.x, p.z]).collect(),
                    velocity: Some(smp.velocity.iter().map(|v| [v.x, v.z]).collect()),
                }),
                Err(e) => problems.push(format!("{name}: {e}")),
            },
            Ok(None) => match read_csv(dir, &format!("{name}/traj.csv")) {
                Ok((h, rows)) => match (
                    column(&h, &rows, "t_s"),
                    column(&h, &rows, "x_cmd_m"),
                    column(&h, &rows, "z_cmd_m"),
                ) {
                    (Some(t), Some(x), Some(z)) => {
                        let step = (t.len() / CURVE_SAMPLES).max(1);
                        let idx: Vec<usize> = (0..t.len()).step_by(step).collect();
                        curves.push(RunCurve {
                            id,
                            t: idx.iter().map(|&i| t[i]).collect(),
                            position: idx.iter().map(|&i| [x[i], z[i]]).collect(),
                            velocity: None,
                        });
                    }
                    _ => problems.push(format!("{name}/traj.csv lacks t_s, x_cmd_m or z_cmd_m")),
                },
                Err(e) => problems.push(e),
            },
            Err(e) => problems.push(format!("{name}: {e}")),
        }
    }
    if curves.is_empty() && problems.is_empty() {
        return Err("compare/recordings holds no recording".into());
    }
    Ok((curves, problems))
}

/// The colour of the `k`-th baseline (the optimum's red is skipped).
fn baseline_color(k: usize) -> &'static str {
    let pal: Vec<&str> = PALETTE.iter().copied().filter(|c| *c != OPTIMUM).collect();
    pal[k % pal.len()]
}

/// Builds the report of the run folder `run_dir` (layout: `manifest.json`, `profile.toml`,
/// `sample/`, `data/`, `models/`, `models-mse/`, `optimize/`, `compare/`, `export/`) as one
/// self-contained HTML page. Only `manifest.json` is required (a clear error names it when it
/// is missing or not a JSON object); every other missing or unreadable part becomes a short
/// "not available: …" note in its section. The page is deterministic for the same folder.
pub fn build_report(run_dir: &Path) -> Result<String, ReportError> {
    if !run_dir.is_dir() {
        return Err(ReportError::Missing {
            path: run_dir.to_path_buf(),
            what: "the run folder does not exist".into(),
        });
    }
    let mpath = run_dir.join("manifest.json");
    let manifest_text = match std::fs::read_to_string(&mpath) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(ReportError::Missing {
                path: mpath,
                what: "every run folder has one (written by `ftfof run`)".into(),
            });
        }
        Err(e) => {
            return Err(ReportError::File {
                path: mpath,
                message: e.to_string(),
            });
        }
    };
    let manifest: Value = serde_json::from_str(&manifest_text).map_err(|e| ReportError::File {
        path: mpath.clone(),
        message: format!("not valid JSON: {e}"),
    })?;
    if !manifest.is_object() {
        return Err(ReportError::File {
            path: mpath,
            message: "not a JSON object".into(),
        });
    }
    let run = Run::load(run_dir, manifest, manifest_text);
    let bodies = [
        summary(&run),
        paths(&run),
        velocity(&run),
        forces(&run),
        dilate_vs_mse(&run),
        loss_curves(&run),
        pareto(&run),
        rhs(&run),
        comparison(&run),
        history(&run),
        uncertainty(&run),
        refinement(&run),
        export(&run),
        config(&run),
        raw_data(&run),
    ];
    let title = format!("FTFOF run report: {}", run.profile_name());
    let mut page = String::new();
    let _ = write!(
        page,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{}</title>\n<style>\n{STYLE}\n</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        esc(&title),
        esc(&title)
    );
    page.push_str(&para(&format!(
        "Run folder {}. Foot trajectory and force optimisation (FTFOF) of a dry-adhesion \
         wall-climbing robot: sampled climbable trajectories, platform data, surrogate models of \
         the detachment force F_d and the pre-pressure F_p, NSGA-II over them, the redundancy \
         hierarchical strategy (RHS) and the comparison with the baselines. This page is \
         self-contained (no network); hover over points and lines for their values.",
        run_dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| run_dir.display().to_string())
    )));
    page.push_str(&failure_banner(&run));
    page.push_str(&pick_banner(&run));
    page.push_str("<nav><ol>\n");
    for (id, h) in SECTIONS {
        let _ = writeln!(page, "<li><a href=\"#{id}\">{}</a></li>", esc(h));
    }
    page.push_str("</ol></nav>\n");
    for ((id, h), body) in SECTIONS.iter().zip(bodies) {
        let _ = write!(
            page,
            "<section id=\"{id}\">\n<h2>{}</h2>\n{body}</section>\n",
            esc(h)
        );
    }
    page.push_str("</body>\n</html>\n");
    Ok(page)
}

fn summary(run: &Run<'_>) -> String {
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

fn mm(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    points.map(|(x, z)| (x * 1e3, z * 1e3)).collect()
}

fn paths(run: &Run<'_>) -> String {
    let mut s = para(
        "The commanded foot paths of the optimum (red, with its 16 Bezier control points and their \
         polygon) and of the baselines as they were run in the comparison, in the trajectory frame \
         (x along the wall, z away from it), same scale on both axes. The dashed box is the \
         position limit from the start point P0 to P_pl.",
    );
    let mut notes = String::new();
    let mut chart = Chart::new(
        "Foot paths (x–z)",
        Axis::new("x", "mm"),
        Axis::new("z", "mm"),
    )
    .size(1180.0, 620.0)
    .equal_aspect();
    match &run.profile {
        Ok(p) => {
            let (x0, z0) = (p.start.x * 1e3, p.start.z * 1e3);
            let [px, pz] = p.limits.position_m;
            let (px, pz) = (px * 1e3, pz * 1e3);
            chart = chart.series(
                Series::line(
                    format!("position box P0 … P_pl = ({px:.0}, {pz:.0}) mm"),
                    vec![(x0, z0), (px, z0), (px, pz), (x0, pz), (x0, z0)],
                )
                .color("#999999")
                .dashed()
                .width(1.2),
            );
        }
        Err(e) => notes.push_str(&na(&format!("the position box ({e})"))),
    }
    match &run.compare_runs {
        Err(e) => notes.push_str(&na(&format!("the baselines' paths ({e})"))),
        Ok((_, problems)) => {
            for p in problems {
                notes.push_str(&na(&format!("a comparison run ({p})")));
            }
        }
    }
    let baselines = run.baselines();
    for (k, t) in baselines.iter().enumerate() {
        // A like-for-like baseline (`…-at-apex`) is drawn dashed in its reference's colour.
        let reference = t.id.strip_suffix("-at-apex");
        let colour = reference
            .and_then(|r| baselines.iter().position(|b| b.id == r))
            .unwrap_or(k);
        let mut s = Series::line(t.id.clone(), mm(t.position.iter().map(|p| (p[0], p[1]))))
            .color(baseline_color(colour))
            .width(1.5);
        if reference.is_some() {
            s = s.dashed();
        }
        chart = chart.series(s);
    }
    match &run.optimum {
        Ok(tr) => {
            match tr.sample(CURVE_SAMPLES) {
                Ok(smp) => {
                    chart = chart.series(
                        Series::line("optimum", mm(smp.position.iter().map(|p| (p.x, p.z))))
                            .color(OPTIMUM)
                            .width(2.6),
                    );
                }
                Err(e) => notes.push_str(&na(&format!("the optimum cannot be sampled: {e}"))),
            }
            let cps = &tr.control_points().0;
            let labels: Vec<String> = cps
                .iter()
                .enumerate()
                .map(|(i, c)| format!("P{i} = ({:.2}, {:.2}) mm", c.x * 1e3, c.z * 1e3))
                .collect();
            chart = chart.series(
                Series::line(
                    "optimum's control points",
                    mm(cps.iter().map(|c| (c.x, c.z))),
                )
                .color("#b03030")
                .mark(Mark::LinePoints)
                .dashed()
                .width(1.0)
                .point_labels(labels),
            );
        }
        Err(e) => notes.push_str(&na(&format!("the optimum ({e})"))),
    }
    if chart.series.is_empty() {
        return s + &notes;
    }
    s.push_str(&chart_or_na(
        line_chart(&chart),
        "Hover over a control point for its coordinates.",
    ));
    s + &notes
}

/// One curve of the velocity figures: name, colour, line width, times (s), [v_x, v_z] (m/s).
type VelocityCurve<'a> = (String, &'a str, f64, Vec<f64>, Vec<[f64; 2]>);

fn velocity(run: &Run<'_>) -> String {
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

/// A trained F_d/F_p pair.
struct Pair {
    label: &'static str,
    dir: &'static str,
    fd: Surrogate,
    fp: Surrogate,
}

fn load_pair(run: &Run<'_>, dir: &'static str, label: &'static str) -> Result<Pair, String> {
    let d = run.dir.join(dir);
    if !d.is_dir() {
        return Err(format!("{dir}/ is missing"));
    }
    let load = |stem: &str| {
        let p = d.join(model_file_name(stem));
        Surrogate::load(&p).map_err(|e| format!("{}: {e}", rel(run.dir, &p)))
    };
    Ok(Pair {
        label,
        dir,
        fd: load(DETACHMENT_STEM)?,
        fp: load(PREPRESSURE_STEM)?,
    })
}

fn predict(s: &Surrogate, inputs: &[f32], batch: usize, steps: usize) -> Result<Vec<f32>, String> {
    let mut out = vec![0f32; batch * steps];
    s.predict(inputs, batch, steps, &mut out, &mut [GruWorkspace::new()])
        .map_err(|e| e.to_string())?;
    Ok(out)
}

/// The trials a pair was trained on and the ones to show, with a sentence on how they were
/// chosen.
fn force_trials(run: &Run<'_>, pair: &Pair) -> Result<(Dataset, Vec<usize>, String), String> {
    let n_steps = pair.fd.manifest().n_steps;
    if pair.fp.manifest().n_steps != n_steps {
        return Err(format!(
            "{}/: the F_d and F_p models have different grids ({} and {} steps)",
            pair.dir,
            n_steps,
            pair.fp.manifest().n_steps
        ));
    }
    let data = run.dir.join("data");
    if !data.is_dir() {
        return Err("data/ is missing (run `ftfof acquire`)".into());
    }
    let jitter_sigma = run
        .profile
        .as_ref()
        .map(|p| p.jitter_threshold_sigma)
        .unwrap_or(3.0);
    let report = import_dataset(
        &data,
        &ImportOptions {
            skip_bad: true,
            n_steps,
            jitter_sigma,
            flag_policy: FlagPolicy::ExcludeInvalid,
        },
    )
    .map_err(|e| format!("data/: {}", relative_msg(run.dir, &e.to_string())))?;
    // As `ftfof train` does: the climbable set only, baseline runs are for the comparison.
    let ds = Dataset {
        n_steps: report.dataset.n_steps,
        trials: report
            .dataset
            .trials
            .into_iter()
            .filter(|t| !t.id.starts_with("baseline-"))
            .collect(),
    };
    if ds.is_empty() {
        return Err("data/ holds no usable trial".into());
    }
    let inputs = ds.inputs_f32();
    let matches = |s: &Surrogate, target: Target| {
        s.manifest().dataset_hash.as_deref()
            == Some(dataset_hash(&inputs, &ds.targets_f32(target)).as_str())
    };
    let same = matches(&pair.fd, Target::Detachment) && matches(&pair.fp, Target::Prepressure);
    let training = pair.fd.manifest().training.clone();
    let pick = |v: &[usize]| -> Vec<usize> {
        if v.len() <= FORCE_TRAJECTORIES {
            v.to_vec()
        } else {
            vec![v[0], v[v.len() / 2], v[v.len() - 1]]
        }
    };
    match training {
        Some(cfg) if same && ds.len() >= 2 => {
            let (_, val) =
                split_indices(ds.len(), cfg.val_fraction, cfg.seed).map_err(|e| e.to_string())?;
            let why = format!(
                "validation trajectories of the trainer's seeded split (seed {}, {:.0} % of {} trials held out; the data set's hash matches the models' sidecars)",
                cfg.seed,
                cfg.val_fraction * 100.0,
                ds.len()
            );
            Ok((ds, pick(&val), why))
        }
        _ => {
            let all: Vec<usize> = (0..ds.len()).collect();
            let why = if same {
                "trajectories of data/ (the sidecar records no training split)".to_string()
            } else {
                "trajectories of data/ — not necessarily held out: data/ differs from the set the models were trained on (its hash does not match the sidecars)".to_string()
            };
            Ok((ds, pick(&all), why))
        }
    }
}

/// The force figures and a per-trajectory error table for the shown trials.
fn forces(run: &Run<'_>) -> String {
    let mut s = para(
        "The surrogate models' predictions of the detachment force F_d(t) and the pre-pressure \
         F_p(t) against the platform's measurement, for a few trajectories the models were not \
         trained on. Solid blue: the DILATE-trained pair (models/); dashed orange: the MSE-trained \
         pair (models-mse/), when the run has one.",
    );
    let dilate = match load_pair(run, "models", "DILATE") {
        Ok(p) => p,
        Err(e) => return s + &na(&e),
    };
    let mse = load_pair(run, "models-mse", "MSE");
    let (ds, shown, why) = match force_trials(run, &dilate) {
        Ok(v) => v,
        Err(e) => return s + &na(&e),
    };
    let steps = ds.n_steps;
    let sub = Dataset {
        n_steps: steps,
        trials: shown.iter().map(|&i| ds.trials[i].clone()).collect(),
    };
    let inputs = sub.inputs_f32();
    let ids: Vec<String> = sub.trials.iter().map(|t| t.id.clone()).collect();
    s.push_str(&para(&format!("Shown: {} — {why}.", ids.join(", "))));
    let mut pairs: Vec<(&Pair, Vec<f32>, Vec<f32>)> = Vec::new();
    for p in std::iter::once(Ok(&dilate)).chain(std::iter::once(mse.as_ref())) {
        let p = match p {
            Ok(p) => p,
            Err(e) => {
                s.push_str(&na(&format!("the MSE pair ({e})")));
                continue;
            }
        };
        if p.fd.manifest().n_steps != steps || p.fp.manifest().n_steps != steps {
            s.push_str(&na(&format!(
                "the {} pair ({}/ was trained on another grid)",
                p.label, p.dir
            )));
            continue;
        }
        match (
            predict(&p.fd, &inputs, sub.len(), steps),
            predict(&p.fp, &inputs, sub.len(), steps),
        ) {
            (Ok(a), Ok(b)) => pairs.push((p, a, b)),
            (Err(e), _) | (_, Err(e)) => {
                s.push_str(&na(&format!("predictions of {}/: {e}", p.dir)));
            }
        }
    }
    let styles = [("#1f77b4", false), ("#ff7f0e", true)];
    let mut rows = Vec::new();
    s.push_str("<div class=\"figs\">\n");
    for (k, t) in sub.trials.iter().enumerate() {
        for (target, name, measured) in [("F_d", "fd", &t.fd_n), ("F_p", "fp", &t.fp_n)] {
            let mut chart = Chart::new(
                format!("{target}(t), {}", t.id),
                Axis::new("t", "s"),
                Axis::new(target, "N"),
            )
            .size(580.0, 320.0)
            .series(
                Series::line(
                    "measured (platform)",
                    t.t_s
                        .iter()
                        .copied()
                        .zip(measured.iter().copied())
                        .collect(),
                )
                .color("#222222")
                .width(2.2),
            );
            for (pi, (p, pd, pp)) in pairs.iter().enumerate() {
                let pred = if name == "fd" { pd } else { pp };
                let pk = &pred[k * steps..(k + 1) * steps];
                let (color, dashed) = styles[pi.min(1)];
                let mut ser = Series::line(
                    format!("predicted, {} ({}/)", p.label, p.dir),
                    t.t_s
                        .iter()
                        .copied()
                        .zip(pk.iter().map(|v| f64::from(*v)))
                        .collect(),
                )
                .color(color)
                .width(1.8);
                if dashed {
                    ser = ser.dashed();
                }
                chart = chart.series(ser);
                let target_f32: Vec<f32> = measured.iter().map(|v| *v as f32).collect();
                let dt = if t.t_s.len() > 1 {
                    t.t_s[1] - t.t_s[0]
                } else {
                    1.0
                };
                match series_metrics(pk, &target_f32, 1, steps, dt.max(1e-9), 0.01) {
                    Ok(m) => rows.push(vec![
                        t.id.clone(),
                        target.to_string(),
                        p.label.to_string(),
                        fmt_sig(m.mse, 4),
                        fmt_sig(m.peak_error, 4),
                        fmt_sig(m.peak_time_error, 3),
                    ]),
                    Err(e) => rows.push(vec![
                        t.id.clone(),
                        target.to_string(),
                        p.label.to_string(),
                        e.to_string(),
                        String::new(),
                        String::new(),
                    ]),
                }
            }
            s.push_str(&chart_or_na(
                line_chart(&chart),
                &format!("{target} of {}.", t.id),
            ));
        }
    }
    s.push_str("</div>\n");
    s.push_str(&body_acceleration(run, &sub));
    if !rows.is_empty() {
        s.push_str("<h3>Errors on the shown trajectories</h3>\n");
        s.push_str(&html_table(
            &[
                "trajectory",
                "force",
                "loss",
                "MSE (N²)",
                "peak error (N)",
                "peak time error (s)",
            ],
            &rows,
        ));
    }
    s
}

/// Predicted vs measured body acceleration of the shown trials, when the run has the
/// body-acceleration model (`models/fb.safetensors`, trained when the profile's objectives list
/// f_b1 or f_b2); nothing otherwise, so the paper's study's page is unchanged.
fn body_acceleration(run: &Run<'_>, sub: &Dataset) -> String {
    let path = run.dir.join("models").join(model_file_name(BODY_STEM));
    if !path.exists() {
        return String::new();
    }
    let mut s = String::from("<h3>Body acceleration</h3>\n");
    s.push_str(&para(
        "The body-acceleration model fb (objectives f_b1, f_b2) against the platform's IMU: per \
         grid step the largest |a_body| of the IMU samples nearest to it (the envelope the model \
         is trained on; its maximum is the trial's whole-trial body jitter). The landing window \
         of f_b2 starts at T2 (dotted grey line).",
    ));
    let model = match Surrogate::load(&path) {
        Ok(m) => m,
        Err(e) => return s + &na(&format!("{}: {e}", rel(run.dir, &path))),
    };
    let steps = sub.n_steps;
    if model.manifest().n_steps != steps {
        return s + &na("models/fb.safetensors was trained on another grid");
    }
    let pred = match predict(&model, &sub.inputs_f32(), sub.len(), steps) {
        Ok(p) => p,
        Err(e) => return s + &na(&format!("predictions of models/fb.safetensors: {e}")),
    };
    let t2 = run
        .profile
        .as_ref()
        .ok()
        .map(|p| p.durations.end_times()[1]);
    let mut rows = Vec::new();
    s.push_str("<div class=\"figs\">\n");
    for (k, t) in sub.trials.iter().enumerate() {
        let Some(measured) = &t.fb_mps2 else {
            s.push_str(&na(&format!("{}: no imu.csv", t.id)));
            continue;
        };
        let pk: Vec<f64> = pred[k * steps..(k + 1) * steps]
            .iter()
            .map(|v| f64::from(*v))
            .collect();
        let mut chart = Chart::new(
            format!("|a_body|(t), {}", t.id),
            Axis::new("t", "s"),
            Axis::new("|a_body|", "m/s²"),
        )
        .size(580.0, 320.0)
        .series(
            Series::line(
                "measured (platform IMU, envelope)",
                t.t_s
                    .iter()
                    .copied()
                    .zip(measured.iter().copied())
                    .collect(),
            )
            .color("#222222")
            .width(2.2),
        )
        .series(
            Series::line(
                "predicted, fb (models/)",
                t.t_s.iter().copied().zip(pk.iter().copied()).collect(),
            )
            .color("#9467bd")
            .width(1.8),
        );
        if let Some(t2) = t2 {
            let top = measured.iter().chain(&pk).copied().fold(0.0f64, f64::max);
            chart = chart.series(
                Series::line("T2", vec![(t2, 0.0), (t2, top)])
                    .color("#999999")
                    .dashed(),
            );
        }
        let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let landing = |v: &[f64]| {
            t2.and_then(|t2| ftfof_core::objectives::landing_body_acceleration(v, &t.t_s, t2).ok())
        };
        rows.push(vec![
            t.id.clone(),
            fmt_sig(max(measured), 4),
            fmt_sig(max(&pk), 4),
            landing(measured)
                .map(|v| fmt_sig(v, 4))
                .unwrap_or_else(|| "–".into()),
            landing(&pk)
                .map(|v| fmt_sig(v, 4))
                .unwrap_or_else(|| "–".into()),
        ]);
        s.push_str(&chart_or_na(
            line_chart(&chart),
            &format!("Body acceleration of {}.", t.id),
        ));
    }
    s.push_str("</div>\n");
    if !rows.is_empty() {
        s.push_str(&html_table(
            &[
                "trajectory",
                "f_b1 measured (m/s²)",
                "f_b1 predicted (m/s²)",
                "f_b2 measured (m/s²)",
                "f_b2 predicted (m/s²)",
            ],
            &rows,
        ));
    }
    s
}

fn metric_unit(k: &str) -> &'static str {
    match k {
        "mse" | "dtw" => "N²",
        "peak_error" => "N",
        "peak_error_pct" => "%",
        "peak_time_error" => "s",
        _ => "",
    }
}

fn dilate_vs_mse(run: &Run<'_>) -> String {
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
                    e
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
fn dilate_trade_off(cols: &[(String, serde_json::Map<String, Value>)]) -> Option<String> {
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
fn tally(dilate: f64, mse: f64, what: String, wins: &mut Vec<String>, losses: &mut Vec<String>) {
    if dilate < mse {
        wins.push(what);
    } else if dilate > mse {
        losses.push(what);
    }
}

fn loss_curves(run: &Run<'_>) -> String {
    let mut s = para(
        "Training and validation loss per epoch (losses on normalised targets, from the \
         models' loss.csv). DILATE and MSE are on different scales, so each pair has its own figure.",
    );
    s.push_str("<div class=\"figs\">\n");
    let mut notes = String::new();
    for (dir, label) in [("models", "DILATE"), ("models-mse", "MSE")] {
        let mut chart = Chart::new(
            format!("{label} training ({dir}/)"),
            Axis::new("epoch", "").integer(),
            Axis::new("loss", ""),
        )
        .size(580.0, 340.0);
        for (stem, target, color, val_color) in [
            (DETACHMENT_STEM, "F_d", "#1f77b4", "#0b3a5e"),
            (PREPRESSURE_STEM, "F_p", "#2ca02c", "#14561a"),
        ] {
            let loss_csv = loss_csv_file_name(stem);
            match read_csv(run.dir, &format!("{dir}/{loss_csv}")) {
                Ok((h, rows)) => {
                    let (Some(ep), Some(tr), Some(va)) = (
                        column(&h, &rows, "epoch"),
                        column(&h, &rows, "train_loss"),
                        column(&h, &rows, "val_loss"),
                    ) else {
                        notes.push_str(&na(&format!(
                            "{dir}/{loss_csv} lacks the epoch, train_loss or val_loss column"
                        )));
                        continue;
                    };
                    chart = chart
                        .series(
                            Series::line(
                                format!("{target} train"),
                                ep.iter().copied().zip(tr).collect(),
                            )
                            .color(color)
                            .mark(Mark::LinePoints)
                            .width(1.5),
                        )
                        .series(
                            Series::line(
                                format!("{target} validation"),
                                ep.iter().copied().zip(va).collect(),
                            )
                            .color(val_color)
                            .dashed()
                            .width(2.2),
                        );
                }
                Err(e) => notes.push_str(&na(&e)),
            }
        }
        if !chart.series.is_empty() {
            s.push_str(&chart_or_na(
                line_chart(&chart),
                "Solid with markers: training loss; dashed, darker and drawn on top: validation loss.",
            ));
        }
    }
    s.push_str("</div>\n");
    s + &notes
}

/// The unit of an objective by its code (f_s7, the jitter z-score excess, has none).
fn objective_unit(code: &str) -> &'static str {
    match code {
        "f_s1" | "f_s2" | "f_s3" => "N",
        "f_s4" | "f_s5" | "data_distance" => "m",
        "f_s6" => "rad",
        _ => "",
    }
}

/// `code (unit)`, or the code alone when it has no unit.
fn with_unit(code: &str) -> String {
    match objective_unit(code) {
        "" => code.to_string(),
        u => format!("{code} ({u})"),
    }
}

/// The front's objective matrix and names from pareto.csv.
fn front(run: &Run<'_>) -> Result<(Matrix, Vec<String>), String> {
    let (h, rows) = read_csv(run.dir, "optimize/pareto.csv")?;
    let names = run.objective_names(&h);
    if names.is_empty() {
        return Err("optimize/pareto.csv has no objective columns".into());
    }
    let cols: Vec<Vec<f64>> = names
        .iter()
        .map(|n| column(&h, &rows, n).unwrap_or_default())
        .collect();
    if rows.is_empty() {
        return Err("optimize/pareto.csv has no rows".into());
    }
    let m: Vec<Vec<f64>> = (0..rows.len())
        .map(|i| {
            cols.iter()
                .map(|c| c.get(i).copied().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    if m.iter().flatten().any(|v| !v.is_finite()) {
        return Err("optimize/pareto.csv has a non-numeric objective value".into());
    }
    let mat = Matrix::from_rows(&m).map_err(|e| format!("optimize/pareto.csv: {e}"))?;
    Ok((mat, names))
}

fn chosen_row(run: &Run<'_>, rows: usize) -> Option<usize> {
    let r = run.selected.as_ref().ok()?["row"].as_u64()? as usize;
    (r < rows).then_some(r)
}

fn pareto(run: &Run<'_>) -> String {
    let mut s = para(
        "The non-dominated trajectories of the final population in pymoo's star coordinates \
         (objective i along the axis at angle 2πi/M, each min–max normalised over the front), \
         the trajectory chosen by the RHS in red; beside it, the first two objectives in their \
         own units.",
    );
    let (f, names) = match front(run) {
        Ok(v) => v,
        Err(e) => return s + &na(&e),
    };
    let chosen = chosen_row(run, f.rows());
    if chosen.is_none() {
        s.push_str(&na(&match &run.selected {
            Ok(_) => "the pick (selected.json's row is not a row of the front)".to_string(),
            Err(e) => format!("the pick ({e})"),
        }));
    }
    s.push_str("<div class=\"figs\">\n");
    s.push_str(&chart_or_na(
        star_coordinates_svg(
            &f,
            &names,
            chosen,
            &format!("{}: Pareto front in star coordinates", run.profile_name()),
        ),
        &format!(
            "{} trajectories, objectives {}.",
            f.rows(),
            names
                .iter()
                .map(|n| with_unit(n))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    ));
    if names.len() >= 2 {
        let pts: Vec<(f64, f64)> = (0..f.rows()).map(|i| (f.get(i, 0), f.get(i, 1))).collect();
        let labels: Vec<String> = (0..f.rows())
            .map(|i| {
                format!(
                    "row {i}: {} = {} {}, {} = {} {}",
                    names[0],
                    fmt_sig(f.get(i, 0), 5),
                    objective_unit(&names[0]),
                    names[1],
                    fmt_sig(f.get(i, 1), 5),
                    objective_unit(&names[1])
                )
            })
            .collect();
        let mut chart = Chart::new(
            format!("{} vs {}", names[1], names[0]),
            Axis::new(names[0].clone(), objective_unit(&names[0])),
            Axis::new(names[1].clone(), objective_unit(&names[1])),
        )
        .size(560.0, 420.0)
        .series(
            Series::points("front", pts)
                .color("#8a8a8a")
                .point_labels(labels),
        );
        if let Some(c) = chosen {
            chart = chart.series(
                Series::points("chosen by the RHS", vec![(f.get(c, 0), f.get(c, 1))])
                    .color(OPTIMUM)
                    .width(3.5),
            );
        }
        s.push_str(&chart_or_na(
            scatter_chart(&chart),
            "The front projected on the two highest-priority objectives.",
        ));
    }
    s.push_str("</div>\n");
    s
}

fn rhs(run: &Run<'_>) -> String {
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

/// One comparison row's smallest film bend radius against f_c, in mm.
/// The row's set (pick, reference, like-for-like, random, paper) with the baselines' lift and
/// duration; tables written before the fixed reference set have no `set`.
fn set_cell(r: &Value) -> String {
    let set = r["set"].as_str().unwrap_or("–");
    match (r["lift_height_m"].as_f64(), r["duration_s"].as_f64()) {
        (Some(l), Some(d)) => format!("{set} ({} mm, {} s)", fmt_sig(l * 1e3, 3), fmt_sig(d, 4)),
        _ => set.to_string(),
    }
}

fn film_radius_cell(r: Option<f64>, fc: Option<f64>) -> String {
    match (r, fc) {
        (Some(r), Some(fc)) if r < fc => format!("{:.2} < f_c (over-bent)", r * 1e3),
        (Some(r), Some(_)) => format!("{:.2} ≥ f_c", r * 1e3),
        (Some(r), None) => format!("{:.2}", r * 1e3),
        (None, _) => "–".into(),
    }
}

fn comparison(run: &Run<'_>) -> String {
    let mut s = String::new();
    let t = match &run.compare {
        Ok(t) => t,
        Err(e) => return na(e),
    };
    if let (Some(l), Some(apex)) = (t["reference_lift_m"].as_f64(), t["pick_apex_m"].as_f64()) {
        s.push_str(&para(&format!(
            "The changes in % are against the fixed reference polynomial: lift {} mm ({}), \
             duration {} s, the same for every seed. The like-for-like baselines (`-at-apex`) \
             run at the pick's own apex, {} mm, and duration; the last columns are against \
             that polynomial.",
            fmt_sig(l * 1e3, 3),
            t["reference_lift_source"].as_str().unwrap_or("?"),
            t["reference_duration_s"]
                .as_f64()
                .map(|v| fmt_sig(v, 4))
                .unwrap_or_else(|| "?".into()),
            fmt_sig(apex * 1e3, 3)
        )));
    }
    s.push_str(&para(&format!(
        "{} on the virtual platform (surface {}, duration {} s). {}",
        t["profile"].as_str().unwrap_or("?"),
        t["surface"].as_str().unwrap_or("?"),
        t["duration_s"]
            .as_f64()
            .map(|v| fmt_sig(v, 4))
            .unwrap_or_else(|| "?".into()),
        t["note"].as_str().unwrap_or("")
    )));
    let Some(rows) = t["rows"].as_array() else {
        return s + &na("compare/table.json has no rows");
    };
    let paper = t["paper"].as_array();
    let paper_of = |name: &str, key: &str| -> Option<f64> {
        // The paper's Table 2 "optimal" is its P_f, our row `paper-optimum` (and the one our
        // pick is read against); the like-for-like baselines have no counterpart there.
        let name = if name == "paper-optimum" {
            "optimal"
        } else {
            name
        };
        paper?
            .iter()
            .find(|r| r["trajectory"].as_str() == Some(name))
            .and_then(|r| r[key].as_f64())
    };
    let f = |v: Option<f64>, d: usize| v.map(|x| format!("{x:.d$}")).unwrap_or_else(|| "–".into());
    let pct = |v: Option<f64>| {
        v.map(|x| {
            let s = format!("{x:+.0} %");
            if s == "-0 %" || s == "+0 %" {
                "0 %".to_string()
            } else {
                s
            }
        })
        .unwrap_or_else(|| "–".into())
    };
    // The film's minimum bend radius f_c (tables written before issue 23 have none).
    let fc = t["film_min_bend_radius_m"].as_f64();
    let film_header = match fc {
        Some(v) => format!("film bend radius (mm) vs f_c = {} mm", fmt_sig(v * 1e3, 3)),
        None => "film bend radius (mm)".to_string(),
    };
    let mut table = Vec::new();
    let mut cats = Vec::new();
    let keys = [
        ("max_detachment_force_n", "max F_d", "N"),
        ("max_prepressure_n", "max F_p", "N"),
        ("max_body_jitter_mps2", "max body jitter", "m/s²"),
    ];
    let mut ours: Vec<Vec<Option<f64>>> = vec![Vec::new(); 3];
    let mut theirs: Vec<Vec<Option<f64>>> = vec![Vec::new(); 3];
    for r in rows {
        let name = r["trajectory"].as_str().unwrap_or("?").to_string();
        let get = |k: &str| r[k].as_f64();
        let cons = if r["meets_profile_constraints"].as_bool() == Some(true) {
            "met".to_string()
        } else {
            let v: Vec<String> = r["violated"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|x| x.as_str().map(String::from))
                        .collect()
                })
                .unwrap_or_default();
            format!("violated: {}", v.join(", "))
        };
        let flags: Vec<String> = r["flags"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|x| x.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default();
        table.push(vec![
            name.clone(),
            f(get("max_detachment_force_n"), 2),
            f(paper_of(&name, "max_detachment_force_n"), 2),
            f(get("max_prepressure_n"), 2),
            f(paper_of(&name, "max_prepressure_n"), 2),
            f(get("max_body_jitter_mps2"), 1),
            f(paper_of(&name, "max_body_jitter_mps2"), 1),
            f(get("max_detachment_jitter_mps2"), 1),
            f(get("max_landing_jitter_mps2"), 1),
            pct(get("fd_change_vs_polynomial_pct")),
            pct(get("jitter_change_vs_polynomial_pct")),
            pct(get("detachment_jitter_change_vs_polynomial_pct")),
            film_radius_cell(get("min_film_bend_radius_m"), fc),
            cons,
            flags.join(", "),
            set_cell(r),
            pct(get("fd_change_vs_polynomial_at_apex_pct")),
            pct(get("jitter_change_vs_polynomial_at_apex_pct")),
        ]);
        for (i, (k, _, _)) in keys.iter().enumerate() {
            ours[i].push(get(k));
            theirs[i].push(paper_of(&name, k));
        }
        cats.push(name);
    }
    let mut header = vec![
        "trajectory",
        "max F_d (N)",
        "paper (N)",
        "max F_p (N)",
        "paper (N)",
        "max jitter (m/s²)",
        "paper (m/s²)",
        "jitter in detachment (m/s²)",
        "jitter in landing window, t ≥ T2 (m/s²)",
        "F_d change vs polynomial (%)",
        "jitter change vs polynomial (%)",
        "detachment jitter change vs polynomial (%)",
        film_header.as_str(),
        "profile constraints",
        "platform flags",
        "set",
        "F_d change vs polynomial at the pick's apex (%)",
        "jitter change vs polynomial at the pick's apex (%)",
    ];
    // Tables written before the landing-window column (issue 17) have none: drop it.
    if rows.iter().all(|r| r["max_landing_jitter_mps2"].is_null()) {
        header.remove(8);
        for r in &mut table {
            r.remove(8);
        }
    }
    if paper.is_none() {
        // No paper figures for this profile: drop the empty "paper" columns.
        for c in [6, 4, 2] {
            header.remove(c);
            for r in &mut table {
                r.remove(c);
            }
        }
    }
    s.push_str(&html_table(&header, &table));
    for sentence in contradictions(rows, paper) {
        s.push_str(&format!("<p>{}</p>\n", esc(&sentence)));
    }
    if paper.is_none() {
        s.push_str(&na(
            "the paper's figures (the paper reports Table 2 for MST-M3F only)",
        ));
    }
    s.push_str("<div class=\"figs\">\n");
    for (i, (_, label, unit)) in keys.iter().enumerate() {
        let mut groups = vec![BarGroup {
            name: "ours (virtual platform)".into(),
            color: "#1f77b4".into(),
            values: ours[i].clone(),
        }];
        if paper.is_some() {
            groups.push(BarGroup {
                name: "paper (hardware)".into(),
                color: "#bbbbbb".into(),
                values: theirs[i].clone(),
            });
        }
        s.push_str(&chart_or_na(
            crate::chart::bar_chart(&BarChart {
                title: (*label).to_string(),
                categories: cats.clone(),
                groups,
                y: Axis::new(*label, *unit),
                width: 380.0,
                height: 320.0,
            }),
            &format!("{label} per trajectory."),
        ));
    }
    s.push_str("</div>\n");
    s
}

/// A sentence of interpretation for each headline result (the optimum against the polynomial:
/// max F_d, whole-trial body jitter) whose sign contradicts the paper's, from the run's numbers.
fn contradictions(rows: &[Value], paper: Option<&Vec<Value>>) -> Vec<String> {
    let Some(paper) = paper else {
        return Vec::new();
    };
    let row = |name: &str| rows.iter().find(|r| r["trajectory"].as_str() == Some(name));
    let paper_value = |name: &str, k: &str| {
        paper
            .iter()
            .find(|r| r["trajectory"].as_str() == Some(name))
            .and_then(|r| r[k].as_f64())
    };
    let (Some(opt), Some(poly)) = (row("optimal"), row("polynomial")) else {
        return Vec::new();
    };
    let pct = |x: f64| format!("{x:+.0} %");
    let mut out = Vec::new();
    for (value_key, change_key, what, unit) in [
        (
            "max_detachment_force_n",
            "fd_change_vs_polynomial_pct",
            "maximum detachment force",
            "N",
        ),
        (
            "max_body_jitter_mps2",
            "jitter_change_vs_polynomial_pct",
            "whole-trial body jitter",
            "m/s²",
        ),
    ] {
        let (Some(ours), Some(p_opt), Some(p_poly)) = (
            opt[change_key].as_f64(),
            paper_value("optimal", value_key),
            paper_value("polynomial", value_key),
        ) else {
            continue;
        };
        let theirs = 100.0 * (p_opt - p_poly) / p_poly;
        if ours.round() == 0.0 || ours.signum() == theirs.signum() {
            continue;
        }
        let mut s = format!(
            "The optimum's {what} is {} against the polynomial here, while the paper reports {}.",
            pct(ours),
            pct(theirs)
        );
        if value_key == "max_body_jitter_mps2"
            && let (Some(whole), Some(det)) = (
                opt["max_body_jitter_mps2"].as_f64(),
                opt["max_detachment_jitter_mps2"].as_f64(),
            )
        {
            let det_change = opt["detachment_jitter_change_vs_polynomial_pct"].as_f64();
            if det < whole * (1.0 - 1e-9) {
                s.push_str(&format!(
                    " The optimum's maximum ({} {unit}) occurs at the landing, after the detachment window; during detachment, the jitter the paper discusses, it is {} {unit}{}.",
                    fmt_sig(whole, 3),
                    fmt_sig(det, 3),
                    det_change
                        .map(|c| format!(" ({} against the polynomial)", pct(c)))
                        .unwrap_or_default()
                ));
            } else {
                s.push_str(&format!(
                    " The optimum's maximum ({} {unit}) occurs during detachment, so it is not the landing impact of the virtual platform.",
                    fmt_sig(whole, 3)
                ));
            }
            if let Some(pw) = poly["max_body_jitter_mps2"].as_f64() {
                s.push_str(&format!(
                    " The polynomial's maximum is {} {unit}.",
                    fmt_sig(pw, 3)
                ));
            }
        }
        out.push(s);
    }
    out
}

fn history(run: &Run<'_>) -> String {
    let mut s = para(
        "Per generation of NSGA-II: the hypervolume of the feasible front (objectives normalised \
         by the first feasible population's range, reference point 1.1; computed every few \
         generations), and the sizes of the front and of the feasible set.",
    );
    let (h, rows) = match read_csv(run.dir, "optimize/history.csv") {
        Ok(v) => v,
        Err(e) => return s + &na(&e),
    };
    let Some(gen_) = column(&h, &rows, "generation") else {
        return s + &na("optimize/history.csv has no generation column");
    };
    s.push_str("<div class=\"figs\">\n");
    match column(&h, &rows, "hypervolume") {
        Some(hv) => {
            let pts: Vec<(f64, f64)> = gen_
                .iter()
                .copied()
                .zip(hv)
                .filter(|p| p.1.is_finite())
                .collect();
            s.push_str(&chart_or_na(
                line_chart(
                    &Chart::new(
                        "Hypervolume",
                        Axis::new("generation", "").integer(),
                        Axis::new("hypervolume", ""),
                    )
                    .size(580.0, 340.0)
                    .series(
                        Series::line("hypervolume", pts)
                            .mark(Mark::LinePoints)
                            .width(1.5),
                    ),
                ),
                "Generations without a value are skipped.",
            ));
        }
        None => s.push_str(&na("optimize/history.csv has no hypervolume column")),
    }
    let mut chart = Chart::new(
        "Front and feasible set",
        Axis::new("generation", "").integer(),
        Axis::new("trajectories", "").including(0.0).integer(),
    )
    .size(580.0, 340.0);
    // The front is a subset of the feasible set, so the two lines often coincide: the feasible
    // count is drawn first and wide, the front size on top, dashed.
    for (col, name, color, width, dashed) in [
        ("n_feasible", "feasible", "#98df8a", 4.0, false),
        ("front_size", "front size", "#1f77b4", 1.8, true),
    ] {
        if let Some(v) = column(&h, &rows, col) {
            let mut ser = Series::line(name, gen_.iter().copied().zip(v).collect())
                .color(color)
                .width(width);
            if dashed {
                ser = ser.dashed();
            }
            chart = chart.series(ser);
        }
    }
    s.push_str(&chart_or_na(
        line_chart(&chart),
        "Counts in the population.",
    ));
    s.push_str("</div>\n");
    s
}

fn uncertainty(run: &Run<'_>) -> String {
    let mut s = para(
        "How far to trust the pick (beyond the paper). With an ensemble of surrogates (`ftfof \
         train --ensemble K`: member 0 the plain model, the others with other seeds on bootstrap \
         resamples of the same training split), each objective is scored as mean + κ·spread over \
         the members (sample standard deviation; κ from the profile's [uncertainty]); one model \
         pair has no spread. The distance to data is the RMS distance, over the model grid, of \
         the pick's foot path in the x–z plane to the nearest training trajectory.",
    );
    let u = match read_json(run.dir, "optimize/selected.uncertainty.json") {
        Ok(v) => v,
        Err(e) => return s + &na(&e),
    };
    let f = |v: &Value| {
        v.as_f64()
            .map(|x| fmt_sig(x, 4))
            .unwrap_or_else(|| "—".into())
    };
    s.push_str(&para(&format!(
        "{} ensemble member(s), κ = {}. Distance of the pick to the nearest training trajectory \
         ({}): {} mm RMS; over the whole front: {} mm (min / median / max){}.",
        u["members"].as_u64().unwrap_or(1),
        f(&u["kappa"]),
        esc(u["nearest_trial"].as_str().unwrap_or("—")),
        u["data_distance_m"]
            .as_f64()
            .map(|d| fmt_sig(d * 1e3, 3))
            .unwrap_or_else(|| "—".into()),
        u["front_data_distance_m"]
            .as_array()
            .map(|a| {
                a.iter()
                    .map(|v| v.as_f64().map(|d| fmt_sig(d * 1e3, 3)).unwrap_or_default())
                    .collect::<Vec<_>>()
                    .join(" / ")
            })
            .unwrap_or_else(|| "—".into()),
        match u["max_data_distance_m"].as_f64() {
            Some(m) => format!("; the optimiser was held within {} mm", fmt_sig(m * 1e3, 3)),
            None => "; not constrained".into(),
        }
    )));
    if u["failures_known"].as_u64().unwrap_or(0) > 0 {
        s.push_str(&para(&format!(
            "{} trajectories gave no valid force measurement on the platform (did not detach, …); \
             the nearest of them ({}) is {} mm RMS from the pick; the failure guard (pick nearer \
             to a trajectory that detached than to any failed one) was {}.",
            u["failures_known"].as_u64().unwrap_or(0),
            esc(u["nearest_failure"].as_str().unwrap_or("—")),
            u["failure_distance_m"]
                .as_f64()
                .map(|d| fmt_sig(d * 1e3, 3))
                .unwrap_or_else(|| "—".into()),
            if u["failure_guard"].as_bool() == Some(true) {
                "on"
            } else {
                "off"
            }
        )));
    }
    if let Some(objs) = u["objectives"].as_array() {
        let rows: Vec<Vec<String>> = objs
            .iter()
            .map(|o| {
                vec![
                    esc(o["code"].as_str().unwrap_or("?")),
                    f(&o["mean"]),
                    f(&o["spread"]),
                    f(&o["pessimistic"]),
                ]
            })
            .collect();
        s.push_str(&html_table(
            &["objective", "mean", "spread", "mean + κ·spread"],
            &rows,
        ));
    }
    if let Ok((h, rows)) = read_csv(run.dir, "optimize/selected.forces.csv")
        && let Some(t) = column(&h, &rows, "t_s")
    {
        s.push_str("<div class=\"figs\">\n");
        for (key, name) in [("fd", "F_d"), ("fp", "F_p")] {
            let (Some(m), Some(sd)) = (
                column(&h, &rows, &format!("{key}_mean_n")),
                column(&h, &rows, &format!("{key}_spread_n")),
            ) else {
                continue;
            };
            let line = |sign: f64| -> Vec<(f64, f64)> {
                t.iter()
                    .zip(m.iter().zip(&sd))
                    .map(|(&t, (&m, &sd))| (t, m + sign * sd))
                    .collect()
            };
            s.push_str(&chart_or_na(
                line_chart(
                    &Chart::new(
                        format!("{name} of the pick, ensemble mean ± spread"),
                        Axis::new("t", "s"),
                        Axis::new(name, "N"),
                    )
                    .size(580.0, 300.0)
                    // The band first, the mean on top (with one model the band is the mean).
                    .series(
                        Series::line("mean + spread", line(1.0))
                            .color("#d62728")
                            .dashed(),
                    )
                    .series(
                        Series::line("mean − spread", line(-1.0))
                            .color("#2ca02c")
                            .dashed(),
                    )
                    .series(Series::line("mean", line(0.0)).color("#1f77b4").width(2.2)),
                ),
                "Predicted by the surrogates; with one model pair the band is empty.",
            ));
        }
        s.push_str("</div>\n");
    }
    s
}

fn refinement(run: &Run<'_>) -> String {
    let mut s = para(
        "Closed-loop refinement (`ftfof refine`, beyond the paper): each round runs K diverse \
         candidates of the current front (the RHS pick first) on the platform, retrains the \
         surrogates on the grown data set (warm start), re-optimises from the front and measures \
         the new pick and front on the platform. Round 0 is one-shot FTFOF. Every pick and front \
         is measured with one platform seed, so rounds differ by the trajectory, not by the noise \
         draw; hypervolumes use the one-shot front's normalisation (reference 1.1). The model \
         error at the new points is that of the previous round's models, before they learn \
         from them.",
    );
    let (h, rows) = match read_csv(run.dir, "refine/rounds.csv") {
        Ok(v) => v,
        Err(_) => {
            return s + &na("no refinement in this run folder (run `ftfof refine --run DIR`)");
        }
    };
    let cols = [
        ("round", "round", 0),
        ("training_trials", "training trials", 0),
        ("candidates_detached", "new trials", 0),
        (
            "new_points_fd_peak_error_n",
            "F_d peak error at new points (N)",
            3,
        ),
        ("pick_max_detachment_force_n", "pick: max F_d (N)", 3),
        (
            "pick_max_detachment_jitter_mps2",
            "pick: detachment jitter (m/s²)",
            3,
        ),
        ("pick_max_body_jitter_mps2", "pick: max jitter (m/s²)", 3),
        ("pick_fd_peak_error_n", "F_d peak error at the pick (N)", 3),
        ("hv_surrogate", "HV (surrogate)", 4),
        ("hv_platform", "HV (platform)", 4),
        ("best_id", "best measured so far", 0),
        ("best_max_detachment_force_n", "best so far: max F_d (N)", 3),
        (
            "best_max_body_jitter_mps2",
            "best so far: max jitter (m/s²)",
            3,
        ),
    ];
    let idx: Vec<Option<usize>> = cols
        .iter()
        .map(|(c, _, _)| h.iter().position(|x| x == c))
        .collect();
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            cols.iter()
                .zip(&idx)
                .map(|((_, _, sig), i)| {
                    let cell = i.and_then(|i| r.get(i)).map(String::as_str).unwrap_or("");
                    match cell.parse::<f64>() {
                        Ok(v) if *sig > 0 => fmt_sig(v, *sig),
                        _ if cell.is_empty() => "—".into(),
                        _ => esc(cell),
                    }
                })
                .collect()
        })
        .collect();
    let header: Vec<&str> = cols.iter().map(|(_, label, _)| *label).collect();
    s.push_str(&html_table(&header, &table));
    // The pick's objectives per round: measured on the platform against what the surrogates
    // predicted (the optimiser's view).
    let codes: Vec<String> = h
        .iter()
        .filter_map(|c| c.strip_prefix("pick_measured_").map(String::from))
        .collect();
    if !codes.is_empty() {
        let mut header = vec!["round".to_string()];
        for c in &codes {
            header.push(format!("{c} measured"));
            header.push(format!("{c} predicted"));
        }
        let cell = |r: &Vec<String>, name: &str| -> String {
            h.iter()
                .position(|x| x == name)
                .and_then(|i| r.get(i))
                .and_then(|v| v.parse::<f64>().ok())
                .map(|v| fmt_sig(v, 4))
                .unwrap_or_else(|| "—".into())
        };
        let table: Vec<Vec<String>> = rows
            .iter()
            .map(|r| {
                let mut row = vec![esc(r.first().map(String::as_str).unwrap_or(""))];
                for c in &codes {
                    row.push(cell(r, &format!("pick_measured_{c}")));
                    row.push(cell(r, &format!("pick_predicted_{c}")));
                }
                row
            })
            .collect();
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        s.push_str(&para(
            "The pick's objectives per round, measured on the platform (from the resampled F_d and \
             F_p) and as the surrogates predicted them (pessimistic values with an ensemble).",
        ));
        s.push_str(&html_table(&header, &table));
    }
    if let Some(round) = column(&h, &rows, "round") {
        let mut chart = Chart::new(
            "The pick per round, measured on the platform",
            Axis::new("round", "").integer(),
            Axis::new("force", "N").including(0.0),
        )
        .size(580.0, 300.0);
        for (c, name, color) in [
            ("pick_max_detachment_force_n", "max F_d", "#1f77b4"),
            (
                "best_max_detachment_force_n",
                "max F_d of the best measured so far",
                "#2ca02c",
            ),
            (
                "pick_fd_peak_error_n",
                "F_d peak error of the models",
                "#d62728",
            ),
        ] {
            if let Some(v) = column(&h, &rows, c) {
                let pts: Vec<(f64, f64)> = round
                    .iter()
                    .copied()
                    .zip(v)
                    .filter(|p| p.1.is_finite())
                    .collect();
                chart = chart.series(Series::line(name, pts).color(color).mark(Mark::LinePoints));
            }
        }
        s.push_str(&chart_or_na(
            line_chart(&chart),
            "Round 0 is one-shot FTFOF. The best measured so far is chosen among every \
             trajectory measured up to that round (the picks and the candidates) that is at least \
             as good as the previous best in the first-priority objective, by the RHS on the \
             measured objectives; the last is written as refine/best.trajectory.json.",
        ));
    }
    s
}

fn export(run: &Run<'_>) -> String {
    let dir = run.dir.join("export");
    if let Some((_, _, message)) = unfinished_stages(&run.manifest)
        .into_iter()
        .find(|(n, st, _)| n == "export" && st == "failed")
    {
        return na(&format!(
            "the export stage failed: {}",
            relative_msg(run.dir, &message)
        ));
    }
    let Ok(rd) = std::fs::read_dir(&dir) else {
        return na(
            "export/ is missing (run `ftfof export --trajectory RUN/optimize/selected.trajectory.json`)",
        );
    };
    let mut files: Vec<(String, u64)> = rd
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().map(|t| t.is_file()).unwrap_or(false))
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                e.metadata().map(|m| m.len()).unwrap_or(0),
            )
        })
        .filter(|(n, _)| !n.starts_with('.'))
        .collect();
    files.sort();
    if files.is_empty() {
        return na("export/ is empty");
    }
    let mut s = para(
        "The optimum at the controller rate, for the robot: trajectory.csv (Cartesian and joint \
         space) and joint_trajectory.json (a ROS 2 JointTrajectory).",
    );
    let rows: Vec<Vec<String>> = files
        .iter()
        .map(|(n, b)| vec![format!("export/{n}"), b.to_string()])
        .collect();
    s.push_str(&html_table(&["file", "bytes"], &rows));
    for want in ["trajectory.csv", "joint_trajectory.json"] {
        if !files.iter().any(|(n, _)| n == want) {
            s.push_str(&na(&format!("export/{want}")));
        }
    }
    s
}

fn config(run: &Run<'_>) -> String {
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

fn raw_data(run: &Run<'_>) -> String {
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
        Err(e) => s.push_str(&na(&e)),
    }
    for (id, v, what) in [
        ("selected-json", &run.selected, "optimize/selected.json"),
        ("compare-json", &run.compare, "compare/table.json"),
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

/// The file name of the report inside a run folder.
pub fn default_report_path(run_dir: &Path) -> PathBuf {
    run_dir.join("report.html")
}

#[cfg(test)]
mod tests {

    #[test]
    fn a_film_radius_cell_compares_with_f_c_in_millimetres() {
        assert_eq!(
            film_radius_cell(Some(0.00223), Some(0.006)),
            "2.23 < f_c (over-bent)"
        );
        assert_eq!(film_radius_cell(Some(0.0066), Some(0.006)), "6.60 ≥ f_c");
        assert_eq!(film_radius_cell(Some(0.0066), None), "6.60");
        assert_eq!(film_radius_cell(None, Some(0.006)), "–");
    }

    use super::*;

    #[test]
    fn missing_manifest_is_a_clear_error() {
        let d = tempfile::tempdir().unwrap();
        let e = build_report(d.path()).unwrap_err().to_string();
        assert!(e.contains("manifest.json"), "{e}");
        std::fs::write(d.path().join("manifest.json"), "[1, 2]").unwrap();
        let e = build_report(d.path()).unwrap_err().to_string();
        assert!(e.contains("not a JSON object"), "{e}");
        std::fs::write(d.path().join("manifest.json"), "{nope").unwrap();
        let e = build_report(d.path()).unwrap_err().to_string();
        assert!(e.contains("not valid JSON"), "{e}");
        let e = build_report(&d.path().join("absent"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not exist"), "{e}");
    }

    #[test]
    fn an_almost_empty_run_gives_notes_not_panics() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(
            d.path().join("manifest.json"),
            r#"{"tool": "ftfof", "version": "0.1.0", "profile": "mst-m3f", "extra": {"a": [1]}, "stages": [{"name": "sample", "status": "done", "wall_time_s": 0.5, "x": 1}]}"#,
        )
        .unwrap();
        std::fs::create_dir_all(d.path().join("optimize")).unwrap();
        std::fs::write(d.path().join("optimize/pareto.csv"), "row,f_s1\n0,abc\n").unwrap();
        std::fs::write(d.path().join("optimize/selected.json"), "{\"row\": 7}").unwrap();
        let page = build_report(d.path()).unwrap();
        for (id, _) in SECTIONS {
            assert!(page.contains(&format!("<section id=\"{id}\">")), "{id}");
        }
        assert!(page.contains("not available: optimize/pareto.csv has a non-numeric"));
        assert!(page.contains("not available: models/ is missing"));
        assert!(page.contains("not available: compare/table.json is missing"));
        // The built-in profile named by the manifest stands in for a missing profile.toml.
        assert!(page.contains("FTFOF run report: MST-M3F"));
        assert!(
            page.contains("<td>sample</td><td>done</td><td class=\"num\">0.500</td><td>x = 1</td>")
        );
        assert!(page.contains("id=\"selected-json\">{\"row\":7}</script>"));
        assert_eq!(page, build_report(d.path()).unwrap());
    }

    #[test]
    fn single_row_front_and_odd_files_do_not_panic() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path();
        std::fs::write(p.join("manifest.json"), "{\"stages\": \"not a list\"}").unwrap();
        std::fs::write(p.join("profile.toml"), "this is not toml [").unwrap();
        for sub in ["optimize", "models", "compare/recordings", "data", "export"] {
            std::fs::create_dir_all(p.join(sub)).unwrap();
        }
        std::fs::write(p.join("optimize/pareto.csv"), "row,f_a,f_b\n0,1.5,2.5\n").unwrap();
        std::fs::write(
            p.join("optimize/selected.json"),
            r#"{"row": 0, "rhs": {"levels": [], "chosen": 0, "stop": "SingleRow"}}"#,
        )
        .unwrap();
        std::fs::write(
            p.join("optimize/history.csv"),
            "generation,hypervolume\n1,\n2,\n",
        )
        .unwrap();
        std::fs::write(p.join("models/fd.loss.csv"), "epoch,train_loss\n1,NaN\n").unwrap();
        std::fs::write(p.join("models/fd.safetensors"), b"garbage").unwrap();
        std::fs::write(
            p.join("compare/table.json"),
            r#"{"rows": [{"trajectory": "x"}]}"#,
        )
        .unwrap();
        std::fs::create_dir_all(p.join("compare/recordings/broken")).unwrap();
        std::fs::write(p.join("compare/recordings/broken/meta.json"), "{").unwrap();
        let page = build_report(p).unwrap();
        for (id, _) in SECTIONS {
            assert!(page.contains(&format!("<section id=\"{id}\">")), "{id}");
        }
        assert!(page.contains("not available: the profile (profile.toml: invalid profile"));
        // Notes name files relative to the run folder.
        assert!(
            page.contains("not available: a comparison run (compare/recordings/broken: "),
            "{page}"
        );
        assert!(!page.contains(&p.display().to_string()));
        assert!(page.contains("not available: models/fd.safetensors:"));
        assert!(page.contains("not available: the manifest lists no stages"));
        assert!(page.contains("not available: no RHS level was run"));
        assert!(page.contains("not available: export/ is empty"));
        assert!(page.contains("lacks the epoch, train_loss or val_loss column"));
        assert!(page.contains("Hypervolume: no finite data to plot"));
        assert!(page.contains("max F_d: no finite value to plot"));
        // No paper figures: no empty "paper" columns.
        assert!(page.contains("<th>max F_d (N)</th>") && !page.contains("<th>paper (N)</th>"));
        assert_eq!(
            page.matches("<svg ").count(),
            page.matches("</svg>").count()
        );
    }

    #[test]
    fn script_blocks_cannot_be_closed_by_their_content() {
        assert_eq!(script_safe("\"</script>\""), "\"\\u003c/script>\"");
    }
}
