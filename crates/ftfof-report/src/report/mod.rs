//! `report.html`: one self-contained page (inline SVG and CSS, no script, no network) that
//! assembles a run folder — see [`build_report`] and the crate README for the sections.

use crate::ReportError;
use crate::chart::{
    Axis, BarChart, BarGroup, Chart, Mark, PALETTE, Series, fmt_sig, html_table, line_chart,
    scatter_chart,
};
use crate::records::{CompareRow, CompareTable, OptimizeSummary, PaperRow, PickUncertainty};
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

// One file per section of the page (see `SECTIONS`), plus `html`, `files` and `run` for what they
// share. Each file starts with `use super::*`, so it sees this module's imports and, through
// these globs, the helpers another section defines (e.g. `pareto::objective_unit`, used by the summary).
mod compare;
mod config;
mod data;
mod dilate_mse;
mod export;
mod files;
mod forces;
mod history;
mod html;
mod loss;
mod pareto;
mod paths;
mod refine;
mod rhs;
mod run;
mod summary;
mod uncertainty;
mod velocity;

use compare::*;
use config::*;
use data::*;
use dilate_mse::*;
use export::*;
use files::*;
use forces::*;
use history::*;
use html::*;
use loss::*;
use pareto::*;
use paths::*;
use refine::*;
use rhs::*;
use run::*;
use summary::*;
use uncertainty::*;
use velocity::*;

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
    let Some(w) = &t.pick_warning else {
        return String::new();
    };
    let causes = &w.causes;
    format!(
        "<p class=\"failed\" id=\"pick-warning\"><strong>The pick does not give a valid measurement on the platform ({}).</strong> {}</p>\n",
        esc(&causes.join(", ")),
        esc(&w.message)
    )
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

/// The file name of the report inside a run folder.
pub fn default_report_path(run_dir: &Path) -> PathBuf {
    run_dir.join("report.html")
}

#[cfg(test)]
mod tests;
