//! The virtual platform (`simulate`), writing a data set in the recording format
//! (`write_dataset`) and importing recordings into arrays (`import_dataset`).

use crate::arrays::{vec1, vec2, vec3};
use crate::profile::PyProfile;
use crate::traj::PyTrajectory;
use crate::{PlatformError, guarded, to_py};
use ftfof_platform::dataset::ScalarFeatures;
use ftfof_platform::{
    BuildOptions, FlagPolicy, ImportOptions, PlatformParams, RobotInfo, TrialSpec, build_dataset,
    derive, import_dataset,
};
use ftfof_profile::Profile;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};

fn perr(e: impl std::fmt::Display) -> PyErr {
    PlatformError::new_err(e.to_string())
}

/// The profile's default surface: glass for MST-Q (as `ftfof run`), painted otherwise.
fn default_surface(p: &Profile) -> &'static str {
    if p.name.eq_ignore_ascii_case("MST-Q") {
        "glass"
    } else {
        "painted"
    }
}

/// Reads a platform TOML file (a `[platform]` table, as `ftfof calibrate` writes it, or its
/// keys at the top level) into a copy of the profile.
fn with_platform_file(p: &Profile, path: &Path) -> PyResult<Profile> {
    let text = ftfof_core::fileio::read_capped_to_string(
        path,
        ftfof_core::fileio::MAX_TEXT_BYTES,
        "a platform TOML file",
    )
    .map_err(|e| {
        perr(format!(
            "cannot read the platform file {}: {e}",
            path.display()
        ))
    })?;
    let mut t: toml::Table = toml::from_str(&text)
        .map_err(|e| perr(format!("{}: invalid TOML: {e}", path.display())))?;
    if let Some(toml::Value::Table(inner)) = t.remove("platform") {
        t = inner;
    }
    let mut p = p.clone();
    p.platform = Some(t);
    Ok(p)
}

/// The platform parameters of `profile` on `surface`, optionally with a platform file.
fn params(
    profile: &Profile,
    surface: Option<&str>,
    platform: Option<&Path>,
) -> PyResult<(Profile, PlatformParams)> {
    let p = match platform {
        Some(f) => with_platform_file(profile, f)?,
        None => profile.clone(),
    };
    let surface = surface.unwrap_or(default_surface(&p));
    let params = PlatformParams::from_profile(&p, surface).map_err(|e| {
        let at = platform.map(|f| format!("{}: ", f.display())).unwrap_or_default();
        perr(format!(
            "{at}{e} (surfaces: glass, painted, rough, custom; the [platform] keys are listed in the ftfof-platform README)"
        ))
    })?;
    Ok((p, params))
}

fn features_dict<'py>(py: Python<'py>, f: &ScalarFeatures) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("max_fd_n", f.max_fd_n)?;
    d.set_item("mean_fd_n", f.mean_fd_n)?;
    d.set_item("max_fp_n", f.max_fp_n)?;
    d.set_item("fd_jitter_fs7", f.fd_jitter_fs7)?;
    d.set_item("max_abs_accel_mps2", f.max_abs_accel_mps2)?;
    d.set_item(
        "max_abs_accel_detachment_mps2",
        f.max_abs_accel_detachment_mps2,
    )?;
    d.set_item("max_abs_accel_landing_mps2", f.max_abs_accel_landing_mps2)?;
    d.set_item("t_switch_s", f.t_switch_s)?;
    d.set_item("t_plate_ready_s", f.t_plate_ready_s)?;
    d.set_item("min_film_bend_radius_m", f.min_film_bend_radius_m)?;
    Ok(d)
}

/// One trial of the virtual platform (deterministic for a seed).
///
/// `surface`: glass, painted, rough or custom (default: glass for MST-Q, painted otherwise);
/// `platform`: a platform TOML file (a `[platform]` table, as `ftfof calibrate` writes it).
/// Returns a dict of 1 kHz series — `t`, `x_cmd`, `z_cmd`, `vx_cmd`, `vz_cmd`, `phase`
/// (uint8), `fx`, `fy`, `fz` (sensed, N), `fx_true`, `fz_true`, `photo_switch` (uint8),
/// `module_pos`, `accel` (n, 3), `accel_true`, `peel_front`, `peel_angle` — and `flags`
/// (dict of bool), `flag_names`, `valid` (the measurement can train a model), `events`,
/// `diagnostics`, `draws`, `summary` (what the importer derives: `max_fd_n`, `max_fp_n`,
/// `max_abs_accel_mps2`, …; None for a trial without a valid measurement) and
/// `summary_error` (why not).
#[pyfunction]
#[pyo3(signature = (trajectory, profile, surface=None, seed=0, platform=None))]
fn simulate<'py>(
    py: Python<'py>,
    trajectory: &PyTrajectory,
    profile: &PyProfile,
    surface: Option<&str>,
    seed: u64,
    platform: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let (p, params) = params(&profile.inner, surface, platform.as_deref())?;
    let curve = &trajectory.curve;
    let (sim, summary) = py.detach(|| {
        guarded(|| {
            let spec = curve.spec("trial");
            let sim = ftfof_platform::simulate(spec.curve.as_ref(), &params, seed).map_err(perr)?;
            // The summary is what the importer derives from the recording, as for training
            // data (max F_d on [0, t_switch + 50 ms], …); a trial that gives no valid
            // measurement has none, and says why.
            let summary = ftfof_platform::Recording::from_simulation(
                &sim,
                &params,
                &RobotInfo::from_profile(&p),
                spec.trajectory.clone(),
                &spec.id,
            )
            .map_err(|e| e.to_string())
            .and_then(|rec| {
                derive(&rec, p.samples, p.jitter_threshold_sigma).map_err(|e| e.to_string())
            });
            Ok((sim, summary))
        })
    })?;
    let d = PyDict::new(py);
    let n = sim.t_s.len();
    d.set_item("seed", sim.seed)?;
    d.set_item("surface", &params.surface.id)?;
    d.set_item("duration_s", sim.duration_s)?;
    d.set_item("dt_s", sim.dt_s)?;
    d.set_item("t", vec1(py, sim.t_s))?;
    d.set_item("x_cmd", vec1(py, sim.x_cmd_m))?;
    d.set_item("z_cmd", vec1(py, sim.z_cmd_m))?;
    d.set_item("vx_cmd", vec1(py, sim.vx_cmd_mps))?;
    d.set_item("vz_cmd", vec1(py, sim.vz_cmd_mps))?;
    d.set_item("phase", vec1(py, sim.phase))?;
    d.set_item("fx", vec1(py, sim.fx_n))?;
    d.set_item("fy", vec1(py, sim.fy_n))?;
    d.set_item("fz", vec1(py, sim.fz_n))?;
    d.set_item("fx_true", vec1(py, sim.fx_true_n))?;
    d.set_item("fz_true", vec1(py, sim.fz_true_n))?;
    d.set_item("photo_switch", vec1(py, sim.photo_switch))?;
    d.set_item("module_pos", vec1(py, sim.module_pos_m))?;
    let [ax, ay, az] = sim.accel_mps2;
    let accel: Vec<f64> = (0..n).flat_map(|i| [ax[i], ay[i], az[i]]).collect();
    d.set_item("accel", vec2(py, accel, n, 3)?)?;
    d.set_item("accel_true", vec1(py, sim.accel_true_mps2))?;
    d.set_item("peel_front", vec1(py, sim.peel_front_m))?;
    d.set_item("peel_angle", vec1(py, sim.peel_angle_rad))?;
    d.set_item("flags", to_py(py, &sim.flags)?)?;
    d.set_item("flag_names", sim.flags.names())?;
    d.set_item("valid", !sim.flags.invalidates_measurement())?;
    d.set_item("events", to_py(py, &sim.events)?)?;
    d.set_item("diagnostics", to_py(py, &sim.diagnostics)?)?;
    d.set_item("draws", to_py(py, &sim.draws)?)?;
    match summary {
        Ok(trial) => {
            d.set_item("summary", features_dict(py, &trial.features)?)?;
            d.set_item("summary_error", py.None())?;
        }
        Err(e) => {
            d.set_item("summary", py.None())?;
            d.set_item("summary_error", e)?;
        }
    }
    Ok(d)
}

/// Runs every trajectory through the virtual platform and writes a data set in the recording
/// format (one folder per trial with `meta.json`, `traj.csv`, `force.csv`, `imu.csv`, and
/// `manifest.json` with SHA-256 hashes), as `ftfof acquire`. A sequence gets ids
/// `trial-0000`, …; a mapping keeps its keys. Trial i uses the seed derived from `seed` and i.
/// An `out` folder that already holds files is refused unless `force`. Returns `out`,
/// `trials`, `surface` and `flagged` ({id: flags}).
#[pyfunction]
#[pyo3(signature = (out, trajectories, profile, surface=None, seed=1, platform=None, threads=None, force=false))]
#[allow(clippy::too_many_arguments)]
fn write_dataset<'py>(
    py: Python<'py>,
    out: PathBuf,
    trajectories: &Bound<'py, PyAny>,
    profile: &PyProfile,
    surface: Option<&str>,
    seed: u64,
    platform: Option<PathBuf>,
    threads: Option<usize>,
    force: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (p, params) = params(&profile.inner, surface, platform.as_deref())?;
    // A dict {id: Trajectory} keeps the caller's ids; a sequence gets trial-0000, …
    let mut specs: Vec<TrialSpec> = Vec::new();
    if let Ok(d) = trajectories.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let id: String = k.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err("trajectories: dict keys must be str ids")
            })?;
            let t: PyTrajectory = v.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "trajectories[{id:?}] must be a ftfof.Trajectory"
                ))
            })?;
            specs.push(t.curve.spec(&id));
        }
    } else {
        for (i, v) in trajectories.try_iter()?.enumerate() {
            let t: PyTrajectory = v?.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "trajectories[{i}] must be a ftfof.Trajectory"
                ))
            })?;
            specs.push(t.curve.spec(&format!("trial-{i:04}")));
        }
    }
    if specs.is_empty() {
        return Err(PyValueError::new_err(
            "trajectories is empty: nothing to acquire",
        ));
    }
    if out.exists() && !force {
        let non_empty = std::fs::read_dir(&out)
            .map_err(|e| perr(format!("cannot read {}: {e}", out.display())))?
            .next()
            .is_some();
        if non_empty {
            return Err(PyValueError::new_err(format!(
                "out: the folder {} already holds files (choose a new folder, or pass force=True)",
                out.display()
            )));
        }
    }
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if threads == 0 {
        return Err(PyValueError::new_err("threads must be at least 1"));
    }
    let summary = py.detach(|| {
        guarded(|| {
            build_dataset(
                &out,
                &specs,
                &params,
                &RobotInfo::from_profile(&p),
                BuildOptions {
                    master_seed: seed,
                    threads,
                },
                &|_, _| {},
            )
            .map_err(perr)
        })
    })?;
    let d = PyDict::new(py);
    d.set_item("out", out)?;
    d.set_item("trials", summary.manifest.trials.len())?;
    d.set_item("surface", &summary.manifest.surface)?;
    let flagged = PyDict::new(py);
    for (id, flags) in &summary.flagged {
        flagged.set_item(id, flags)?;
    }
    d.set_item("flagged", flagged)?;
    Ok(d)
}

/// Validates and imports a data set folder (real or virtual recordings), as `ftfof import`:
/// returns `ids`, `inputs` (N, T, 5) float32 (x, z, vx, vz, phase: the models' features),
/// `feature_names`, `t`, `fd`, `fp` (N, T), `fb` (N, T) or None, `features` (per-trial dicts),
/// `flags`, `skipped` ([(dir, [problem, …])]), `excluded_flagged` and `warnings`. A bad trial
/// without `skip_bad` is a `PlatformError` listing every problem with its file and line;
/// `keep_flagged` keeps trials whose flags invalidate the measurement.
#[pyfunction]
#[pyo3(signature = (path, profile, skip_bad=false, keep_flagged=false))]
fn import_recordings<'py>(
    py: Python<'py>,
    path: PathBuf,
    profile: &PyProfile,
    skip_bad: bool,
    keep_flagged: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = &profile.inner;
    let opts = ImportOptions::for_profile(
        p,
        skip_bad,
        if keep_flagged {
            FlagPolicy::KeepAll
        } else {
            FlagPolicy::ExcludeInvalid
        },
    );
    let report = py.detach(|| guarded(|| import_dataset(&path, &opts).map_err(perr)))?;
    let ds = &report.dataset;
    let (n, t) = (ds.trials.len(), ds.n_steps);
    let d = PyDict::new(py);
    d.set_item(
        "ids",
        ds.trials.iter().map(|x| x.id.clone()).collect::<Vec<_>>(),
    )?;
    d.set_item("inputs", vec3(py, ds.inputs_f32(), [n, t, 5])?)?;
    d.set_item(
        "feature_names",
        ftfof_model::features::FEATURE_NAMES.to_vec(),
    )?;
    let series = |f: &dyn Fn(&ftfof_platform::DatasetTrial) -> Vec<f64>| -> Vec<f64> {
        ds.trials.iter().flat_map(f).collect()
    };
    d.set_item("t", vec2(py, series(&|x| x.t_s.clone()), n, t)?)?;
    d.set_item("fd", vec2(py, series(&|x| x.fd_n.clone()), n, t)?)?;
    d.set_item("fp", vec2(py, series(&|x| x.fp_n.clone()), n, t)?)?;
    if n > 0 && ds.trials.iter().all(|x| x.fb_mps2.is_some()) {
        d.set_item(
            "fb",
            vec2(py, series(&|x| x.fb_mps2.clone().unwrap_or_default()), n, t)?,
        )?;
    } else {
        d.set_item("fb", py.None())?;
    }
    let feats = PyList::empty(py);
    let flags = PyList::empty(py);
    for x in &ds.trials {
        feats.append(features_dict(py, &x.features)?)?;
        flags.append(x.flags.names())?;
    }
    d.set_item("features", feats)?;
    d.set_item("flags", flags)?;
    let skipped = PyList::empty(py);
    for s in &report.skipped {
        let problems: Vec<String> = s.problems.iter().map(|q| q.to_string()).collect();
        skipped.append((s.dir.clone(), problems))?;
    }
    d.set_item("skipped", skipped)?;
    let excluded = PyList::empty(py);
    for (id, f) in &report.excluded_flagged {
        excluded.append((id.clone(), f.clone()))?;
    }
    d.set_item("excluded_flagged", excluded)?;
    d.set_item("warnings", report.warnings.clone())?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(write_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(import_recordings, m)?)?;
    Ok(())
}
