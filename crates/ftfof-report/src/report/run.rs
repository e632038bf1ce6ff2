//! Everything read once from the run folder ([`Run`]) and the comparison's commanded curves.

use super::*;

/// Everything read once from the run folder.
pub(super) struct Run<'a> {
    pub(super) dir: &'a Path,
    pub(super) manifest: Value,
    pub(super) manifest_text: String,
    pub(super) profile_text: Result<String, String>,
    pub(super) profile: Result<Profile, String>,
    pub(super) selected: Result<Value, String>,
    pub(super) optimum: Result<BezierTrajectory, String>,
    /// compare/table.json as written (embedded in the page's raw data).
    pub(super) compare_json: Result<Value, String>,
    /// compare/table.json read as the comparison's record.
    pub(super) compare: Result<CompareTable, String>,
    /// The comparison's commanded curves, and problems with individual recordings.
    pub(super) compare_runs: Result<(Vec<RunCurve>, Vec<String>), String>,
}

impl<'a> Run<'a> {
    pub(super) fn load(dir: &'a Path, manifest: Value, manifest_text: String) -> Self {
        // The run's fields keep the notes as text: several combine two causes.
        let profile_text = read_text(dir, "profile.toml").map_err(|e| e.to_string());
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
        let selected = read_json(dir, "optimize/selected.json").map_err(|e| e.to_string());
        let optimum = read_text(dir, "optimize/selected.trajectory.json")
            .map_err(|e| e.to_string())
            .and_then(|t| {
                TrajectoryFile::from_json(&t)
                    .and_then(|f| f.to_trajectory())
                    .map_err(|e| format!("optimize/selected.trajectory.json: {e}"))
            });
        let compare_json = read_json(dir, "compare/table.json").map_err(|e| e.to_string());
        let compare = compare_json.clone().and_then(|v| {
            serde_json::from_value::<CompareTable>(v).map_err(|e| {
                format!("compare/table.json: not a comparison table of this tool: {e}")
            })
        });
        let compare_runs = comparison_curves(dir);
        Run {
            dir,
            manifest,
            manifest_text,
            profile_text,
            profile,
            selected,
            optimum,
            compare_json,
            compare,
            compare_runs,
        }
    }

    /// Objective codes in priority order: those `optimize.json` lists (the profile's, then
    /// `data_distance` when it was an objective), else the profile's, else the `f_*` columns of
    /// `header`.
    pub(super) fn objective_names(&self, header: &[String]) -> Vec<String> {
        if let Ok(v) = read_json(self.dir, "optimize/optimize.json")
            && let Ok(summary) = serde_json::from_value::<OptimizeSummary>(v)
        {
            let names = summary.objectives;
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

    pub(super) fn profile_name(&self) -> String {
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
    pub(super) fn baselines(&self) -> Vec<&RunCurve> {
        let Ok((runs, _)) = &self.compare_runs else {
            return Vec::new();
        };
        let mut out: Vec<&RunCurve> = Vec::new();
        if let Ok(table) = &self.compare {
            for r in &table.rows {
                if let Some(t) = runs
                    .iter()
                    .find(|t| t.id == r.trajectory && t.id != "optimal")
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
pub(super) struct RunCurve {
    /// Recording id ("polynomial", …).
    pub(super) id: String,
    /// Times, s.
    pub(super) t: Vec<f64>,
    /// [x, z], m.
    pub(super) position: Vec<[f64; 2]>,
    /// [v_x, v_z], m/s, when the recording defines its curve analytically.
    pub(super) velocity: Option<Vec<[f64; 2]>>,
}

/// The commanded curves of `compare/recordings`: from each recording's `meta.json` (the analytic
/// curve, as the platform ran it) or, for custom curves, from its `traj.csv`. Recordings that
/// cannot be read are listed, not fatal. The force files are not read, so runs that did not
/// detach (which the importer refuses) are drawn too.
pub(super) fn comparison_curves(dir: &Path) -> Result<(Vec<RunCurve>, Vec<String>), String> {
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
            .map_err(|e| e.to_string())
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
                Err(e) => problems.push(e.to_string()),
            },
            Err(e) => problems.push(format!("{name}: {e}")),
        }
    }
    if curves.is_empty() && problems.is_empty() {
        return Err("compare/recordings holds no recording".into());
    }
    Ok((curves, problems))
}
