//! Building a virtual data set: every trajectory of a set through the platform, in parallel,
//! with deterministic output (each trial's seed comes from the master seed and its index, and
//! files are named and listed by index, never by thread scheduling).

use crate::error::PlatformError;
use crate::params::PlatformParams;
use crate::recording::{
    FLAG_POLICY, FORMAT_VERSION, Manifest, ManifestEntry, Recording, RobotInfo, TrajectoryMeta,
    TrajectoryType, write_recording,
};
use crate::reference::VerticalLift;
use crate::sim::{SIMULATOR_VERSION, simulate, trial_seed};
use ftfof_core::{Baseline, BaselineKind, BezierTrajectory, DecisionVector, FootCurve};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One trajectory to run: its id (also its folder name), the curve and its metadata.
pub struct TrialSpec {
    /// Recording id and folder name (letters, digits, `-`, `_`, `.`).
    pub id: String,
    /// The commanded trajectory.
    pub curve: Box<dyn FootCurve + Send + Sync>,
    /// Its metadata for `meta.json`.
    pub trajectory: TrajectoryMeta,
}

impl std::fmt::Debug for TrialSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrialSpec")
            .field("id", &self.id)
            .field("trajectory", &self.trajectory)
            .finish()
    }
}

fn xz(p: ftfof_core::Point3) -> [f64; 2] {
    [p.x, p.z]
}

impl TrialSpec {
    /// A three-segment Bezier trajectory (`kind` = FtfofBezier5x3 or RandomBezier).
    pub fn bezier(
        id: impl Into<String>,
        tr: BezierTrajectory,
        decision: Option<DecisionVector>,
        kind: TrajectoryType,
    ) -> Self {
        let cps = tr.control_points().0;
        let trajectory = TrajectoryMeta {
            kind,
            control_points_m: Some(cps.iter().map(|p| xz(*p)).collect()),
            decision_m: decision.map(|d| d.0.to_vec()),
            segment_end_times_s: Some(tr.end_times()),
            start_point_m: xz(cps[0]),
            landing_point_m: xz(cps[15]),
            duration_s: tr.duration(),
            params: BTreeMap::new(),
        };
        TrialSpec {
            id: id.into(),
            curve: Box::new(tr),
            trajectory,
        }
    }

    /// An analytic baseline.
    pub fn baseline(id: impl Into<String>, b: Baseline) -> Self {
        let kind = match b.kind {
            BaselineKind::Polynomial => TrajectoryType::Polynomial,
            BaselineKind::Cycloid => TrajectoryType::Cycloid,
            BaselineKind::LowImpactCycloid => TrajectoryType::LowImpactCycloid,
            BaselineKind::MitCheetah => TrajectoryType::MitBezier,
        };
        let trajectory = TrajectoryMeta {
            kind,
            control_points_m: None,
            decision_m: None,
            segment_end_times_s: None,
            start_point_m: xz(b.start),
            landing_point_m: xz(b.landing),
            duration_s: b.duration_s,
            params: BTreeMap::from([("lift_height_m".to_string(), b.lift_height_m)]),
        };
        TrialSpec {
            id: id.into(),
            curve: Box::new(b),
            trajectory,
        }
    }

    /// The vertical-lift reference.
    pub fn vertical_lift(id: impl Into<String>, v: VerticalLift) -> Self {
        let trajectory = TrajectoryMeta {
            kind: TrajectoryType::VerticalLift,
            control_points_m: None,
            decision_m: None,
            segment_end_times_s: Some(v.end_times),
            start_point_m: xz(v.start),
            landing_point_m: xz(v.landing),
            duration_s: v.end_times[2],
            params: BTreeMap::from([
                ("lift_height_m".to_string(), v.height_m),
                ("apex_height_m".to_string(), v.apex_m),
            ]),
        };
        TrialSpec {
            id: id.into(),
            curve: Box::new(v),
            trajectory,
        }
    }
}

/// Runs one trial and returns its recording (in memory).
pub fn record_trial(
    spec: &TrialSpec,
    params: &PlatformParams,
    robot: &RobotInfo,
    seed: u64,
) -> Result<Recording, PlatformError> {
    // The trial's id goes into the error: build_dataset runs many trials on worker threads
    // and reports the first failure.
    let in_trial = |e: PlatformError| PlatformError::InTrial {
        id: spec.id.clone(),
        source: Box::new(e),
    };
    let sim = simulate(spec.curve.as_ref(), params, seed).map_err(in_trial)?;
    Recording::from_simulation(&sim, params, robot, spec.trajectory.clone(), &spec.id)
        .map_err(in_trial)
}

/// Options of [`build_dataset`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BuildOptions {
    /// Master seed; trial i uses [`trial_seed`](crate::sim::trial_seed)(master, i).
    pub master_seed: u64,
    /// Worker threads (at least 1).
    pub threads: usize,
}

/// What [`build_dataset`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildSummary {
    /// The manifest written.
    pub manifest: Manifest,
    /// Trials with at least one flag: (id, flag names).
    pub flagged: Vec<(String, Vec<String>)>,
}

fn check_id(id: &str) -> Result<(), PlatformError> {
    if id.is_empty()
        || id.starts_with('.')
        || !id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
    {
        return Err(PlatformError::Trajectory(format!(
            "trial id `{id}` cannot be a folder name (use letters, digits, `-`, `_`, `.`)"
        )));
    }
    Ok(())
}

/// Runs every trial of `specs` through the platform on `opts.threads` threads and writes the
/// data set into `out` (one folder per trial, named by its id, and `manifest.json`).
/// `progress(done, total)` is called after each trial, from the worker threads.
pub fn build_dataset(
    out: &Path,
    specs: &[TrialSpec],
    params: &PlatformParams,
    robot: &RobotInfo,
    opts: BuildOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<BuildSummary, PlatformError> {
    params.validate()?;
    let mut seen = std::collections::HashSet::new();
    for s in specs {
        check_id(&s.id)?;
        if !seen.insert(s.id.as_str()) {
            return Err(PlatformError::Trajectory(format!(
                "trial id `{}` appears twice",
                s.id
            )));
        }
    }
    std::fs::create_dir_all(out).map_err(|e| PlatformError::io(out, e))?;
    let total = specs.len();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    type Slot = Option<Result<ManifestEntry, PlatformError>>;
    let results: Mutex<Vec<Slot>> = Mutex::new((0..total).map(|_| None).collect());
    let threads = opts.threads.max(1).min(total.max(1));
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= total {
                        break;
                    }
                    let spec = &specs[i];
                    let r =
                        record_trial(spec, params, robot, trial_seed(opts.master_seed, i as u64))
                            .and_then(|rec| {
                                let files = write_recording(&out.join(&spec.id), &rec)?;
                                let flags = rec
                                    .meta
                                    .simulator
                                    .as_ref()
                                    .map(|s| {
                                        s.flags.names().into_iter().map(String::from).collect()
                                    })
                                    .unwrap_or_default();
                                Ok(ManifestEntry {
                                    id: spec.id.clone(),
                                    dir: spec.id.clone(),
                                    flags,
                                    files,
                                })
                            });
                    results.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(r);
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    progress(d, total);
                }
            });
        }
    });
    let results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    let mut entries = Vec::with_capacity(total);
    for r in results {
        match r {
            Some(Ok(e)) => entries.push(e),
            Some(Err(e)) => return Err(e),
            None => {
                return Err(PlatformError::Trajectory(
                    "a worker thread stopped before finishing its trial".into(),
                ));
            }
        }
    }
    let flagged = entries
        .iter()
        .filter(|e| !e.flags.is_empty())
        .map(|e| (e.id.clone(), e.flags.clone()))
        .collect();
    let manifest = Manifest {
        format_version: FORMAT_VERSION.into(),
        kind: "ftfof-dataset".into(),
        created_by: SIMULATOR_VERSION.into(),
        profile: robot.profile.clone(),
        surface: params.surface.id.clone(),
        platform: "virtual".into(),
        master_seed: Some(opts.master_seed),
        flag_policy: FLAG_POLICY.into(),
        trials: entries,
    };
    manifest.write(out)?;
    Ok(BuildSummary { manifest, flagged })
}
