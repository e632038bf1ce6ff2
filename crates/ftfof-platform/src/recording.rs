//! The recording format of physics-model.md §3.13, shared by real and virtual data, and its
//! writer.
//!
//! A **trial** is a folder with
//!
//! * `meta.json` — [`Meta`]: format version, source (real / virtual), robot profile and foot,
//!   plate / surface, preload, the commanded trajectory (type, 16 control points, the 12 decision
//!   variables, segment end times, landing point, parameters), sensor, events and, for virtual
//!   data, the simulator's version, seed, parameter set, true delay, true events and flags;
//! * `traj.csv` — `t_s, x_cmd_m, z_cmd_m, phase` (optional `y_cmd_m`, `q1_cmd_rad` …
//!   `q3_meas_rad`);
//! * `force.csv` — `t_s, fx_N, fy_N, fz_N, photo_switch, module_pos_m` (sensor frame = plate,
//!   +z = pull away from the plate);
//! * `imu.csv` (optional) — `t_s, ax_mps2, ay_mps2, az_mps2` (optional `gx_radps` …).
//!
//! A **data set** is a folder of trial folders plus `manifest.json` ([`Manifest`]) with the
//! SHA-256 of every file. Numbers are written in Rust's shortest round-trip form, so a file reads
//! back bit-identically. Every file is written atomically (temporary file + rename).

use crate::error::PlatformError;
use crate::params::PlatformParams;
use crate::sim::{SIMULATOR_VERSION, Simulation, TrialEvents, TrialFlags};
use ftfof_core::fileio::{self, WriteOptions};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The format version this crate writes; the importer reads every 1.x.
pub const FORMAT_VERSION: &str = "1.0";

/// Where a recording comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// A physical acquisition platform.
    Real,
    /// The virtual platform of this crate.
    Virtual,
}

/// The commanded trajectory's family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryType {
    /// A three-segment quintic Bezier (FTFOF).
    FtfofBezier5x3,
    /// A random climbable Bezier (from a climbable set).
    RandomBezier,
    /// Cycloid baseline.
    Cycloid,
    /// Polynomial baseline (quintic x, sextic z).
    Polynomial,
    /// Low-impact (composite) cycloid baseline.
    LowImpactCycloid,
    /// MIT Cheetah-Software swing (cubic Bezier).
    MitBezier,
    /// The vertical-lift reference (minimum-jerk up, swing, down).
    VerticalLift,
    /// Anything else: the importer uses `traj.csv` alone.
    Custom,
}

/// Foot description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FootMeta {
    /// Pad length l_f, m.
    pub pad_length_m: f64,
    /// Pad width b, m.
    pub pad_width_m: f64,
    /// Film material.
    pub film: String,
    /// Film thickness, m.
    pub film_thickness_m: f64,
    /// Minimum bend radius f_c, m.
    pub min_bend_radius_m: f64,
}

/// Robot description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotMeta {
    /// Robot profile name, e.g. "MST-M3F".
    pub profile: String,
    /// Leg identifier.
    pub leg_id: Option<String>,
    /// The foot.
    pub foot: FootMeta,
    /// Joint limits, free form.
    pub joint_limits: Option<serde_json::Value>,
    /// Maximum foot position P_pl (x, z), m.
    #[serde(rename = "P_pl_m")]
    pub p_pl_m: [f64; 2],
    /// Maximum foot velocity V_pl (x, z), m/s.
    #[serde(rename = "V_pl_mps")]
    pub v_pl_mps: [f64; 2],
    /// Minimum detachment point m_d (l_d, h_d), m.
    pub m_d_m: [f64; 2],
}

/// Adhesion plate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateMeta {
    /// Surface id ("glass", "painted", "rough", "custom" or a lab's own id).
    pub surface_id: String,
    /// Material.
    pub material: String,
    /// Roughness Ra, µm.
    #[serde(rename = "roughness_Ra_um")]
    pub roughness_ra_um: Option<f64>,
    /// Orientation, degrees (0 = horizontal, 90 = wall).
    pub orientation_deg: f64,
    /// Curvature radius, m (null = flat).
    pub curvature_radius_m: Option<f64>,
}

/// Preload.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PreloadMeta {
    /// Target pre-pressure a, N.
    #[serde(rename = "target_N")]
    pub target_n: f64,
    /// Measured initial pre-pressure, N.
    #[serde(rename = "measured_N")]
    pub measured_n: Option<f64>,
    /// Hold at the landing point after the trajectory, s.
    pub dwell_s: f64,
}

/// The commanded trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryMeta {
    /// Family.
    #[serde(rename = "type")]
    pub kind: TrajectoryType,
    /// The 16 control points [x, z], m (Bezier types).
    pub control_points_m: Option<Vec<[f64; 2]>>,
    /// The 12 decision variables in the paper's order, m (Bezier types).
    pub decision_m: Option<Vec<f64>>,
    /// Segment end times [T1, T2, T3], s.
    pub segment_end_times_s: Option<[f64; 3]>,
    /// Start point P0 [x, z], m.
    pub start_point_m: [f64; 2],
    /// Landing point P15 [x, z], m.
    pub landing_point_m: [f64; 2],
    /// Duration T, s.
    pub duration_s: f64,
    /// Family parameters (e.g. `lift_height_m`).
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
}

/// Force sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorMeta {
    /// Sensor model.
    pub model: String,
    /// Sample rate, Hz.
    pub fs_hz: f64,
    /// Range ±N.
    #[serde(rename = "range_N")]
    pub range_n: f64,
    /// Resolution, N.
    #[serde(rename = "resolution_N")]
    pub resolution_n: f64,
    /// Frame of the force readings: "plate".
    pub frame: String,
    /// Sign convention: "+z = pull away from plate".
    pub sign: String,
    /// Tare reading (fx, fy, fz) of the unloaded plate, N; subtracted by the importer.
    #[serde(rename = "tare_N")]
    pub tare_n: [f64; 3],
}

/// IMU.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuMeta {
    /// Sample rate, Hz.
    pub fs_hz: f64,
    /// Range ±m/s².
    pub range_mps2: f64,
    /// Mounting description.
    pub mounting: String,
}

/// Environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentMeta {
    /// Temperature, °C.
    #[serde(rename = "temp_C")]
    pub temp_c: Option<f64>,
    /// Relative humidity, %.
    #[serde(rename = "RH_pct")]
    pub rh_pct: Option<f64>,
}

/// Events as the controller saw them, s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventsMeta {
    /// Start of detachment.
    pub t_detach_start: Option<f64>,
    /// Photo switch 0 → 1.
    pub t_switch: Option<f64>,
    /// Linear module starts.
    pub t_plate_move_start: Option<f64>,
    /// Plate at the landing point.
    pub t_plate_ready: Option<f64>,
    /// Touchdown on the moved plate.
    pub t_touchdown: Option<f64>,
    /// End of the recording.
    pub t_end: Option<f64>,
}

/// Simulator ground truth (virtual recordings only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulatorMeta {
    /// Simulator version.
    pub version: String,
    /// Seed of this recording.
    pub seed: u64,
    /// The full parameter set.
    pub parameter_set: serde_json::Value,
    /// True transport delay τ of the force channels, s.
    pub delay_s: f64,
    /// True events.
    pub true_events: TrialEvents,
    /// Flags.
    pub flags: TrialFlags,
    /// Diagnostics (release tension, adhesion quality, radii, true maxima).
    pub diagnostics: crate::sim::Diagnostics,
}

/// `meta.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// Format version ("1.0").
    pub format_version: String,
    /// Recording id.
    pub recording_id: String,
    /// Real or virtual.
    pub source: Source,
    /// Creation time (UTC, ISO 8601); virtual recordings leave it null so that they are
    /// reproducible byte for byte.
    pub created_utc: Option<String>,
    /// Operator.
    pub operator: Option<String>,
    /// Notes.
    pub notes: Option<String>,
    /// Robot.
    pub robot: RobotMeta,
    /// Plate.
    pub plate: PlateMeta,
    /// Preload.
    pub preload: PreloadMeta,
    /// Commanded trajectory.
    pub trajectory: TrajectoryMeta,
    /// Force sensor.
    pub sensor: SensorMeta,
    /// IMU, when `imu.csv` is present.
    pub imu: Option<ImuMeta>,
    /// Environment.
    pub environment: Option<EnvironmentMeta>,
    /// Pad cycle index.
    pub pad_cycle_index: Option<u64>,
    /// Events (all optional; the photo switch and module position are read from `force.csv`).
    #[serde(default)]
    pub events: EventsMeta,
    /// Simulator ground truth (virtual only).
    pub simulator: Option<SimulatorMeta>,
}

/// `traj.csv` in memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrajTable {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Commanded x, m.
    pub x_cmd_m: Vec<f64>,
    /// Commanded z, m.
    pub z_cmd_m: Vec<f64>,
    /// Phase 0 / 1 / 2.
    pub phase: Vec<u8>,
}

/// `force.csv` in memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ForceTable {
    /// Time on the controller clock, s.
    pub t_s: Vec<f64>,
    /// fx, N.
    pub fx_n: Vec<f64>,
    /// fy, N.
    pub fy_n: Vec<f64>,
    /// fz, N (+ = pull away from the plate).
    pub fz_n: Vec<f64>,
    /// Photo switch 0 / 1.
    pub photo_switch: Vec<u8>,
    /// Linear-module position, m.
    pub module_pos_m: Vec<f64>,
}

/// `imu.csv` in memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImuTable {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Acceleration x, y, z, m/s².
    pub accel_mps2: [Vec<f64>; 3],
}

/// One trial in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// `meta.json`.
    pub meta: Meta,
    /// `traj.csv`.
    pub traj: TrajTable,
    /// `force.csv`.
    pub force: ForceTable,
    /// `imu.csv`, if recorded.
    pub imu: Option<ImuTable>,
}

/// Commanded positions are stored at 1 nm resolution.
fn nm(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

fn events_meta(e: &TrialEvents) -> EventsMeta {
    EventsMeta {
        t_detach_start: e.t_detach_start,
        t_switch: e.t_switch,
        t_plate_move_start: e.t_plate_move_start,
        t_plate_ready: e.t_plate_ready,
        t_touchdown: e.t_touchdown,
        t_end: e.t_end,
    }
}

/// What the robot profile contributes to a recording's metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotInfo {
    /// Profile name.
    pub profile: String,
    /// P_pl (x, z), m.
    pub p_pl_m: [f64; 2],
    /// V_pl (x, z), m/s.
    pub v_pl_mps: [f64; 2],
    /// m_d (l_d, h_d), m.
    pub m_d_m: [f64; 2],
}

impl RobotInfo {
    /// From a profile.
    pub fn from_profile(p: &ftfof_profile::Profile) -> Self {
        RobotInfo {
            profile: p.name.clone(),
            p_pl_m: p.limits.position_m,
            v_pl_mps: p.limits.velocity_mps,
            m_d_m: [p.foot.detachment_length_m, p.foot.detachment_height_m],
        }
    }
}

impl Recording {
    /// The recording of a simulated trial.
    pub fn from_simulation(
        sim: &Simulation,
        params: &PlatformParams,
        robot: &RobotInfo,
        trajectory: TrajectoryMeta,
        recording_id: &str,
    ) -> Result<Recording, PlatformError> {
        let parameter_set = serde_json::to_value(params).map_err(|e| PlatformError::Json {
            path: PathBuf::from("meta.json"),
            source: e,
        })?;
        let f = &params.foot;
        let meta = Meta {
            format_version: FORMAT_VERSION.into(),
            recording_id: recording_id.into(),
            source: Source::Virtual,
            created_utc: None,
            operator: None,
            notes: Some("virtual platform (physics-model.md §3)".into()),
            robot: RobotMeta {
                profile: robot.profile.clone(),
                leg_id: None,
                foot: FootMeta {
                    pad_length_m: f.pad_length_m,
                    pad_width_m: f.pad_width_m,
                    film: f.film.clone(),
                    film_thickness_m: f.film_thickness_m,
                    min_bend_radius_m: f.min_bend_radius_m,
                },
                joint_limits: None,
                p_pl_m: robot.p_pl_m,
                v_pl_mps: robot.v_pl_mps,
                m_d_m: robot.m_d_m,
            },
            plate: PlateMeta {
                surface_id: params.surface.id.clone(),
                material: params.surface.material.clone(),
                roughness_ra_um: params.surface.roughness_ra_um,
                orientation_deg: 90.0,
                curvature_radius_m: None,
            },
            preload: PreloadMeta {
                target_n: params.preload_n,
                measured_n: Some(-sim.fz_n[0] + sim.draws.tare_n[2]),
                dwell_s: params.dwell_s,
            },
            trajectory,
            sensor: SensorMeta {
                model: "virtual 3-axis force sensor".into(),
                fs_hz: 1.0 / sim.dt_s,
                range_n: params.sensor.range_n,
                resolution_n: params.sensor.quantisation_n,
                frame: "plate".into(),
                sign: "+z = pull away from plate".into(),
                tare_n: sim.draws.tare_n,
            },
            imu: Some(ImuMeta {
                fs_hz: 1.0 / sim.dt_s,
                range_mps2: 1600.0,
                mounting: "body (virtual IMU mode, z = out of the wall)".into(),
            }),
            environment: None,
            pad_cycle_index: None,
            events: events_meta(&sim.events),
            simulator: Some(SimulatorMeta {
                version: SIMULATOR_VERSION.into(),
                seed: sim.seed,
                parameter_set,
                delay_s: sim.draws.delay_s,
                true_events: sim.events,
                flags: sim.flags,
                diagnostics: sim.diagnostics,
            }),
        };
        Ok(Recording {
            meta,
            traj: TrajTable {
                t_s: sim.t_s.clone(),
                x_cmd_m: sim.x_cmd_m.iter().map(|v| nm(*v)).collect(),
                z_cmd_m: sim.z_cmd_m.iter().map(|v| nm(*v)).collect(),
                phase: sim.phase.clone(),
            },
            force: ForceTable {
                t_s: sim.t_s.clone(),
                fx_n: sim.fx_n.clone(),
                fy_n: sim.fy_n.clone(),
                fz_n: sim.fz_n.clone(),
                photo_switch: sim.photo_switch.clone(),
                module_pos_m: sim.module_pos_m.iter().map(|v| nm(*v)).collect(),
            },
            imu: Some(ImuTable {
                t_s: sim.t_s.clone(),
                accel_mps2: sim.accel_mps2.clone(),
            }),
        })
    }

    /// The four files' bytes: (file name, contents), `imu.csv` only when present.
    pub fn to_files(&self) -> Result<Vec<(&'static str, Vec<u8>)>, PlatformError> {
        let mut meta =
            serde_json::to_string_pretty(&self.meta).map_err(|e| PlatformError::Json {
                path: PathBuf::from("meta.json"),
                source: e,
            })?;
        meta.push('\n');
        let mut files = vec![("meta.json", meta.into_bytes())];
        let mut s = String::with_capacity(self.traj.t_s.len() * 40);
        s.push_str("t_s,x_cmd_m,z_cmd_m,phase\n");
        for i in 0..self.traj.t_s.len() {
            let _ = writeln!(
                s,
                "{},{},{},{}",
                self.traj.t_s[i], self.traj.x_cmd_m[i], self.traj.z_cmd_m[i], self.traj.phase[i]
            );
        }
        files.push(("traj.csv", s.into_bytes()));
        let f = &self.force;
        let mut s = String::with_capacity(f.t_s.len() * 48);
        s.push_str("t_s,fx_N,fy_N,fz_N,photo_switch,module_pos_m\n");
        for i in 0..f.t_s.len() {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{}",
                f.t_s[i], f.fx_n[i], f.fy_n[i], f.fz_n[i], f.photo_switch[i], f.module_pos_m[i]
            );
        }
        files.push(("force.csv", s.into_bytes()));
        if let Some(imu) = &self.imu {
            let mut s = String::with_capacity(imu.t_s.len() * 40);
            s.push_str("t_s,ax_mps2,ay_mps2,az_mps2\n");
            for i in 0..imu.t_s.len() {
                let _ = writeln!(
                    s,
                    "{},{},{},{}",
                    imu.t_s[i], imu.accel_mps2[0][i], imu.accel_mps2[1][i], imu.accel_mps2[2][i]
                );
            }
            files.push(("imu.csv", s.into_bytes()));
        }
        Ok(files)
    }
}

/// SHA-256 of `bytes` as "sha256:<hex>".
pub fn content_hash(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    let mut s = String::with_capacity(7 + 64);
    s.push_str("sha256:");
    for b in d.iter() {
        let _ = write!(s, "{b:02x}");
    }
    s
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, synced to disk,
/// then renamed over the final name; missing parent folders are created. The toolkit's one
/// writer, [`ftfof_core::fileio::write_atomic`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), PlatformError> {
    write_atomic_with(path, bytes, true)
}

/// [`write_atomic`] with the sync to disk optional. Without it the rename is still atomic for
/// readers (no half-written file under the final name); only durability across a power cut
/// is left to the OS. Trial files are written this way and the manifest, written last, with
/// the sync.
pub fn write_atomic_with(path: &Path, bytes: &[u8], sync: bool) -> Result<(), PlatformError> {
    let opts = if sync {
        WriteOptions::DURABLE
    } else {
        WriteOptions::DURABLE.without_sync()
    };
    Ok(fileio::write_atomic_with(path, bytes, opts)?)
}

/// Writes one trial folder and returns each file's content hash.
pub fn write_recording(
    dir: &Path,
    rec: &Recording,
) -> Result<BTreeMap<String, String>, PlatformError> {
    std::fs::create_dir_all(dir).map_err(|e| PlatformError::io(dir, e))?;
    let mut hashes = BTreeMap::new();
    for (name, bytes) in rec.to_files()? {
        write_atomic_with(&dir.join(name), &bytes, false)?;
        hashes.insert(name.to_string(), content_hash(&bytes));
    }
    Ok(hashes)
}

/// One trial in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestEntry {
    /// Recording id.
    pub id: String,
    /// Folder, relative to the data set.
    pub dir: String,
    /// Set flags (names).
    pub flags: Vec<String>,
    /// File name → "sha256:<hex>".
    pub files: BTreeMap<String, String>,
}

/// `manifest.json` of a data set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Format version of the recordings ("1.0").
    pub format_version: String,
    /// Always "ftfof-dataset".
    pub kind: String,
    /// Writer (crate and simulator version).
    pub created_by: String,
    /// Robot profile.
    pub profile: String,
    /// Surface id.
    pub surface: String,
    /// "virtual" or "real".
    pub platform: String,
    /// Master seed of a virtual data set.
    pub master_seed: Option<u64>,
    /// How flagged trials are treated.
    pub flag_policy: String,
    /// The trials, in order.
    pub trials: Vec<ManifestEntry>,
}

/// What the data-set builder writes about flagged trials.
pub const FLAG_POLICY: &str = "every trial is recorded and written; flags are listed per trial. \
The importer excludes trials flagged no_complete_detachment, photo_switch_not_fired or \
foot_low_when_plate_arrived from the model data set by default (they are not valid force \
measurements) and lists them; pet_overbend and velocity_limit_exceeded are informational.";

impl Manifest {
    /// Writes `manifest.json` into `dir` atomically.
    pub fn write(&self, dir: &Path) -> Result<(), PlatformError> {
        let path = dir.join("manifest.json");
        let mut s = serde_json::to_string_pretty(self).map_err(|e| PlatformError::Json {
            path: path.clone(),
            source: e,
        })?;
        s.push('\n');
        write_atomic(&path, s.as_bytes())
    }
}
