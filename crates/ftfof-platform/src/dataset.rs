//! The in-memory data set handed to model training.
//!
//! Per trial: the trajectory (type, control points, decision vector), the model grid with the
//! commanded positions and velocities on it, the resampled F_d and F_p series, scalar features
//! and flags. [`Dataset::inputs_f32`] and [`Dataset::targets_f32`] give the `[N, n_steps, 5]`
//! inputs and `[N, n_steps]` targets of the GRU training library (`ftfof-model`), whose
//! per-step features are `[x, z, vx, vz, phase]` with phase = k/(n − 1)
//! (`ftfof_model::features::FEATURE_NAMES`; the same layout is written here so this crate does
//! not depend on the model crate).

use crate::recording::{Source, TrajectoryType};
use crate::sim::TrialFlags;
use std::fmt::Write as _;

/// Scalar features of one trial (from the full-rate recording).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarFeatures {
    /// max F_d on [0, t_switch + 50 ms], N (f_s1).
    pub max_fd_n: f64,
    /// mean F_d on [0, t_switch], N (f_s2).
    pub mean_fd_n: f64,
    /// max F_p on [t_plate_ready, t_end], N (f_s3 input).
    pub max_fp_n: f64,
    /// f_s7 of the resampled F_d (the F_d'' outlier sum).
    pub fd_jitter_fs7: f64,
    /// max |a| of the IMU, m/s², when the recording has one.
    pub max_abs_accel_mps2: Option<f64>,
    /// max |a| of the IMU during the detachment window [0, t_switch + 50 ms] (the jitter of the
    /// paper's "when the foot was disengaged", without the landing impact), m/s².
    pub max_abs_accel_detachment_mps2: Option<f64>,
    /// max of the body envelope (`fb_mps2`) over the landing window, the grid instants t ≥ T2
    /// (adhesion segment, touchdown and the dwell), m/s²: the measured counterpart of f_b2.
    /// `None` without an IMU or for a curve without phases.
    pub max_abs_accel_landing_mps2: Option<f64>,
    /// Photo switch time, s.
    pub t_switch_s: f64,
    /// Plate-ready time, s.
    pub t_plate_ready_s: f64,
    /// The film's smallest bend radius during the peel, m (the simulator's
    /// `min_film_bend_radius_m`; None for real recordings and for a film that never carried
    /// tension). Compare with the foot's f_c.
    pub min_film_bend_radius_m: Option<f64>,
}

/// One imported trial.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetTrial {
    /// Recording id.
    pub id: String,
    /// Real or virtual.
    pub source: Source,
    /// Trajectory family.
    pub trajectory_type: TrajectoryType,
    /// The 16 control points [x, z], m (Bezier types).
    pub control_points_m: Option<Vec<[f64; 2]>>,
    /// The 12 decision variables, m (Bezier types).
    pub decision_m: Option<Vec<f64>>,
    /// Model grid: n uniform instants over [0, T], s.
    pub t_s: Vec<f64>,
    /// Commanded [x, z] on the grid, m.
    pub position_m: Vec<[f64; 2]>,
    /// Commanded [vx, vz] on the grid, m/s (analytic when the trajectory type allows).
    pub velocity_mps: Vec<[f64; 2]>,
    /// F_d on the grid, N (0 after t_switch + 50 ms).
    pub fd_n: Vec<f64>,
    /// F_p on the grid, N (0 before t_plate_ready).
    pub fp_n: Vec<f64>,
    /// Body-acceleration envelope on the grid, m/s² (per step the largest IMU |a| of the
    /// samples nearest to it: [`crate::import::body_envelope`]); `None` without `imu.csv`.
    pub fb_mps2: Option<Vec<f64>>,
    /// Scalar features.
    pub features: ScalarFeatures,
    /// Flags (from the simulator for virtual data; none known for real data).
    pub flags: TrialFlags,
}

/// Which series to use as the model target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Detachment force F_d(t).
    Detachment,
    /// Pre-pressure F_p(t).
    Prepressure,
    /// Body-acceleration envelope |a_body|(t) (trials with an IMU only: see
    /// [`Dataset::with_body`]).
    Body,
}

/// Number of per-step input features of [`Dataset::inputs_f32`].
pub const N_INPUT_FEATURES: usize = 5;

/// An imported data set.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Samples per trial on the model grid.
    pub n_steps: usize,
    /// The trials, in data-set order.
    pub trials: Vec<DatasetTrial>,
}

impl Dataset {
    /// Number of trials N.
    pub fn len(&self) -> usize {
        self.trials.len()
    }

    /// True when there is no trial.
    pub fn is_empty(&self) -> bool {
        self.trials.is_empty()
    }

    /// Inputs `[N, n_steps, 5]` row-major f32: x, z, vx, vz (SI) and phase k/(n − 1).
    pub fn inputs_f32(&self) -> Vec<f32> {
        let n = self.n_steps;
        let denom = if n > 1 { (n - 1) as f64 } else { 1.0 };
        let mut out = Vec::with_capacity(self.trials.len() * n * N_INPUT_FEATURES);
        for t in &self.trials {
            for k in 0..n {
                let [x, z] = t.position_m[k];
                let [vx, vz] = t.velocity_mps[k];
                out.extend([
                    x as f32,
                    z as f32,
                    vx as f32,
                    vz as f32,
                    (k as f64 / denom) as f32,
                ]);
            }
        }
        out
    }

    /// Targets `[N, n_steps]` row-major f32. For [`Target::Body`] a trial without an IMU gives
    /// no values, so call it on [`Dataset::with_body`]'s subset.
    pub fn targets_f32(&self, target: Target) -> Vec<f32> {
        self.trials
            .iter()
            .flat_map(|t| match target {
                Target::Detachment => t.fd_n.iter(),
                Target::Prepressure => t.fp_n.iter(),
                Target::Body => t.fb_mps2.as_deref().unwrap_or(&[]).iter(),
            })
            .map(|v| *v as f32)
            .collect()
    }

    /// The trials that carry a body-acceleration series (recorded with `imu.csv`), and how many
    /// were left out for having none.
    pub fn with_body(&self) -> (Dataset, usize) {
        let trials: Vec<DatasetTrial> = self
            .trials
            .iter()
            .filter(|t| t.fb_mps2.is_some())
            .cloned()
            .collect();
        let skipped = self.trials.len() - trials.len();
        (
            Dataset {
                n_steps: self.n_steps,
                trials,
            },
            skipped,
        )
    }

    /// The derived series as CSV (long format: one row per trial and grid step):
    /// `trial,k,t_s,x_m,z_m,vx_mps,vz_mps,fd_N,fp_N`.
    pub fn series_csv(&self) -> String {
        let mut s = String::from("trial,k,t_s,x_m,z_m,vx_mps,vz_mps,fd_N,fp_N\n");
        for t in &self.trials {
            for k in 0..t.t_s.len() {
                let _ = writeln!(
                    s,
                    "{},{k},{},{},{},{},{},{},{}",
                    t.id,
                    t.t_s[k],
                    t.position_m[k][0],
                    t.position_m[k][1],
                    t.velocity_mps[k][0],
                    t.velocity_mps[k][1],
                    t.fd_n[k],
                    t.fp_n[k]
                );
            }
        }
        s
    }

    /// The scalar features and flags as CSV, one row per trial.
    pub fn features_csv(&self) -> String {
        let mut s = String::from(
            "trial,type,max_fd_N,mean_fd_N,max_fp_N,fd_jitter_fs7,max_abs_accel_mps2,t_switch_s,t_plate_ready_s,min_film_bend_radius_m,flags\n",
        );
        for t in &self.trials {
            let f = &t.features;
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{}",
                t.id,
                serde_json::to_value(t.trajectory_type)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default(),
                f.max_fd_n,
                f.mean_fd_n,
                f.max_fp_n,
                f.fd_jitter_fs7,
                f.max_abs_accel_mps2
                    .map(|v| v.to_string())
                    .unwrap_or_default(),
                f.t_switch_s,
                f.t_plate_ready_s,
                f.min_film_bend_radius_m
                    .map(|v| v.to_string())
                    .unwrap_or_default(),
                t.flags.names().join(";")
            );
        }
        s
    }
}
