//! The trajectory file: one FTFOF foot trajectory (the 16 control points and the three segment
//! durations) as JSON, written for a selected optimum and read by `ftfof export`.
//!
//! ```json
//! {
//!   "format": "ftfof-trajectory",
//!   "version": 1,
//!   "profile": "MST-M3F",
//!   "control_points_m": [[0.0, 0.0, 0.0], … 16 points [x, y, z] in m, P0..P15 …],
//!   "segment_durations_s": [0.3333333333333333, 0.3333333333333333, 0.3333333333333333],
//!   "decision_m": [… optional: the 12 decision variables in the paper's order, m …]
//! }
//! ```
//!
//! Coordinates are in the trajectory frame (x forward along the wall, y lateral, z out of the
//! wall, m); P0 must be the profile's start point when the file is exported with a profile.
//! Unknown keys are rejected.

use ftfof_core::{
    BezierTrajectory, ControlPoints, DecisionVector, N_CONTROL_POINTS, N_DECISION, Point3,
    SegmentDurations,
};
use serde::{Deserialize, Serialize};

/// The `format` tag of a trajectory file.
pub const TRAJECTORY_FORMAT: &str = "ftfof-trajectory";
/// The schema version this crate reads and writes.
pub const TRAJECTORY_VERSION: u32 = 1;

/// One foot trajectory on disk (see the module docs for the JSON layout).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryFile {
    /// Always `"ftfof-trajectory"`.
    pub format: String,
    /// Schema version (1).
    pub version: u32,
    /// Name of the profile it was made for (informative).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    /// P0..P15, each [x, y, z], m.
    pub control_points_m: Vec<[f64; 3]>,
    /// Durations of the detachment, swing and adhesion segments, s.
    pub segment_durations_s: [f64; 3],
    /// The 12 decision variables in the paper's order, m (informative).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decision_m: Option<[f64; N_DECISION]>,
}

impl TrajectoryFile {
    /// The file for a trajectory (and optionally its decision vector).
    pub fn new(
        trajectory: &BezierTrajectory,
        profile: Option<&str>,
        decision: Option<&DecisionVector>,
    ) -> Self {
        TrajectoryFile {
            format: TRAJECTORY_FORMAT.to_string(),
            version: TRAJECTORY_VERSION,
            profile: profile.map(str::to_string),
            control_points_m: trajectory
                .control_points()
                .0
                .iter()
                .map(|p| [p.x, p.y, p.z])
                .collect(),
            segment_durations_s: trajectory.durations().as_array(),
            decision_m: decision.map(|d| d.0),
        }
    }

    /// Parses and checks a trajectory file's JSON text.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let f: TrajectoryFile = serde_json::from_str(text).map_err(|e| e.to_string())?;
        if f.format != TRAJECTORY_FORMAT {
            return Err(format!(
                "`format` is \"{}\", expected \"{TRAJECTORY_FORMAT}\"",
                f.format
            ));
        }
        if f.version != TRAJECTORY_VERSION {
            return Err(format!(
                "`version` {} is not supported (this build reads version {TRAJECTORY_VERSION})",
                f.version
            ));
        }
        Ok(f)
    }

    /// Reads and checks the trajectory file at `path`; a file over
    /// [`MAX_TEXT_BYTES`](ftfof_core::fileio::MAX_TEXT_BYTES) (a trajectory file is about 2 kB) is
    /// refused before it is read whole. Errors name the file.
    pub fn read(path: &std::path::Path) -> Result<Self, String> {
        let text = ftfof_core::fileio::read_capped_to_string(
            path,
            ftfof_core::fileio::MAX_TEXT_BYTES,
            "a trajectory file",
        )
        .map_err(|e| e.to_string())?;
        Self::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Pretty JSON text with a trailing newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// The trajectory (checks 16 finite control points and positive durations).
    pub fn to_trajectory(&self) -> Result<BezierTrajectory, String> {
        if self.control_points_m.len() != N_CONTROL_POINTS {
            return Err(format!(
                "`control_points_m` needs {N_CONTROL_POINTS} points P0..P15, got {}",
                self.control_points_m.len()
            ));
        }
        let mut pts = [Point3::ZERO; N_CONTROL_POINTS];
        for (i, p) in self.control_points_m.iter().enumerate() {
            if p.iter().any(|v| !v.is_finite()) {
                return Err(format!("`control_points_m`: P{i} = {p:?} is not finite"));
            }
            pts[i] = Point3::new(p[0], p[1], p[2]);
        }
        let [d1, d2, d3] = self.segment_durations_s;
        let durations = SegmentDurations {
            detachment_s: d1,
            swing_s: d2,
            adhesion_s: d3,
        };
        BezierTrajectory::new(ControlPoints(pts), durations)
            .map_err(|e| format!("`segment_durations_s`: {e}"))
    }
}
