//! Calibration: fitting named `[platform]` parameters of the virtual platform to recordings
//! (real or virtual) in the recording format.
//!
//! * **Parameters.** A free key is a dotted `[platform]` key (`surface.g0_npm`, `foot.a0_m`,
//!   `body.natural_frequency_hz`, …; `surface.adhesion_energy` is an alias of `surface.g0_npm`)
//!   with bounds (defaults from physics-model.md §3.9–3.10, overridable). The optimiser works in
//!   the unit cube: a key whose bounds span a factor of 4 or more is mapped logarithmically, so
//!   that a step means the same *relative* change across the range.
//! * **Model.** Each trial is replayed with its own commanded trajectory (rebuilt from
//!   `meta.json`, or the table of `traj.csv` for custom trajectories), its recorded pre-pressure
//!   and dwell, on the platform with the sensor's *random* parts switched off (no white noise,
//!   bias, drift, delay; cross-talk fixed at the middle of its range; quantisation negligible)
//!   and without the surface heterogeneity field, whose realisation on a real plate is unknown.
//!   The deterministic parts of the sensor chain (the low-pass) stay in.
//! * **Alignment.** The delay of each trial is estimated, never read from the recording's
//!   `simulator` block (a real rig has none): the simulated force is shifted by 0 … 60 ms and
//!   the shift with the least squared error on the F_d window wins, refined by a parabola
//!   through its neighbours. Delays are re-estimated in every loss evaluation of the search,
//!   held fixed within one Jacobian (at the minimising delay the loss's gradient is the
//!   fixed-delay one), and fixed at the optimum for the uncertainty and the figures.
//! * **Loss.** Σ_s w_s · mean((sim − rec)²)/scale_s² over the series s the models use: F_d on
//!   [0, t_switch + 50 ms] and F_p on [t_plate_ready, t_end] (both from the recording's photo
//!   switch and plate events), and the body acceleration where the recording has an IMU, on
//!   [t_plate_ready, t_end] (the landing's ring-down; before it the IMU is the snap's ring-down
//!   and stick-slip on the heterogeneity field, which a mean-field model cannot follow and which
//!   made the loss a staircase of false minima, see `imu_start`).
//!   scale_s is the RMS of the recorded series over the fit trials, so the weights are
//!   dimensionless.
//! * **Optimiser.** Seeded multi-start Levenberg–Marquardt on the residual vector in the unit
//!   cube (`levenberg_marquardt`): forward-difference Jacobian of step [`LM_STEP`], Nielsen's
//!   damping update, the box as an active set. The first start at the preset, the others at
//!   the best points of a Latin hypercube of [`LHS_POINTS_PER_KEY`]·p points evaluated first;
//!   the best end point wins. The loss is a sum of squares, so Gauss–Newton steps use its
//!   structure, where the former Nelder–Mead search crawled along the G0–n valley. Every
//!   evaluation and linearisation can be served from an [`EvalCache`] (the checkpoint of an
//!   interrupted fit), so a resumed fit retraces the interrupted one exactly.
//! * **Uncertainty.** Central-difference Jacobian of the weighted residuals at the optimum (step
//!   [`JACOBIAN_STEP`]), cov = σ²(JᵀJ)⁻¹ with σ² = SSR/(N − p) (by eigen-decomposition, so a
//!   singular JᵀJ gives a flat direction rather than a failure); σ² is inflated by
//!   (1 + ρ)/(1 − ρ) for the lag-1 autocorrelation ρ of the residuals.
//! * **Identifiability.** A key is *not identifiable* when it loads (> 0.3) on a flat
//!   direction, or its |correlation| with another key exceeds [`CORRELATION_LIMIT`]. A direction
//!   is flat when its eigenvalue of JᵀJ is below [`FLAT_EIGEN_RATIO`] of the largest, or when the
//!   [`ProfileCheck`] along it (every direction below [`PROFILE_SUSPECT_RATIO`] of the largest,
//!   and always the weakest) finds the loss rising by less than χ²·σ² over a step of a tenth of
//!   the bounds with the other directions re-fitted. The Jacobian alone was not enough: event
//!   instants on the 1 kHz grid make the residuals jump, and a pair that enters only as a
//!   product (G0·φ_min) came out with correlation −0.89 to −0.91 instead of −1, while the
//!   profile's loss stays within 1e-5 of the optimum.

use crate::error::PlatformError;
use crate::import::{FD_WINDOW_AFTER_SWITCH_S, curve_of};
use crate::params::PlatformParams;
use crate::recording::Recording;
use crate::sim::simulate;
use ftfof_core::Point3;
use ftfof_core::curve::{FootCurve, KinematicState};
use ftfof_profile::Profile;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::path::PathBuf;
use thiserror::Error;

/// Largest delay searched when aligning a trial, s.
pub const MAX_DELAY_S: f64 = 0.060;
/// |correlation| above which two keys are reported as not separately identifiable.
pub const CORRELATION_LIMIT: f64 = 0.95;
/// Eigenvalue ratio (smallest / largest of JᵀJ in the unit cube) below which a direction is flat.
pub const FLAT_EIGEN_RATIO: f64 = 1e-6;
/// Eigenvalue ratio (of JᵀJ in the unit cube) below which a direction also gets the profile
/// check; the weakest direction always gets it.
pub const PROFILE_SUSPECT_RATIO: f64 = 1e-2;
/// Step of the profile check along a weak direction: the most loaded key moves by this much of
/// its unit-cube range (a tenth of its bounds).
pub const PROFILE_STEP: f64 = 0.1;
/// The profile check's threshold on the rise of the loss, in units of σ²: χ²(1 dof) at 95 %.
/// Below it, the data cannot pin the direction down to within [`PROFILE_STEP`] of the range.
pub const PROFILE_CHI2: f64 = 3.84;
/// Finite-difference step of the Jacobian in the unit cube. Not smaller: the snap and the
/// photo-switch instants fall on the 1 kHz grid, so the residuals are piecewise smooth in the
/// parameters with small jumps where an event crosses a sample; a step of 1e-3 caught single
/// jumps (a G0–φ_min pair that enters only as a product came out with correlation −0.91 instead
/// of −1), 1e-2 averages them over a tenfold larger smooth change.
pub const JACOBIAN_STEP: f64 = 1e-2;

/// What can go wrong calibrating.
#[derive(Debug, Error)]
pub enum CalibrationError {
    /// A free key is not a `[platform]` key.
    #[error("`{key}` is not a [platform] key; fittable keys: {known}")]
    UnknownKey {
        /// The key given.
        key: String,
        /// The fittable keys.
        known: String,
    },
    /// A `[platform]` key that exists but cannot be fitted.
    #[error("`{key}` cannot be fitted: {why}")]
    NotFittable {
        /// The key given.
        key: String,
        /// Why.
        why: &'static str,
    },
    /// A `--free` specification could not be parsed.
    #[error("free key `{spec}`: {why}")]
    BadSpec {
        /// The specification.
        spec: String,
        /// What is wrong.
        why: String,
    },
    /// The bounds of a key exclude its start (preset) value.
    #[error(
        "bounds {lower}..{upper} of `{key}` exclude its start (preset) value {start}; widen them"
    )]
    BoundExcludesStart {
        /// The key.
        key: String,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
        /// The start value.
        start: f64,
    },
    /// A key is given twice.
    #[error("free key `{0}` is given twice")]
    Duplicate(String),
    /// A recording does not belong to this calibration (profile, surface, unusable trial).
    #[error("{path}: {why}")]
    Trial {
        /// The trial folder or file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// Too few trials.
    #[error("{0}")]
    TooFewTrials(String),
    /// The platform refused the parameters.
    #[error(transparent)]
    Platform(#[from] PlatformError),
}

/// One entry of the fittable-key table: key, default lower and upper bound, unit.
struct KeyInfo {
    key: &'static str,
    lower: f64,
    upper: f64,
}

/// Fittable keys and their default bounds (physics-model.md §3.9–3.10: the stated ranges where
/// the document gives one, otherwise a factor of about 3 around the default).
const KEYS: &[KeyInfo] = &[
    KeyInfo {
        key: "surface.g0_npm",
        lower: 20.0,
        upper: 120.0,
    },
    KeyInfo {
        key: "surface.preload_saturation_n",
        lower: 0.5,
        upper: 6.0,
    },
    KeyInfo {
        key: "surface.contact_stiffness_npm",
        lower: 4000.0,
        upper: 15000.0,
    },
    KeyInfo {
        key: "surface.friction",
        lower: 0.3,
        upper: 1.2,
    },
    KeyInfo {
        key: "foot.a0_m",
        lower: 0.0005,
        upper: 0.006,
    },
    KeyInfo {
        key: "foot.process_zone_m",
        lower: 0.0005,
        upper: 0.005,
    },
    KeyInfo {
        key: "foot.ea_n",
        lower: 5.0e3,
        upper: 8.0e4,
    },
    KeyInfo {
        key: "foot.bending_stiffness_nm",
        lower: 1.0e-3,
        upper: 2.0e-2,
    },
    KeyInfo {
        key: "foot.rate_v_star_mps",
        lower: 0.003,
        upper: 0.3,
    },
    KeyInfo {
        key: "foot.rate_exponent",
        lower: 0.1,
        upper: 0.8,
    },
    KeyInfo {
        key: "foot.beta_theta",
        lower: 0.0,
        upper: 1.0,
    },
    KeyInfo {
        key: "foot.mode_mix",
        lower: 0.0,
        upper: 10.0,
    },
    KeyInfo {
        key: "foot.phi_min",
        lower: 0.05,
        upper: 0.9,
    },
    KeyInfo {
        key: "foot.k_leg_npm",
        lower: 500.0,
        upper: 8000.0,
    },
    KeyInfo {
        key: "foot.m_leg_kg",
        lower: 0.05,
        upper: 1.0,
    },
    KeyInfo {
        key: "foot.servo_damping_ratio",
        lower: 0.05,
        upper: 1.0,
    },
    KeyInfo {
        key: "foot.k_foot_npm",
        lower: 100.0,
        upper: 2000.0,
    },
    KeyInfo {
        key: "foot.kappa",
        lower: 0.0,
        upper: 1.0,
    },
    KeyInfo {
        key: "foot.pad_width_m",
        lower: 0.01,
        upper: 0.04,
    },
    KeyInfo {
        key: "foot.release_sag_m",
        lower: 0.0,
        upper: 0.005,
    },
    KeyInfo {
        key: "body.modal_mass_kg",
        lower: 0.005,
        upper: 0.2,
    },
    KeyInfo {
        key: "body.natural_frequency_hz",
        lower: 30.0,
        upper: 300.0,
    },
    KeyInfo {
        key: "body.damping_ratio",
        lower: 0.005,
        upper: 0.3,
    },
    KeyInfo {
        key: "body.inertial_fraction",
        lower: 0.0,
        upper: 0.5,
    },
    KeyInfo {
        key: "sensor.lowpass_hz",
        lower: 50.0,
        upper: 500.0,
    },
    KeyInfo {
        key: "sensor.imu_lowpass_hz",
        lower: 50.0,
        upper: 500.0,
    },
    KeyInfo {
        key: "module_latency_s",
        lower: 0.0,
        upper: 0.1,
    },
    KeyInfo {
        key: "module_speed_mps",
        lower: 0.3,
        upper: 3.0,
    },
    KeyInfo {
        key: "switch_height_m",
        lower: 0.0005,
        upper: 0.005,
    },
];

/// `[platform]` keys that exist but are not fitted, and why.
const NOT_FITTABLE: &[(&str, &str)] = &[
    (
        "sensor.noise_n",
        "a noise property: the fit compares noise-free simulations with the recordings",
    ),
    (
        "sensor.quantisation_n",
        "a noise property: the fit compares noise-free simulations with the recordings",
    ),
    (
        "sensor.bias_sd_n",
        "a noise property: the fit compares noise-free simulations with the recordings",
    ),
    (
        "sensor.drift_max_nps",
        "a noise property: the fit compares noise-free simulations with the recordings",
    ),
    (
        "sensor.imu_noise_mps2",
        "a noise property: the fit compares noise-free simulations with the recordings",
    ),
    (
        "sensor.delay_min_s",
        "the delay is estimated per trial by aligning the series (reported in fit.json)",
    ),
    (
        "sensor.delay_max_s",
        "the delay is estimated per trial by aligning the series (reported in fit.json)",
    ),
    (
        "sensor.range_n",
        "metadata only; it does not change the simulated series",
    ),
    (
        "surface.heterogeneity",
        "its per-plate random field is unknown; the fit uses the mean field",
    ),
    ("surface.roughness_ra_um", "metadata only"),
    ("surface.material", "metadata only"),
    (
        "foot.pad_dir",
        "a discrete choice (+1 or -1), not a continuous parameter",
    ),
    (
        "foot.film_thickness_m",
        "metadata only; the film enters through ea_n and bending_stiffness_nm",
    ),
    ("foot_preset", "a preset name; fit its numbers instead"),
    (
        "dwell_s",
        "taken from each recording's meta.json (preload.dwell_s)",
    ),
];

/// The canonical name of a key (aliases resolved, `surface.custom.x` → `surface.x`).
pub fn canonical_key(key: &str) -> String {
    let k = key.trim();
    let k = k.strip_prefix("platform.").unwrap_or(k);
    let k = k.replace("surface.custom.", "surface.");
    match k.as_str() {
        "surface.adhesion_energy" | "surface.g0" => "surface.g0_npm".into(),
        _ => k,
    }
}

/// The fittable keys, comma separated (for messages and `--help`).
pub fn fittable_keys() -> String {
    KEYS.iter().map(|k| k.key).collect::<Vec<_>>().join(", ")
}

/// The value slot of a fittable key in the parameters.
fn slot<'a>(p: &'a mut PlatformParams, key: &str) -> Option<&'a mut f64> {
    Some(match key {
        "surface.g0_npm" => &mut p.surface.g0_npm,
        "surface.preload_saturation_n" => &mut p.surface.preload_saturation_n,
        "surface.contact_stiffness_npm" => &mut p.surface.contact_stiffness_npm,
        "surface.friction" => &mut p.surface.friction,
        "foot.a0_m" => &mut p.foot.a0_m,
        "foot.process_zone_m" => &mut p.foot.process_zone_m,
        "foot.ea_n" => &mut p.foot.ea_n,
        "foot.bending_stiffness_nm" => &mut p.foot.bending_stiffness_nm,
        "foot.rate_v_star_mps" => &mut p.foot.rate_v_star_mps,
        "foot.rate_exponent" => &mut p.foot.rate_exponent,
        "foot.beta_theta" => &mut p.foot.beta_theta,
        "foot.mode_mix" => &mut p.foot.mode_mix,
        "foot.phi_min" => &mut p.foot.phi_min,
        "foot.k_leg_npm" => &mut p.foot.k_leg_npm,
        "foot.m_leg_kg" => &mut p.foot.m_leg_kg,
        "foot.servo_damping_ratio" => &mut p.foot.servo_damping_ratio,
        "foot.k_foot_npm" => p.foot.k_foot_npm.as_mut()?,
        "foot.kappa" => &mut p.foot.kappa,
        "foot.pad_width_m" => &mut p.foot.pad_width_m,
        "foot.release_sag_m" => &mut p.foot.release_sag_m,
        "body.modal_mass_kg" => &mut p.body.modal_mass_kg,
        "body.natural_frequency_hz" => &mut p.body.natural_frequency_hz,
        "body.damping_ratio" => &mut p.body.damping_ratio,
        "body.inertial_fraction" => &mut p.body.inertial_fraction,
        "sensor.lowpass_hz" => &mut p.sensor.lowpass_hz,
        "sensor.imu_lowpass_hz" => &mut p.sensor.imu_lowpass_hz,
        "module_latency_s" => &mut p.module_latency_s,
        "module_speed_mps" => &mut p.module_speed_mps,
        "switch_height_m" => &mut p.switch_height_m,
        _ => return None,
    })
}

/// Reads a fittable key's value from the parameters (None if the foot has no such part, e.g.
/// `foot.k_foot_npm` on MST-M3F).
pub fn get_value(p: &PlatformParams, key: &str) -> Option<f64> {
    let mut q = p.clone();
    slot(&mut q, key).map(|v| *v)
}

/// Sets a fittable key's value.
pub fn set_value(p: &mut PlatformParams, key: &str, value: f64) -> Result<(), CalibrationError> {
    match slot(p, key) {
        Some(v) => {
            *v = value;
            Ok(())
        }
        None => Err(CalibrationError::NotFittable {
            key: key.into(),
            why: "this foot has no such part (e.g. k_foot_npm without a foot spring)",
        }),
    }
}

/// A free key with its bounds, as the user asked for it (`key` or `key=lo..hi`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FreeKey {
    /// Canonical dotted `[platform]` key.
    pub key: String,
    /// Lower bound (SI units of the key).
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Whether the optimiser moves on a logarithmic scale (bounds spanning a factor ≥ 4).
    pub log_scale: bool,
}

impl FreeKey {
    /// Parses `key` or `key=lo..hi`; checks that the key is fittable and the bounds are sane.
    pub fn parse(spec: &str) -> Result<Self, CalibrationError> {
        let (name, bounds) = match spec.split_once('=') {
            Some((k, b)) => (k, Some(b)),
            None => (spec, None),
        };
        let key = canonical_key(name);
        let Some(info) = KEYS.iter().find(|k| k.key == key) else {
            if let Some((_, why)) = NOT_FITTABLE.iter().find(|(k, _)| *k == key) {
                return Err(CalibrationError::NotFittable { key, why });
            }
            return Err(CalibrationError::UnknownKey {
                key: name.trim().into(),
                known: fittable_keys(),
            });
        };
        let (lower, upper) = match bounds {
            None => (info.lower, info.upper),
            Some(b) => {
                let (lo, hi) = b
                    .split_once("..")
                    .ok_or_else(|| CalibrationError::BadSpec {
                        spec: spec.into(),
                        why: "bounds are written `lo..hi`, e.g. surface.g0_npm=20..120".into(),
                    })?;
                let num = |s: &str| {
                    s.trim()
                        .parse::<f64>()
                        .map_err(|e| CalibrationError::BadSpec {
                            spec: spec.into(),
                            why: format!("`{}` is not a number: {e}", s.trim()),
                        })
                };
                (num(lo)?, num(hi)?)
            }
        };
        if !(lower.is_finite() && upper.is_finite() && lower < upper) {
            return Err(CalibrationError::BadSpec {
                spec: spec.into(),
                why: format!("bounds must be finite with lower < upper, got {lower}..{upper}"),
            });
        }
        if lower < 0.0 {
            return Err(CalibrationError::BadSpec {
                spec: spec.into(),
                why: "every fittable parameter is non-negative; the lower bound must be >= 0"
                    .into(),
            });
        }
        Ok(FreeKey {
            key,
            lower,
            upper,
            log_scale: lower > 0.0 && upper / lower >= 4.0,
        })
    }

    /// Physical value at the unit-cube coordinate u ∈ [0, 1].
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log_scale {
            (self.lower.ln() + u * (self.upper.ln() - self.lower.ln())).exp()
        } else {
            self.lower + u * (self.upper - self.lower)
        }
    }

    /// Unit-cube coordinate of a physical value.
    pub fn unit(&self, v: f64) -> f64 {
        if self.log_scale {
            (v.ln() - self.lower.ln()) / (self.upper.ln() - self.lower.ln())
        } else {
            (v - self.lower) / (self.upper - self.lower)
        }
    }

    /// dθ/du at u (for turning unit-cube covariances into physical ones).
    fn derivative(&self, u: f64) -> f64 {
        if self.log_scale {
            self.value(u) * (self.upper.ln() - self.lower.ln())
        } else {
            self.upper - self.lower
        }
    }
}

/// A commanded trajectory given only as a table (a custom `traj.csv`): linear interpolation of
/// position, central differences for velocity and acceleration. Enough for replay: the
/// platform only needs the commanded state at its own sample instants, which are the table's.
struct TabulatedCurve {
    t: Vec<f64>,
    x: Vec<f64>,
    z: Vec<f64>,
}

impl TabulatedCurve {
    fn at(&self, v: &[f64], t: f64) -> f64 {
        let n = self.t.len();
        if t <= self.t[0] {
            return v[0];
        }
        if t >= self.t[n - 1] {
            return v[n - 1];
        }
        let j = self.t.partition_point(|&s| s <= t).max(1) - 1;
        let f = (t - self.t[j]) / (self.t[j + 1] - self.t[j]);
        v[j] + f * (v[j + 1] - v[j])
    }
}

impl FootCurve for TabulatedCurve {
    fn duration(&self) -> f64 {
        self.t[self.t.len() - 1] - self.t[0]
    }
    fn state(&self, t: f64) -> KinematicState {
        let h = (self.t[1] - self.t[0]).max(1e-6);
        let p = |t: f64| Point3::new(self.at(&self.x, t), 0.0, self.at(&self.z, t));
        let (a, b, c) = (p(t - h), p(t), p(t + h));
        KinematicState {
            position: b,
            velocity: Point3::new((c.x - a.x) / (2.0 * h), 0.0, (c.z - a.z) / (2.0 * h)),
            acceleration: Point3::new(
                (c.x - 2.0 * b.x + a.x) / (h * h),
                0.0,
                (c.z - 2.0 * b.z + a.z) / (h * h),
            ),
        }
    }
}

/// One trial prepared for calibration: the commanded trajectory, the recorded series (tare
/// removed) and the recorded events that define the windows.
pub struct CalTrial {
    /// Trial id (the recording id).
    pub id: String,
    /// Its folder (for messages and the residual table).
    pub path: PathBuf,
    curve: Box<dyn FootCurve + Send + Sync>,
    /// Sample period of the force series, s.
    pub dt_s: f64,
    /// Recorded normal force minus tare, N (+ = pull).
    pub fz_n: Vec<f64>,
    /// Recorded body acceleration along z, m/s², when the recording has an IMU.
    pub az_mps2: Option<Vec<f64>>,
    /// Photo switch (first sample at 1), s.
    pub t_switch_s: f64,
    /// Plate ready at the landing point, s.
    pub t_plate_ready_s: f64,
    /// Recorded pre-pressure target a, N.
    pub preload_n: f64,
    /// Recorded dwell, s.
    pub dwell_s: f64,
    /// Recorded summary figures.
    pub recorded: Summary,
}

/// Summary figures of one trial (recorded or simulated).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// max F_d on [0, t_switch + 50 ms], N.
    pub max_fd_n: f64,
    /// max F_p on [t_plate_ready, t_end], N.
    pub max_fp_n: f64,
    /// max |body acceleration| over the trial, m/s² (None without an IMU).
    pub max_jitter_mps2: Option<f64>,
    /// Photo-switch (detachment) time, s (None if it never fired).
    pub t_detach_s: Option<f64>,
}

impl CalTrial {
    /// Prepares a validated recording. `profile_name` and `surface` are what the calibration is
    /// for; a recording of another profile or surface is an error naming its folder.
    pub fn from_recording(
        rec: &Recording,
        path: PathBuf,
        profile_name: &str,
        surface: &str,
    ) -> Result<Self, CalibrationError> {
        let err = |why: String| CalibrationError::Trial {
            path: path.clone(),
            why,
        };
        let meta = &rec.meta;
        if !meta.robot.profile.eq_ignore_ascii_case(profile_name) {
            return Err(err(format!(
                "meta.json: recorded with profile `{}`, but the calibration is for `{profile_name}`",
                meta.robot.profile
            )));
        }
        if !meta.plate.surface_id.eq_ignore_ascii_case(surface) {
            return Err(err(format!(
                "meta.json: recorded on surface `{}`, but the calibration is for `{surface}` (one calibration per surface; pass --surface)",
                meta.plate.surface_id
            )));
        }
        let f = &rec.force;
        if f.t_s.len() < 20 {
            return Err(err("force.csv: fewer than 20 samples".into()));
        }
        let dt = (f.t_s[f.t_s.len() - 1] - f.t_s[0]) / (f.t_s.len() - 1) as f64;
        let tare = meta.sensor.tare_n[2];
        let fz: Vec<f64> = f.fz_n.iter().map(|v| v - tare).collect();
        let i_sw = f.photo_switch.iter().position(|v| *v == 1).ok_or_else(|| {
            err("force.csv: the photo switch never fires (the pad did not detach); such a trial has no F_d window".into())
        })?;
        let t_switch = f.t_s[i_sw];
        let t_ready = match meta.events.t_plate_ready {
            Some(t) => t,
            None => {
                let last = f.module_pos_m[f.module_pos_m.len() - 1];
                let i = (i_sw..f.t_s.len())
                    .find(|&i| (f.module_pos_m[i] - last).abs() <= 1e-4)
                    .ok_or_else(|| err("force.csv: cannot find when the plate was ready".into()))?;
                f.t_s[i]
            }
        };
        let curve: Box<dyn FootCurve + Send + Sync> =
            match curve_of(meta).map_err(|e| err(e.to_string()))? {
                Some(c) => c,
                None => {
                    let t = &rec.traj;
                    if t.t_s.len() < 10 {
                        return Err(err("traj.csv: fewer than 10 rows".into()));
                    }
                    // The table's own time axis starts at 0 in the format; shift defensively.
                    let t0 = t.t_s[0];
                    let n = ((meta.trajectory.duration_s - 0.0) / dt).round() as usize + 1;
                    let n = n.min(t.t_s.len());
                    Box::new(TabulatedCurve {
                        t: t.t_s[..n].iter().map(|s| s - t0).collect(),
                        x: t.x_cmd_m[..n].to_vec(),
                        z: t.z_cmd_m[..n].to_vec(),
                    })
                }
            };
        let az = rec.imu.as_ref().map(|imu| imu.accel_mps2[2].clone());
        let jitter = rec.imu.as_ref().map(|imu| {
            let [ax, ay, az] = &imu.accel_mps2;
            (0..imu.t_s.len())
                .map(|i| (ax[i] * ax[i] + ay[i] * ay[i] + az[i] * az[i]).sqrt())
                .fold(0.0, f64::max)
        });
        let recorded = summarise(&f.t_s, &fz, jitter, Some(t_switch), t_switch, t_ready);
        Ok(CalTrial {
            id: meta.recording_id.clone(),
            path,
            curve,
            dt_s: dt,
            fz_n: fz,
            az_mps2: az,
            t_switch_s: t_switch,
            t_plate_ready_s: t_ready,
            preload_n: meta.preload.target_n,
            dwell_s: meta.preload.dwell_s,
            recorded,
        })
    }
}

/// A target value with its tolerance (the residual is (simulated − value) / tolerance).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tolerance {
    /// Target value (SI).
    pub value: f64,
    /// Tolerance (SI, > 0).
    pub tol: f64,
}

/// A summary target for figures published without series (e.g. a paper's table): one
/// trajectory and any of max F_d, max F_p, max body jitter and detachment height.
pub struct SummaryTarget {
    /// Where it comes from, e.g. `targets.csv:3` (for messages and the output).
    pub source: String,
    /// The trajectory's name (its file).
    pub trajectory: String,
    /// The commanded trajectory.
    pub curve: Box<dyn FootCurve + Send + Sync>,
    /// max F_d, N.
    pub max_fd_n: Option<Tolerance>,
    /// max F_p, N.
    pub max_fp_n: Option<Tolerance>,
    /// max |body acceleration|, m/s².
    pub max_jitter_mps2: Option<Tolerance>,
    /// Commanded foot height at detachment, m.
    pub detach_height_m: Option<Tolerance>,
}

impl SummaryTarget {
    fn figures(&self) -> [(&'static str, Option<Tolerance>); 4] {
        [
            ("max_fd_n", self.max_fd_n),
            ("max_fp_n", self.max_fp_n),
            ("max_jitter_mps2", self.max_jitter_mps2),
            ("detach_height_m", self.detach_height_m),
        ]
    }
}

/// The simulated value of a target figure (noise-free, no delay; None when the trial does not
/// detach and the figure needs it).
fn target_figure(sim: &Simmed, name: &str) -> Option<f64> {
    let t = |i: usize| i as f64 * sim.dt;
    match name {
        "max_fd_n" => {
            let end = sim.t_switch? + FD_WINDOW_AFTER_SWITCH_S;
            Some(
                (0..sim.fz.len())
                    .filter(|&i| t(i) <= end)
                    .map(|i| sim.fz[i])
                    .fold(f64::NEG_INFINITY, f64::max),
            )
        }
        "max_fp_n" => {
            let start = sim.t_plate_ready?;
            Some(
                (0..sim.fz.len())
                    .filter(|&i| t(i) >= start)
                    .map(|i| -sim.fz[i])
                    .fold(f64::NEG_INFINITY, f64::max),
            )
        }
        "max_jitter_mps2" => Some(sim.az.iter().map(|v| v.abs()).fold(0.0, f64::max)),
        _ => sim.z_detach,
    }
}

/// Residual (in tolerances) of a target figure the simulation cannot produce (no detachment):
/// large, so the optimiser leaves such parameters, but finite, so it can still compare them.
const MISSING_FIGURE_RESIDUAL: f64 = 10.0;

/// One target figure at the optimum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetFit {
    /// `file:row` of the target.
    pub source: String,
    /// Trajectory.
    pub trajectory: String,
    /// Figure name.
    pub figure: &'static str,
    /// Target value.
    pub target: f64,
    /// Tolerance.
    pub tol: f64,
    /// Simulated value (None: the trial does not detach).
    pub simulated: Option<f64>,
    /// Whether |simulated − target| ≤ tolerance.
    pub within: bool,
}

fn summarise(
    t: &[f64],
    fz: &[f64],
    jitter: Option<f64>,
    t_detach: Option<f64>,
    t_switch: f64,
    t_ready: f64,
) -> Summary {
    let mut max_fd = f64::NEG_INFINITY;
    let mut max_fp = f64::NEG_INFINITY;
    for (i, &ti) in t.iter().enumerate().take(fz.len()) {
        if ti <= t_switch + FD_WINDOW_AFTER_SWITCH_S {
            max_fd = max_fd.max(fz[i]);
        }
        if ti >= t_ready {
            max_fp = max_fp.max(-fz[i]);
        }
    }
    Summary {
        max_fd_n: max_fd,
        max_fp_n: max_fp,
        max_jitter_mps2: jitter,
        t_detach_s: t_detach,
    }
}

/// Weights of the loss's series (dimensionless; each series is first divided by its RMS).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Weights {
    /// F_d window.
    pub fd: f64,
    /// F_p window.
    pub fp: f64,
    /// Body acceleration (IMU), where recorded.
    pub imu: f64,
    /// Summary targets (`--targets`), all figures together.
    pub targets: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            fd: 1.0,
            fp: 1.0,
            imu: 0.1,
            targets: 1.0,
        }
    }
}

/// Options of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Free keys and bounds.
    pub free: Vec<FreeKey>,
    /// Loss weights.
    pub weights: Weights,
    /// Seed of the random starts and the holdout split.
    pub seed: u64,
    /// Number of starts (the first is the preset).
    pub starts: usize,
    /// Loss evaluations per start (a Jacobian of the Levenberg–Marquardt search counts as
    /// p + 1, p the free keys: it simulates every trial that often).
    pub max_evals_per_start: usize,
    /// Fraction of trials held out of the fit (0 = none).
    pub holdout: f64,
    /// Worker threads for the trials of one evaluation.
    pub threads: usize,
}

/// Progress of the optimiser, passed to the callback after every loss evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Evaluations so far.
    pub evals: usize,
    /// Upper bound on the evaluations of the whole fit.
    pub max_evals: usize,
    /// Best loss so far.
    pub best_loss: f64,
    /// Current start (0-based; 0 is the start at the preset).
    pub start: usize,
}

/// The fit of one key.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyFit {
    /// Canonical key.
    pub key: String,
    /// Start (preset) value.
    pub start: f64,
    /// Fitted value.
    pub fitted: f64,
    /// Bounds.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Whether the fitted value is at a bound (within 0.1 % of the range in the unit cube).
    pub at_bound: bool,
    /// Standard error from the local Jacobian (None when the key is not identifiable).
    pub std_error: Option<f64>,
    /// Whether the data identify this key.
    pub identifiable: bool,
    /// Why not, when not.
    pub why_not: Option<String>,
}

/// A profile-likelihood check along a weak eigen-direction of JᵀJ: the point moves from the
/// optimum along the direction by [`PROFILE_STEP`] (of the most loaded key's range), the other,
/// well-determined directions are re-fitted by Gauss–Newton steps, and the rise of the loss is
/// compared with χ²·σ². A direction whose loss rises less than that, on either side, is flat:
/// the data cannot tell the combination of keys along it apart within a tenth of the bounds.
/// Unlike the local Jacobian this looks at the loss itself over a finite step, so jumps of
/// the residuals at sample-grid events do not fake curvature.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProfileCheck {
    /// The direction in the unit cube (unit vector, keys in order).
    pub direction: Vec<f64>,
    /// Its eigenvalue of JᵀJ.
    pub eigenvalue: f64,
    /// Rise of the loss (Σr²) at the step on the + and − side (None where the box left no room).
    pub rise: [Option<f64>; 2],
    /// χ²·σ²: a rise below it is within what the noise explains.
    pub threshold: f64,
    /// Whether the direction is flat.
    pub flat: bool,
}

/// Per trial and series: the residual figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeriesResidual {
    /// "fd", "fp" or "imu".
    pub series: &'static str,
    /// Samples compared.
    pub n: usize,
    /// RMS of sim − rec (N or m/s²).
    pub rms: f64,
    /// Largest |sim − rec|.
    pub max_abs: f64,
}

/// Per trial: split, delay, residuals, summary figures recorded vs simulated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialFit {
    /// Trial id.
    pub id: String,
    /// Folder.
    pub path: PathBuf,
    /// "fit" or "holdout".
    pub split: &'static str,
    /// Estimated delay, s.
    pub delay_s: f64,
    /// Residuals per series.
    pub residuals: Vec<SeriesResidual>,
    /// Recorded summary.
    pub recorded: Summary,
    /// Simulated summary (fitted parameters, noise-free).
    pub simulated: Summary,
}

/// Recorded and simulated series of one trial, for plots.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSeries {
    /// Trial id.
    pub id: String,
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Recorded F_z (tare removed), N.
    pub recorded_fz_n: Vec<f64>,
    /// Simulated F_z, delayed by the estimate, N.
    pub simulated_fz_n: Vec<f64>,
}

/// Error of the summary figures on a set of trials.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SummaryErrors {
    /// Trials.
    pub trials: usize,
    /// RMS of the normalised residuals (√(loss)).
    pub rms_normalised: f64,
    /// Mean |relative error| of max F_d.
    pub max_fd_rel: f64,
    /// Largest |relative error| of max F_d.
    pub max_fd_rel_worst: f64,
    /// Mean |relative error| of max F_p.
    pub max_fp_rel: f64,
    /// Mean |relative error| of max body jitter (None without IMU).
    pub jitter_rel: Option<f64>,
    /// Largest |relative error| of max body jitter.
    pub jitter_rel_worst: Option<f64>,
    /// Mean |error| of the detachment time, s (trials that detach in both).
    pub t_detach_abs_s: Option<f64>,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// Optimiser description.
    pub optimiser: String,
    /// Per key.
    pub keys: Vec<KeyFit>,
    /// Correlation matrix of the keys (row-major, in `keys` order; NaN where undefined).
    pub correlation: Vec<Vec<f64>>,
    /// Eigenvalues of JᵀJ in the unit cube, ascending.
    pub eigenvalues: Vec<f64>,
    /// Profile checks along the weak eigen-directions (see [`ProfileCheck`]).
    pub profile_checks: Vec<ProfileCheck>,
    /// Loss at the start (preset) on the fit trials.
    pub start_loss: f64,
    /// Loss at the optimum on the fit trials.
    pub fit_loss: f64,
    /// Loss at the optimum on the held-out trials.
    pub holdout_loss: Option<f64>,
    /// Summary errors on the fit trials.
    pub fit_errors: SummaryErrors,
    /// Summary errors on the held-out trials.
    pub holdout_errors: Option<SummaryErrors>,
    /// A warning when the held-out error is much worse than the fit error.
    pub holdout_warning: Option<String>,
    /// Loss evaluations.
    pub evals: usize,
    /// Whether the fit was interrupted (the best point so far is reported).
    pub interrupted: bool,
    /// Per trial.
    pub trials: Vec<TrialFit>,
    /// Series of the first few trials, for plots.
    pub series: Vec<TrialSeries>,
    /// Summary targets at the optimum.
    pub targets: Vec<TargetFit>,
    /// Fitted values in key order.
    pub values: Vec<f64>,
    /// Loss weights used.
    pub weights: Weights,
}

/// Base parameters of a trial: the profile's, its surface, the recorded pre-pressure and dwell.
fn trial_params(base: &PlatformParams, t: &CalTrial) -> PlatformParams {
    let mut p = base.clone();
    p.preload_n = t.preload_n;
    p.dwell_s = t.dwell_s;
    p.sensor.sample_rate_hz = 1.0 / t.dt_s;
    p
}

/// The noise-free model platform: sensor noise, bias, drift and delay off, cross-talk fixed at
/// the middle of its range, quantisation 1 µN, no heterogeneity field.
pub fn noise_free(p: &PlatformParams) -> PlatformParams {
    let mut q = p.clone();
    let s = &mut q.sensor;
    s.noise_n = 0.0;
    s.bias_sd_n = 0.0;
    s.drift_max_nps = 0.0;
    s.delay_range_s = [0.0, 0.0];
    let c = 0.5 * (s.crosstalk_range[0] + s.crosstalk_range[1]);
    s.crosstalk_range = [c, c];
    // 1 µN and 1 µm/s²: negligible against the 5 mN step and the noise, and an exact decimal
    // step for the platform's quantiser (a step far below 1e-9 would round every reading to 0).
    s.quantisation_n = 1e-6;
    s.imu_noise_mps2 = 0.0;
    s.imu_quantisation_mps2 = 1e-6;
    q.surface.heterogeneity = 0.0;
    q
}

/// A simulated trial, noise-free.
struct Simmed {
    fz: Vec<f64>,
    az: Vec<f64>,
    t_switch: Option<f64>,
    t_plate_ready: Option<f64>,
    /// Commanded foot height at the true detachment, m.
    z_detach: Option<f64>,
    dt: f64,
}

fn run_trial(p: &PlatformParams, t: &CalTrial) -> Option<Simmed> {
    run_curve(p, t.curve.as_ref())
}

fn run_curve(p: &PlatformParams, curve: &dyn FootCurve) -> Option<Simmed> {
    let sim = simulate(curve, p, 0).ok()?;
    let t_switch = sim
        .photo_switch
        .iter()
        .position(|v| *v == 1)
        .map(|i| sim.t_s[i]);
    let z_detach = sim.events.t_detach.map(|td| {
        let i = ((td / sim.dt_s).round() as usize).min(sim.z_cmd_m.len() - 1);
        sim.z_cmd_m[i]
    });
    Some(Simmed {
        fz: sim.fz_n,
        az: sim.accel_mps2[2].clone(),
        t_switch,
        t_plate_ready: sim.events.t_plate_ready,
        z_detach,
        dt: sim.dt_s,
    })
}

/// `x` delayed by `d` samples (fractional, linear interpolation; held at the first value).
fn delayed(x: &[f64], d: f64, i: usize) -> f64 {
    let src = i as f64 - d;
    if src <= 0.0 {
        return x[0];
    }
    let j = src.floor() as usize;
    let f = src - j as f64;
    if j + 1 < x.len() {
        x[j] + f * (x[j + 1] - x[j])
    } else {
        x[x.len() - 1]
    }
}

/// The least-squares shift (in samples) of `sim` against `rec` over the samples `range`:
/// integer shifts `lo..=hi`, then a parabola through the best and its neighbours.
fn best_shift(sim: &[f64], rec: &[f64], range: std::ops::Range<usize>, lo: i64, hi: i64) -> f64 {
    let sse = |lag: f64| -> f64 {
        range
            .clone()
            .map(|i| {
                let r = delayed(sim, lag, i) - rec[i];
                r * r
            })
            .sum()
    };
    let costs: Vec<f64> = (lo..=hi).map(|l| sse(l as f64)).collect();
    let (best, _) =
        costs.iter().enumerate().fold(
            (0, f64::INFINITY),
            |acc, (i, &c)| if c < acc.1 { (i, c) } else { acc },
        );
    let mut lag = (lo + best as i64) as f64;
    if best > 0 && best + 1 < costs.len() {
        let (a, b, c) = (costs[best - 1], costs[best], costs[best + 1]);
        let den = a - 2.0 * b + c;
        if den > 0.0 {
            lag += (0.5 * (a - c) / den).clamp(-0.5, 0.5);
        }
    }
    lag
}

/// Estimates the delay (s) of the recorded force against the simulated one: least squares over
/// integer shifts 0 … [`MAX_DELAY_S`] on the F_d window from 150 ms before the recorded peak,
/// then a parabola through the best and its neighbours.
fn estimate_delay(t: &CalTrial, sim: &Simmed) -> f64 {
    let n = t.fz_n.len().min(sim.fz.len());
    let end = ((t.t_switch_s + FD_WINDOW_AFTER_SWITCH_S) / t.dt_s).ceil() as usize;
    let end = end.min(n);
    // Only the samples around the recorded peak decide the alignment (the flat parts before
    // and after carry no timing information and would cost most of the time).
    let peak = (0..end)
        .max_by(|&a, &b| t.fz_n[a].total_cmp(&t.fz_n[b]))
        .unwrap_or(0);
    let start = peak.saturating_sub((0.150 / t.dt_s) as usize);
    let max_lag = (MAX_DELAY_S / t.dt_s).round() as i64;
    best_shift(&sim.fz, &t.fz_n, start..end, 0, max_lag) * t.dt_s
}

/// Which samples of a trial each series compares.
fn windows(t: &CalTrial, n: usize) -> (usize, usize) {
    let fd_end = (((t.t_switch_s + FD_WINDOW_AFTER_SWITCH_S) / t.dt_s).floor() as usize + 1).min(n);
    let fp_start = ((t.t_plate_ready_s / t.dt_s).ceil() as usize).min(n);
    (fd_end, fp_start)
}

/// First sample of a trial's IMU window: the plate ready at the landing point (t_plate_ready),
/// to the end. Before it, the body acceleration is the snap's ring-down and the peel's
/// stick-slip on the surface's heterogeneity field, whose instants and shapes a mean-field
/// model cannot reproduce: a trial's IMU residual there jumps by an order of magnitude when
/// the model's snap crosses the recorded one (one trial's went 0.115 → 0.070 → 0.0085 for G0 =
/// 64.0, 64.4, 66.8 N/m), which made the loss in G0, n and a0 a staircase of false minima. The
/// landing's ring-down is on the commanded clock and identifies the body mode (f_n, ζ_b)
/// smoothly. The jitter *peak* of the whole trial is still reported among the summary figures.
fn imu_start(t: &CalTrial, n: usize) -> usize {
    ((t.t_plate_ready_s / t.dt_s).ceil() as usize).min(n)
}

/// Series scales: RMS of the recorded series over `idx` (floored so that an all-zero series
/// cannot divide by zero).
fn scales(trials: &[CalTrial], idx: &[usize]) -> [f64; 3] {
    let mut acc = [(0.0, 0usize); 3];
    for &k in idx {
        let t = &trials[k];
        let n = t.fz_n.len();
        let (fd_end, fp_start) = windows(t, n);
        for v in &t.fz_n[..fd_end] {
            acc[0].0 += v * v;
            acc[0].1 += 1;
        }
        for v in &t.fz_n[fp_start..] {
            acc[1].0 += v * v;
            acc[1].1 += 1;
        }
        if let Some(az) = &t.az_mps2 {
            for v in &az[imu_start(t, az.len())..] {
                acc[2].0 += v * v;
                acc[2].1 += 1;
            }
        }
    }
    acc.map(|(s, n)| {
        if n == 0 {
            1.0
        } else {
            (s / n as f64).sqrt().max(1e-3)
        }
    })
}

/// The problem: trials, base parameters, free keys, delays, scales.
struct Problem<'a> {
    trials: &'a [CalTrial],
    targets: &'a [SummaryTarget],
    target_base: PlatformParams,
    base: Vec<PlatformParams>,
    free: &'a [FreeKey],
    weights: Weights,
    threads: usize,
}

impl Problem<'_> {
    fn params(&self, k: usize, u: &[f64]) -> PlatformParams {
        let mut p = self.base[k].clone();
        for (f, &x) in self.free.iter().zip(u) {
            // Fittable keys were checked against the base parameters up front.
            let _ = set_value(&mut p, &f.key, f.value(x));
        }
        p
    }

    /// Residuals of the summary targets, in tolerances, weighted so that all figures together
    /// carry `weights.targets`.
    fn target_residuals(&self, u: &[f64]) -> Option<Vec<f64>> {
        let n: usize = self
            .targets
            .iter()
            .map(|t| t.figures().iter().filter(|f| f.1.is_some()).count())
            .sum();
        if n == 0 {
            return Some(Vec::new());
        }
        let w = (self.weights.targets / n as f64).sqrt();
        let mut p = self.target_base.clone();
        for (f, &x) in self.free.iter().zip(u) {
            let _ = set_value(&mut p, &f.key, f.value(x));
        }
        let mut r = Vec::with_capacity(n);
        for t in self.targets {
            let sim = run_curve(&p, t.curve.as_ref())?;
            for (name, tol) in t.figures() {
                if let Some(tol) = tol {
                    r.push(
                        w * match target_figure(&sim, name) {
                            Some(v) => (v - tol.value) / tol.tol,
                            None => MISSING_FIGURE_RESIDUAL,
                        },
                    );
                }
            }
        }
        Some(r)
    }

    /// The residual vector of the fit: recorded trials `idx`, then the summary targets.
    fn fit_residuals(
        &self,
        u: &[f64],
        idx: &[usize],
        delays: Option<&[f64]>,
        sc: &[f64; 3],
    ) -> Option<Vec<f64>> {
        let sims = self.simulate_all(u, idx);
        let mut r = self.residuals(&sims, idx, delays, sc)?;
        r.extend(self.target_residuals(u)?);
        Some(r)
    }

    fn simulate_all(&self, u: &[f64], idx: &[usize]) -> Vec<Option<Simmed>> {
        let threads = self.threads.max(1).min(idx.len().max(1));
        let mut out: Vec<Option<Simmed>> = (0..idx.len()).map(|_| None).collect();
        if idx.is_empty() {
            return out;
        }
        std::thread::scope(|s| {
            for (c, chunk) in out
                .chunks_mut(idx.len().div_ceil(threads).max(1))
                .enumerate()
            {
                let start = c * idx.len().div_ceil(threads).max(1);
                s.spawn(move || {
                    for (j, slot) in chunk.iter_mut().enumerate() {
                        let k = idx[start + j];
                        *slot = run_trial(&self.params(k, u), &self.trials[k]);
                    }
                });
            }
        });
        out
    }

    /// Per-series factors √(w_s / count_s) / scale_s on `idx`: each series' weight is spread
    /// over its samples, and the series are made dimensionless by their scales.
    fn factors(&self, idx: &[usize], sc: &[f64; 3]) -> [f64; 3] {
        let mut counts = [0usize; 3];
        for &k in idx {
            let t = &self.trials[k];
            let (fd_end, fp_start) = windows(t, t.fz_n.len());
            counts[0] += fd_end;
            counts[1] += t.fz_n.len() - fp_start;
            if let Some(az) = &t.az_mps2 {
                counts[2] += az.len() - imu_start(t, az.len());
            }
        }
        let w = [self.weights.fd, self.weights.fp, self.weights.imu];
        std::array::from_fn(|s| {
            if counts[s] == 0 {
                0.0
            } else {
                (w[s] / counts[s] as f64).sqrt() / sc[s]
            }
        })
    }

    /// Weighted residual vector on `idx` (None if a simulation failed), with the per-trial
    /// simulations. `delays` None: each trial's delay is estimated against this simulation
    /// (during the search, so that the alignment follows the parameters).
    fn residuals(
        &self,
        sims: &[Option<Simmed>],
        idx: &[usize],
        delays: Option<&[f64]>,
        sc: &[f64; 3],
    ) -> Option<Vec<f64>> {
        let f = self.factors(idx, sc);
        let mut r = Vec::new();
        for (j, &k) in idx.iter().enumerate() {
            let t = &self.trials[k];
            let sim = sims[j].as_ref()?;
            let d = delays.map_or_else(|| estimate_delay(t, sim), |d| d[k]);
            trial_residuals(t, sim, d, &f, &mut |v| r.push(v));
        }
        if r.iter().all(|v| v.is_finite()) {
            Some(r)
        } else {
            None
        }
    }

    /// Σr² of the recorded trials `idx` (the loss without the targets): each trial simulated,
    /// aligned and summed in a worker, the per-trial sums added in trial order (so the value
    /// does not depend on the thread count). None if a simulation failed or is not finite.
    fn trial_loss(
        &self,
        u: &[f64],
        idx: &[usize],
        delays: Option<&[f64]>,
        sc: &[f64; 3],
    ) -> Option<f64> {
        if idx.is_empty() {
            return Some(0.0);
        }
        let f = self.factors(idx, sc);
        let one = |k: usize| -> Option<f64> {
            let t = &self.trials[k];
            let sim = run_trial(&self.params(k, u), t)?;
            let d = delays.map_or_else(|| estimate_delay(t, &sim), |d| d[k]);
            let mut ssr = 0.0;
            trial_residuals(t, &sim, d, &f, &mut |v| ssr += v * v);
            ssr.is_finite().then_some(ssr)
        };
        let threads = self.threads.max(1).min(idx.len());
        let chunk = idx.len().div_ceil(threads);
        let mut parts: Vec<Option<f64>> = vec![None; idx.len()];
        std::thread::scope(|s| {
            for (c, slots) in parts.chunks_mut(chunk).enumerate() {
                let one = &one;
                s.spawn(move || {
                    for (j, slot) in slots.iter_mut().enumerate() {
                        *slot = one(idx[c * chunk + j]);
                    }
                });
            }
        });
        parts.into_iter().sum()
    }

    /// The loss Σr² of the fit: recorded trials `idx`, then the summary targets.
    fn loss(&self, u: &[f64], idx: &[usize], delays: Option<&[f64]>, sc: &[f64; 3]) -> f64 {
        let trials = self.trial_loss(u, idx, delays, sc);
        let targets = self
            .target_residuals(u)
            .map(|r| r.iter().map(|v| v * v).sum::<f64>());
        match (trials, targets) {
            (Some(a), Some(b)) if (a + b).is_finite() => a + b,
            _ => f64::INFINITY,
        }
    }

    /// The points of a finite-difference column of key `j` at `u`: central (u ± h) where the
    /// box allows, one-sided at a bound. Returns (lower point, upper point, their distance).
    fn fd_points(u: &[f64], j: usize, h: f64) -> (Vec<f64>, Vec<f64>, f64) {
        let (lo, hi) = ((u[j] - h).max(0.0), (u[j] + h).min(1.0));
        let (mut a, mut b) = (u.to_vec(), u.to_vec());
        a[j] = lo;
        b[j] = hi;
        (a, b, hi - lo)
    }

    /// The points of a forward-difference column of key `j` at `u`: (u, u + h), or (u − h, u)
    /// where u + h leaves the box.
    fn forward_points(u: &[f64], j: usize, h: f64) -> (Vec<f64>, Vec<f64>, f64) {
        let (mut a, mut b) = (u.to_vec(), u.to_vec());
        if u[j] + h <= 1.0 {
            b[j] = u[j] + h;
        } else {
            a[j] = u[j] - h;
        }
        (a, b, h)
    }

    /// The Gauss–Newton linearisation of the fit at `u` ([`Linearisation`]): Σr², JᵀJ and Jᵀr
    /// with J = ∂r/∂u by forward differences of step `h` (backward at the upper bound; central,
    /// one-sided at a bound, with [`LM_CENTRAL`]). Each trial's
    /// delay is estimated at `u` and held fixed for its columns: the loss minimised over the
    /// delay has, at the minimising delay, the gradient of the loss at fixed delay (envelope
    /// theorem), so the columns need not re-align. Every trial is simulated p + 1 (2p + 1) times
    /// in a worker and its contributions are added in trial order (independent of the thread count).
    /// None if a simulation failed or is not finite.
    fn linearise(&self, u: &[f64], idx: &[usize], sc: &[f64; 3], h: f64) -> Option<Linearisation> {
        let p = u.len();
        let f = self.factors(idx, sc);
        let points: Vec<(Vec<f64>, Vec<f64>, f64)> = (0..p)
            .map(|j| {
                if LM_CENTRAL {
                    Self::fd_points(u, j, h)
                } else {
                    Self::forward_points(u, j, h)
                }
            })
            .collect();
        let zero = || Linearisation {
            loss: 0.0,
            jtj: vec![vec![0.0; p]; p],
            jtr: vec![0.0; p],
        };
        let add = |acc: &mut Linearisation, r0: &[f64], cols: &[Vec<f64>]| {
            acc.loss += r0.iter().map(|v| v * v).sum::<f64>();
            for a in 0..p {
                acc.jtr[a] += cols[a].iter().zip(r0).map(|(x, y)| x * y).sum::<f64>();
                for b in a..p {
                    let s: f64 = cols[a].iter().zip(&cols[b]).map(|(x, y)| x * y).sum();
                    acc.jtj[a][b] += s;
                    if b != a {
                        acc.jtj[b][a] += s;
                    }
                }
            }
        };
        let one = |k: usize| -> Option<Linearisation> {
            let t = &self.trials[k];
            let sim = run_trial(&self.params(k, u), t)?;
            let d = estimate_delay(t, &sim);
            let mut r0 = Vec::new();
            trial_residuals(t, &sim, d, &f, &mut |v| r0.push(v));
            let mut cols = Vec::with_capacity(p);
            for (a, b, w) in &points {
                let side = |x: &[f64]| -> Option<Vec<f64>> {
                    if x == u {
                        return Some(r0.clone());
                    }
                    let s = run_trial(&self.params(k, x), t)?;
                    let mut r = Vec::with_capacity(r0.len());
                    trial_residuals(t, &s, d, &f, &mut |v| r.push(v));
                    Some(r)
                };
                let (ra, rb) = (side(a)?, side(b)?);
                cols.push(
                    ra.iter()
                        .zip(&rb)
                        .map(|(x, y)| (y - x) / w)
                        .collect::<Vec<f64>>(),
                );
            }
            let mut acc = zero();
            add(&mut acc, &r0, &cols);
            (acc.loss.is_finite()).then_some(acc)
        };
        let mut parts: Vec<Option<Linearisation>> = vec![None; idx.len()];
        if !idx.is_empty() {
            let threads = self.threads.max(1).min(idx.len());
            let chunk = idx.len().div_ceil(threads);
            std::thread::scope(|s| {
                for (c, slots) in parts.chunks_mut(chunk).enumerate() {
                    let one = &one;
                    s.spawn(move || {
                        for (j, slot) in slots.iter_mut().enumerate() {
                            *slot = one(idx[c * chunk + j]);
                        }
                    });
                }
            });
        }
        let mut total = zero();
        for part in parts {
            let part = part?;
            total.loss += part.loss;
            for a in 0..p {
                total.jtr[a] += part.jtr[a];
                for b in 0..p {
                    total.jtj[a][b] += part.jtj[a][b];
                }
            }
        }
        // The summary targets: few figures, on this thread.
        let r0 = self.target_residuals(u)?;
        if !r0.is_empty() {
            let mut cols = Vec::with_capacity(p);
            for (a, b, w) in &points {
                let at = |x: &[f64]| {
                    if x == u {
                        Some(r0.clone())
                    } else {
                        self.target_residuals(x)
                    }
                };
                let (ra, rb) = (at(a)?, at(b)?);
                cols.push(
                    ra.iter()
                        .zip(&rb)
                        .map(|(x, y)| (y - x) / w)
                        .collect::<Vec<f64>>(),
                );
            }
            add(&mut total, &r0, &cols);
        }
        total.loss.is_finite().then_some(total)
    }
}

/// The weighted residuals of one trial against its simulation delayed by `delay_s`, in series
/// order (F_d window, F_p window, IMU window), passed to `out`.
fn trial_residuals(
    t: &CalTrial,
    sim: &Simmed,
    delay_s: f64,
    f: &[f64; 3],
    out: &mut dyn FnMut(f64),
) {
    let n = t.fz_n.len();
    let d = delay_s / t.dt_s;
    let (fd_end, fp_start) = windows(t, n);
    for i in 0..fd_end {
        out(f[0] * (delayed(&sim.fz, d, i) - t.fz_n[i]));
    }
    for i in fp_start..n {
        out(f[1] * (delayed(&sim.fz, d, i) - t.fz_n[i]));
    }
    if let Some(az) = &t.az_mps2 {
        for (i, a) in az.iter().enumerate().skip(imu_start(t, az.len())) {
            let s = sim.az.get(i).copied().unwrap_or(0.0);
            out(f[2] * (s - a));
        }
    }
}

/// Seeded Nelder–Mead in the unit cube (points projected onto the box before evaluation).
/// Returns the best point and its loss; stops after `max_evals` or when `stop()` is true.
fn nelder_mead(
    f: &mut dyn FnMut(&[f64]) -> f64,
    x0: &[f64],
    step: f64,
    max_evals: usize,
    stop: &mut dyn FnMut() -> bool,
) -> (Vec<f64>, f64, usize) {
    let p = x0.len();
    let clamp = |x: &[f64]| x.iter().map(|v| v.clamp(0.0, 1.0)).collect::<Vec<f64>>();
    let mut evals = 0usize;
    let mut eval = |x: &[f64], evals: &mut usize| {
        *evals += 1;
        let v = f(&clamp(x));
        if v.is_finite() { v } else { f64::INFINITY }
    };
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(p + 1);
    let x0 = clamp(x0);
    let f0 = eval(&x0, &mut evals);
    simplex.push((x0.clone(), f0));
    for i in 0..p {
        let mut x = x0.clone();
        // Step inwards when the start is near the upper bound, so no vertex collapses onto it.
        x[i] = if x[i] + step <= 1.0 {
            x[i] + step
        } else {
            x[i] - step
        };
        let fx = eval(&x, &mut evals);
        simplex.push((x, fx));
    }
    while evals < max_evals && !stop() {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[p].1);
        let size = simplex[1..]
            .iter()
            .map(|(x, _)| {
                x.iter()
                    .zip(&simplex[0].0)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        if size < 1e-5 || (worst - best).abs() <= 1e-12 * best.abs().max(1e-30) {
            break;
        }
        let centroid: Vec<f64> = (0..p)
            .map(|j| simplex[..p].iter().map(|(x, _)| x[j]).sum::<f64>() / p as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            centroid
                .iter()
                .zip(&simplex[p].0)
                .map(|(c, w)| (c + t * (c - w)).clamp(0.0, 1.0))
                .collect()
        };
        let xr = along(1.0);
        let fr = eval(&xr, &mut evals);
        if fr < simplex[0].1 {
            let xe = along(2.0);
            let fe = eval(&xe, &mut evals);
            simplex[p] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[p - 1].1 {
            simplex[p] = (xr, fr);
        } else {
            let (xc, fc) = if fr < simplex[p].1 {
                let x = along(0.5);
                let v = eval(&x, &mut evals);
                (x, v)
            } else {
                let x = along(-0.5);
                let v = eval(&x, &mut evals);
                (x, v)
            };
            if fc < simplex[p].1.min(fr) {
                simplex[p] = (xc, fc);
            } else {
                // Shrink towards the best vertex.
                let b = simplex[0].0.clone();
                for v in simplex.iter_mut().skip(1) {
                    let x: Vec<f64> = v.0.iter().zip(&b).map(|(a, c)| c + 0.5 * (a - c)).collect();
                    let fx = eval(&x, &mut evals);
                    *v = (x, fx);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, v) = simplex.swap_remove(0);
    (x, v, evals)
}

/// The Gauss–Newton linearisation of the fit at a unit-cube point: what a
/// Levenberg–Marquardt step needs (the checkpoint stores it, so a resumed fit retraces the
/// interrupted one without the residual vectors).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Linearisation {
    /// Σr² at the point (the loss).
    pub loss: f64,
    /// JᵀJ (p × p, unit cube).
    pub jtj: Vec<Vec<f64>>,
    /// Jᵀr (p).
    pub jtr: Vec<f64>,
}

/// Solves the small dense system m·x = b by Gaussian elimination with partial pivoting (None
/// when singular).
// Index loops are the textbook form of the elimination.
#[allow(clippy::needless_range_loop)]
fn solve(mut m: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for c in 0..n {
        let piv = (c..n).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        if m[piv][c].abs() <= 1e-300 || m[piv][c].is_nan() {
            return None;
        }
        m.swap(c, piv);
        b.swap(c, piv);
        for r in c + 1..n {
            let f = m[r][c] / m[c][c];
            if f != 0.0 {
                for k in c..n {
                    m[r][k] -= f * m[c][k];
                }
                b[r] -= f * b[c];
            }
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| m[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / m[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// One damped Gauss–Newton (Levenberg–Marquardt) step in the unit cube: solves
/// (JᵀJ + λ·D)δ = −Jᵀr with D the diagonal of JᵀJ (floored at 10⁻⁹ of its largest entry, so a
/// key the data barely see cannot take an unbounded step), holding keys that sit on a bound
/// and would step out of the box at that bound (an active set).
// Index loops over the (a, b) entries of the small system.
#[allow(clippy::needless_range_loop)]
fn lm_step(lin: &Linearisation, x: &[f64], lambda: f64) -> Vec<f64> {
    let p = x.len();
    let dmax = (0..p).map(|j| lin.jtj[j][j]).fold(0.0, f64::max);
    let floor = (1e-9 * dmax).max(1e-300);
    let mut free = vec![true; p];
    loop {
        let ix: Vec<usize> = (0..p).filter(|&j| free[j]).collect();
        let mut delta = vec![0.0; p];
        if ix.is_empty() {
            return delta;
        }
        let m: Vec<Vec<f64>> = ix
            .iter()
            .map(|&a| {
                ix.iter()
                    .map(|&b| {
                        let d = if a == b {
                            lambda * lin.jtj[a][a].max(floor)
                        } else {
                            0.0
                        };
                        lin.jtj[a][b] + d
                    })
                    .collect()
            })
            .collect();
        let rhs: Vec<f64> = ix.iter().map(|&a| -lin.jtr[a]).collect();
        let Some(sol) = solve(m, rhs) else {
            return delta;
        };
        for (k, &j) in ix.iter().enumerate() {
            delta[j] = sol[k];
        }
        let mut changed = false;
        for j in 0..p {
            if free[j] && ((x[j] <= 0.0 && delta[j] < 0.0) || (x[j] >= 1.0 && delta[j] > 0.0)) {
                free[j] = false;
                changed = true;
            }
        }
        if !changed {
            return delta;
        }
    }
}

/// Initial damping of `levenberg_marquardt` (relative to the diagonal of JᵀJ).
pub const LM_LAMBDA0: f64 = 1e-2;
/// Finite-difference step of the search's Jacobian in the unit cube (forward differences,
/// see [`LM_CENTRAL`]). Five times [`JACOBIAN_STEP`]: the residuals jump where an event crosses
/// a sample, and the search needs the slope over the scale it travels, not the local one:
/// on the 30-trial, 5-key recovery problem a step of 10⁻² stopped at loss 0.00233 (n −10 %),
/// 0.05 at 0.00176 (n −4.4 %; the loss at the truth is 0.00278).
pub const LM_STEP: f64 = 0.05;

/// `levenberg_marquardt` stops after two accepted steps in a row that lowered the loss by
/// less than this fraction (or moved less than 10⁻⁵ of the bounds): on the recovery problems
/// the last per mille of the loss moved the keys by well under their standard errors and cost
/// a third of the evaluations.
pub const LM_REL_DECREASE: f64 = 1e-3;

/// Whether the search's Jacobian takes central differences (2p + 1 simulations per trial)
/// rather than forward ones (p + 1).
pub const LM_CENTRAL: bool = false;

/// What a `levenberg_marquardt` run asks of the problem.
enum Ask<'a> {
    /// The linearisation at the point.
    Linearise(&'a [f64]),
    /// The loss at the point.
    Loss(&'a [f64]),
}

/// Levenberg–Marquardt on the residual vector in the unit cube, with Nielsen's damping update
/// (λ scaled by max(1/3, 1 − (2ρ − 1)³) after an accepted step, doubled growth after each
/// rejected one; ρ = actual / predicted decrease) and the box as an active set (`lm_step`).
/// `ask` answers `Ask` (a linearisation returns None when the point cannot be simulated; a
/// loss of such a point is ∞). Stops when the step or the relative decrease is negligible, the
/// damping runs away, or `stop()` says so (budget or Ctrl-C). Returns the best point and loss.
fn levenberg_marquardt(
    ask: &mut dyn FnMut(Ask<'_>) -> (f64, Option<Linearisation>),
    x0: &[f64],
    stop: &mut dyn FnMut() -> bool,
) -> (Vec<f64>, f64) {
    let mut x: Vec<f64> = x0.iter().map(|v| v.clamp(0.0, 1.0)).collect();
    let (mut fx, mut lin) = ask(Ask::Linearise(&x));
    let Some(mut l) = lin.take() else {
        return (x, f64::INFINITY);
    };
    let mut lambda = LM_LAMBDA0;
    let mut nu = 2.0;
    let mut small = 0usize;
    while !stop() {
        let delta = lm_step(&l, &x, lambda);
        let xn: Vec<f64> = x
            .iter()
            .zip(&delta)
            .map(|(a, d)| (a + d).clamp(0.0, 1.0))
            .collect();
        let step: Vec<f64> = xn.iter().zip(&x).map(|(a, b)| a - b).collect();
        let size = step.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if size < 1e-7 {
            break;
        }
        // Predicted decrease of Σr² for the (projected) step: −(2 gᵀδ + δᵀAδ).
        let quad: f64 = (0..x.len())
            .map(|a| {
                step[a]
                    * (2.0 * l.jtr[a] + (0..x.len()).map(|b| l.jtj[a][b] * step[b]).sum::<f64>())
            })
            .sum();
        let pred = -quad;
        let (fn_, _) = ask(Ask::Loss(&xn));
        let rho = if pred > 0.0 { (fx - fn_) / pred } else { -1.0 };
        if fn_ < fx && rho > 0.0 {
            let rel = (fx - fn_) / fx.max(1e-300);
            if stop() {
                return (xn, fn_);
            }
            let (f2, l2) = ask(Ask::Linearise(&xn));
            let Some(l2) = l2 else {
                return (xn, fn_);
            };
            (x, fx, l) = (xn, f2, l2);
            lambda *= (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
            lambda = lambda.max(1e-12);
            nu = 2.0;
            small = if rel < LM_REL_DECREASE || size < 1e-5 {
                small + 1
            } else {
                0
            };
            if small >= 2 {
                break;
            }
        } else {
            lambda *= nu;
            nu *= 2.0;
            if lambda > 1e8 {
                break;
            }
        }
    }
    (x, fx)
}

/// The profile check of eigen-direction `e` (see [`ProfileCheck`]): `residuals` at fixed
/// delays, the optimum `u0` with its Σr² `ssr0`, the Jacobian columns `jac` and the
/// eigen-decomposition of JᵀJ.
#[allow(clippy::too_many_arguments)]
fn profile_check(
    residuals: &dyn Fn(&[f64]) -> Option<Vec<f64>>,
    u0: &[f64],
    ssr0: f64,
    jac: &[Vec<f64>],
    eig: &[f64],
    vecs: &[Vec<f64>],
    e: usize,
    threshold: f64,
) -> ProfileCheck {
    let p = u0.len();
    let v = &vecs[e];
    let lmax = eig.iter().copied().fold(0.0, f64::max);
    let lead = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let step = PROFILE_STEP / lead.max(1e-12);
    // J·v_k for the well-determined directions, re-fitted at the displaced point.
    let others: Vec<(usize, Vec<f64>)> = (0..p)
        .filter(|&k| k != e && eig[k] > PROFILE_SUSPECT_RATIO * lmax)
        .map(|k| {
            let n = jac.first().map_or(0, Vec::len);
            let jv = (0..n)
                .map(|i| (0..p).map(|j| vecs[k][j] * jac[j][i]).sum())
                .collect();
            (k, jv)
        })
        .collect();
    let ssr = |u: &[f64]| -> (f64, Option<Vec<f64>>) {
        match residuals(u) {
            Some(r) => (r.iter().map(|x| x * x).sum(), Some(r)),
            None => (f64::INFINITY, None),
        }
    };
    let mut rise = [None, None];
    for (side, sign) in [1.0f64, -1.0].into_iter().enumerate() {
        // The largest t ≤ step that stays in the box.
        let mut t = step;
        for j in 0..p {
            let d = sign * v[j];
            if d > 0.0 {
                t = t.min((1.0 - u0[j]) / d);
            } else if d < 0.0 {
                t = t.min(-u0[j] / d);
            }
        }
        if t < 0.25 * step {
            continue;
        }
        let u: Vec<f64> = (0..p).map(|j| u0[j] + sign * t * v[j]).collect();
        let (mut best, r) = ssr(&u);
        if !others.is_empty() {
            // Re-fit the other directions (the profile): a Gauss–Newton guess with the
            // optimum's Jacobian, then Nelder–Mead in their coordinates, which is not misled
            // by a Jacobian that event jumps made noisy. Along a curved valley the straight
            // step leaves the valley floor; this brings it back.
            let m = others.len();
            let guess: Vec<f64> = match r.as_ref() {
                Some(rv) => others
                    .iter()
                    .map(|(k, jv)| -jv.iter().zip(rv).map(|(a, b)| a * b).sum::<f64>() / eig[*k])
                    .collect(),
                None => vec![0.0; m],
            };
            // Coordinates c ∈ [−W, W] mapped to Nelder–Mead's unit cube.
            const W: f64 = 0.5;
            let at = |x: &[f64]| -> Vec<f64> {
                let mut w = u.clone();
                for ((_, _), (xi, (k, _))) in others.iter().zip(x.iter().zip(&others)) {
                    let c = (xi - 0.5) * 2.0 * W;
                    for j in 0..p {
                        w[j] += c * vecs[*k][j];
                    }
                }
                w.iter().map(|x| x.clamp(0.0, 1.0)).collect()
            };
            let x0: Vec<f64> = guess
                .iter()
                .map(|c| (0.5 + c / (2.0 * W)).clamp(0.0, 1.0))
                .collect();
            let mut g = |x: &[f64]| ssr(&at(x)).0;
            // A few dozen evaluations: the check needs the loss to well within the threshold,
            // not the exact profile minimum, and each evaluation simulates every trial.
            let budget = (12 * m).max(16);
            let (_, val, _) = nelder_mead(&mut g, &x0, 0.02, budget, &mut || false);
            best = best.min(val);
        }
        rise[side] = Some(best - ssr0);
    }
    let flat = rise.iter().flatten().any(|d| *d < threshold);
    ProfileCheck {
        direction: v.clone(),
        eigenvalue: eig[e],
        rise,
        threshold,
        flat,
    }
}

/// Symmetric eigen-decomposition (cyclic Jacobi): eigenvalues and eigenvectors as columns.
// Index loops are the textbook form of the rotations; iterators would hide the (p, q) pairs.
#[allow(clippy::needless_range_loop)]
fn jacobi_eigen(a: &[Vec<f64>]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = a.len();
    let mut m: Vec<Vec<f64>> = a.to_vec();
    let mut v: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i][j] * m[i][j])
            .sum();
        let diag: f64 = (0..n).map(|i| m[i][i] * m[i][i]).sum();
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if m[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (m[q][q] - m[p][p]) / (2.0 * m[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (mkp, mkq) = (m[k][p], m[k][q]);
                    m[k][p] = c * mkp - s * mkq;
                    m[k][q] = s * mkp + c * mkq;
                }
                for k in 0..n {
                    let (mpk, mqk) = (m[p][k], m[q][k]);
                    m[p][k] = c * mpk - s * mqk;
                    m[q][k] = s * mpk + c * mqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| m[i][i].total_cmp(&m[j][j]));
    let vals = order.iter().map(|&i| m[i][i]).collect();
    let vecs = order
        .iter()
        .map(|&i| (0..n).map(|k| v[k][i]).collect())
        .collect();
    (vals, vecs)
}

/// Deterministic holdout split: indices of (fit, holdout).
pub fn split(n: usize, fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let mut idx: Vec<usize> = (0..n).collect();
    let n_out = if fraction > 0.0 && n >= 2 {
        ((fraction * n as f64).round() as usize).clamp(1, n - 1)
    } else {
        0
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6f6c_6468_6f6c_6421);
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        idx.swap(i, j);
    }
    let mut out: Vec<usize> = idx[..n_out].to_vec();
    let mut fit: Vec<usize> = idx[n_out..].to_vec();
    out.sort_unstable();
    fit.sort_unstable();
    (fit, out)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-9)
}

fn summary_errors(fits: &[&TrialFit], loss: f64) -> SummaryErrors {
    let n = fits.len().max(1) as f64;
    let fd: Vec<f64> = fits
        .iter()
        .map(|t| rel(t.simulated.max_fd_n, t.recorded.max_fd_n))
        .collect();
    let jit: Vec<f64> = fits
        .iter()
        .filter_map(|t| {
            Some(rel(
                t.simulated.max_jitter_mps2?,
                t.recorded.max_jitter_mps2?,
            ))
        })
        .collect();
    let td: Vec<f64> = fits
        .iter()
        .filter_map(|t| Some((t.simulated.t_detach_s? - t.recorded.t_detach_s?).abs()))
        .collect();
    let mean = |v: &[f64]| {
        if v.is_empty() {
            None
        } else {
            Some(v.iter().sum::<f64>() / v.len() as f64)
        }
    };
    SummaryErrors {
        trials: fits.len(),
        rms_normalised: loss.sqrt(),
        max_fd_rel: fd.iter().sum::<f64>() / n,
        max_fd_rel_worst: fd.iter().copied().fold(0.0, f64::max),
        max_fp_rel: fits
            .iter()
            .map(|t| rel(t.simulated.max_fp_n, t.recorded.max_fp_n))
            .sum::<f64>()
            / n,
        jitter_rel: mean(&jit),
        jitter_rel_worst: if jit.is_empty() {
            None
        } else {
            Some(jit.iter().copied().fold(0.0, f64::max))
        },
        t_detach_abs_s: mean(&td),
    }
}

/// The base (start) parameters for a profile, its `[platform]` table and a surface.
pub fn base_params(profile: &Profile, surface: &str) -> Result<PlatformParams, CalibrationError> {
    Ok(PlatformParams::from_profile(profile, surface)?)
}

/// Checks the free keys against the base parameters: each must exist on this foot, appear once,
/// and its bounds must contain the start value. Returns the start values.
pub fn check_free(base: &PlatformParams, free: &[FreeKey]) -> Result<Vec<f64>, CalibrationError> {
    let mut starts = Vec::with_capacity(free.len());
    for (i, f) in free.iter().enumerate() {
        if free[..i].iter().any(|g| g.key == f.key) {
            return Err(CalibrationError::Duplicate(f.key.clone()));
        }
        let v = get_value(base, &f.key).ok_or_else(|| CalibrationError::NotFittable {
            key: f.key.clone(),
            why: "this foot has no such part (e.g. k_foot_npm without a foot spring)",
        })?;
        if !(f.lower <= v && v <= f.upper) {
            return Err(CalibrationError::BoundExcludesStart {
                key: f.key.clone(),
                lower: f.lower,
                upper: f.upper,
                start: v,
            });
        }
        starts.push(v);
    }
    Ok(starts)
}

/// Fits the free keys of `base` to recorded `trials` and summary `targets` (either may be
/// empty, not both). `progress` is called after every loss evaluation; returning `false` stops
/// the fit (Ctrl-C), which then reports the best point so far. The held-out trials are the
/// seeded split of `opts.holdout` ([`split`]); [`calibrate_with`] takes them explicitly (k-fold)
/// and resumes from a checkpoint.
pub fn calibrate(
    base: &PlatformParams,
    trials: &[CalTrial],
    targets: &[SummaryTarget],
    opts: &Options,
    progress: &mut dyn FnMut(Progress) -> bool,
) -> Result<Calibration, CalibrationError> {
    calibrate_with(base, trials, targets, opts, Control::default(), progress)
}

/// What [`calibrate_with`] takes beyond [`Options`] (kept apart so that `Options` stays as it
/// was for callers that build it field by field).
#[derive(Debug, Default)]
pub struct Control<'a> {
    /// Indices of the held-out trials, instead of the seeded split of `opts.holdout` (e.g. one
    /// fold of [`folds`]).
    pub holdout: Option<Vec<usize>>,
    /// Loss evaluations of an earlier, interrupted run of the same problem: served from here
    /// instead of simulated, so a resumed fit retraces the interrupted one and then goes on
    /// (its result is the uninterrupted run's, bit for bit). New evaluations are added to it;
    /// save it (e.g. as JSON) when the fit is interrupted.
    pub cache: Option<&'a mut EvalCache>,
}

/// Loss evaluations of a fit, keyed by the exact unit-cube point: the checkpoint of a fit.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct EvalCache {
    /// [`fingerprint`] of the problem the losses belong to; a cache of another problem is
    /// ignored (and replaced).
    pub fingerprint: String,
    /// (unit-cube point, loss) in evaluation order; None = the platform could not simulate.
    pub evals: Vec<(Vec<f64>, Option<f64>)>,
    /// (unit-cube point, linearisation) of the Levenberg–Marquardt iterations, in order; None =
    /// the platform could not simulate.
    #[serde(default)]
    pub linearisations: Vec<(Vec<f64>, Option<Linearisation>)>,
    #[serde(skip)]
    index: std::collections::HashMap<Vec<u64>, f64>,
    #[serde(skip)]
    lin_index: std::collections::HashMap<Vec<u64>, Option<Linearisation>>,
}

impl EvalCache {
    fn key(u: &[f64]) -> Vec<u64> {
        u.iter().map(|v| v.to_bits()).collect()
    }

    /// Builds the look-up index (after deserialising).
    fn reindex(&mut self) {
        self.index = self
            .evals
            .iter()
            .map(|(u, l)| (Self::key(u), l.unwrap_or(f64::INFINITY)))
            .collect();
        self.lin_index = self
            .linearisations
            .iter()
            .map(|(u, l)| (Self::key(u), l.clone()))
            .collect();
    }

    fn get_lin(&self, u: &[f64]) -> Option<Option<Linearisation>> {
        self.lin_index.get(&Self::key(u)).cloned()
    }

    fn insert_lin(&mut self, u: &[f64], lin: Option<Linearisation>) {
        if self.lin_index.insert(Self::key(u), lin.clone()).is_none() {
            self.linearisations.push((u.to_vec(), lin));
        }
    }

    fn get(&self, u: &[f64]) -> Option<f64> {
        self.index.get(&Self::key(u)).copied()
    }

    fn insert(&mut self, u: &[f64], loss: f64) {
        if self.index.insert(Self::key(u), loss).is_none() {
            self.evals
                .push((u.to_vec(), loss.is_finite().then_some(loss)));
        }
    }

    /// Entries held (losses and linearisations).
    pub fn len(&self) -> usize {
        self.evals.len() + self.linearisations.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A 64-bit FNV-1a hash, hex: stable across runs and platforms (unlike `DefaultHasher`).
fn fnv(bytes: impl IntoIterator<Item = u8>) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Fingerprint of a calibration problem: everything the loss of a unit-cube point depends on
/// (base parameters, trials and their series, targets, keys and bounds, weights, seed, starts,
/// budget, held-out set), not the thread count. Two runs with the same fingerprint evaluate the
/// same losses, which is what makes a checkpoint reusable.
pub fn fingerprint(
    base: &PlatformParams,
    trials: &[CalTrial],
    targets: &[SummaryTarget],
    opts: &Options,
    holdout: &[usize],
) -> String {
    let mut text = format!(
        "{base:?}|{:?}|{:?}|{}|{}|{}|{:?}|",
        opts.free, opts.weights, opts.seed, opts.starts, opts.max_evals_per_start, holdout
    );
    for t in trials {
        text.push_str(&format!(
            "{}|{}|{}|{}|{}|{}|",
            t.id, t.dt_s, t.t_switch_s, t.t_plate_ready_s, t.preload_n, t.dwell_s
        ));
        let series = t.fz_n.iter().chain(t.az_mps2.iter().flatten());
        text.push_str(&fnv(series.flat_map(|v| v.to_bits().to_le_bytes())));
    }
    for t in targets {
        text.push_str(&format!("{}|{}|{:?}|", t.source, t.trajectory, t.figures()));
    }
    fnv(text.into_bytes())
}

/// Deterministic k-fold split: `k` disjoint, sorted index sets covering 0..n (sizes differ by at
/// most one), from a seeded shuffle. Fewer than 2 folds, or more folds than trials, is an error.
pub fn folds(n: usize, k: usize, seed: u64) -> Result<Vec<Vec<usize>>, CalibrationError> {
    if k < 2 || k > n {
        return Err(CalibrationError::TooFewTrials(format!(
            "{k} folds of {n} trials: k-fold needs 2 ≤ k ≤ the number of trials"
        )));
    }
    let mut idx: Vec<usize> = (0..n).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6b66_6f6c_6473_2121);
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        idx.swap(i, j);
    }
    let mut out: Vec<Vec<usize>> = (0..k)
        .map(|f| idx.iter().skip(f).step_by(k).copied().collect())
        .collect();
    for f in &mut out {
        f.sort_unstable();
    }
    Ok(out)
}

/// Points of the global phase per free key (a Latin hypercube of `LHS_POINTS_PER_KEY · p`
/// points, evaluated before the Levenberg–Marquardt starts, which then begin at the best of
/// them).
pub const LHS_POINTS_PER_KEY: usize = 8;

/// A seeded Latin hypercube of `n` points in [0, 1]^p: every key's range cut into `n` strata,
/// one point per stratum, strata paired at random.
fn latin_hypercube(n: usize, p: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    let mut cols: Vec<Vec<usize>> = Vec::with_capacity(p);
    for _ in 0..p {
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = rng.random_range(0..=i);
            perm.swap(i, j);
        }
        cols.push(perm);
    }
    (0..n)
        .map(|i| {
            (0..p)
                .map(|j| (cols[j][i] as f64 + rng.random::<f64>()) / n as f64)
                .collect()
        })
        .collect()
}

/// [`calibrate`] with explicit held-out trials and a checkpoint (see [`Control`]).
// The covariance and correlation loops index matrices by key pairs (j, k).
#[allow(clippy::needless_range_loop)]
pub fn calibrate_with(
    base: &PlatformParams,
    trials: &[CalTrial],
    targets: &[SummaryTarget],
    opts: &Options,
    control: Control<'_>,
    progress: &mut dyn FnMut(Progress) -> bool,
) -> Result<Calibration, CalibrationError> {
    if opts.free.is_empty() {
        return Err(CalibrationError::TooFewTrials(
            "no free keys: name at least one with --free".into(),
        ));
    }
    let start_values = check_free(base, &opts.free)?;
    let p = opts.free.len();
    let (fit_idx, hold_idx) = match control.holdout {
        None => split(trials.len(), opts.holdout, opts.seed),
        Some(mut h) => {
            h.sort_unstable();
            h.dedup();
            if let Some(&bad) = h.iter().find(|&&k| k >= trials.len()) {
                return Err(CalibrationError::TooFewTrials(format!(
                    "held-out trial index {bad} is out of range ({} trials)",
                    trials.len()
                )));
            }
            let fit = (0..trials.len())
                .filter(|k| h.binary_search(k).is_err())
                .collect();
            (fit, h)
        }
    };
    if fit_idx.is_empty() && targets.is_empty() {
        return Err(CalibrationError::TooFewTrials(
            "no trials to fit (every trial held out or none given) and no summary targets".into(),
        ));
    }
    let mut own_cache = EvalCache::default();
    let cache = match control.cache {
        Some(c) => c,
        None => &mut own_cache,
    };
    let fp = fingerprint(base, trials, targets, opts, &hold_idx);
    if cache.fingerprint != fp {
        *cache = EvalCache {
            fingerprint: fp,
            ..EvalCache::default()
        };
    }
    cache.reindex();
    let problem = Problem {
        trials,
        targets,
        target_base: noise_free(base),
        base: trials
            .iter()
            .map(|t| noise_free(&trial_params(base, t)))
            .collect(),
        free: &opts.free,
        weights: opts.weights,
        threads: opts.threads,
    };
    for (k, pp) in problem.base.iter().enumerate() {
        pp.validate().map_err(|e| CalibrationError::Trial {
            path: trials[k].path.clone(),
            why: format!("the recorded pre-pressure, dwell or sample rate gives invalid platform parameters: {e}"),
        })?;
    }
    let u0: Vec<f64> = opts
        .free
        .iter()
        .zip(&start_values)
        .map(|(f, &v)| f.unit(v))
        .collect();
    let sc = scales(trials, &fit_idx);
    let all: Vec<usize> = (0..trials.len()).collect();

    // Delays at the start parameters.
    let sims0 = problem.simulate_all(&u0, &all);
    let mut delays = vec![0.0; trials.len()];
    for (k, s) in sims0.iter().enumerate() {
        let s = s.as_ref().ok_or_else(|| CalibrationError::Trial {
            path: trials[k].path.clone(),
            why: "the platform cannot simulate this trial with the start parameters".into(),
        })?;
        delays[k] = estimate_delay(&trials[k], s);
    }

    let starts = opts.starts.max(1);
    // The global phase only when there is more than one start to place.
    let n_lhs = if starts > 1 {
        LHS_POINTS_PER_KEY * p
    } else {
        0
    };
    // A linearisation simulates every trial p + 1 (central: 2p + 1) times: it counts as that
    // many evaluations.
    let lin_cost = if LM_CENTRAL { 2 * p + 1 } else { p + 1 };
    let max_evals = 1 + n_lhs + opts.max_evals_per_start * starts;
    let mut evals_total = 0usize;
    let mut best_loss = f64::INFINITY;
    // Shared between the evaluation closure (which sets it) and the optimiser's stop test.
    let interrupted = std::cell::Cell::new(false);
    let current_start = std::cell::Cell::new(0usize);
    let used = std::cell::Cell::new(0usize);
    let cache = std::cell::RefCell::new(cache);
    // Every search evaluation: from the checkpoint when it holds the point, else simulated.
    let mut ask = |q: Ask<'_>| -> (f64, Option<Linearisation>) {
        let (v, lin, cost) = match q {
            Ask::Loss(u) => {
                let cached = cache.borrow().get(u);
                let v = match cached {
                    Some(v) => v,
                    None => {
                        let v = problem.loss(u, &fit_idx, None, &sc);
                        cache.borrow_mut().insert(u, v);
                        v
                    }
                };
                (v, None, 1)
            }
            Ask::Linearise(u) => {
                let cached = cache.borrow().get_lin(u);
                let lin = match cached {
                    Some(l) => l,
                    None => {
                        let l = problem.linearise(u, &fit_idx, &sc, LM_STEP);
                        cache.borrow_mut().insert_lin(u, l.clone());
                        l
                    }
                };
                (
                    lin.as_ref().map_or(f64::INFINITY, |l| l.loss),
                    lin,
                    lin_cost,
                )
            }
        };
        evals_total += cost;
        used.set(used.get() + cost);
        best_loss = best_loss.min(v);
        if !progress(Progress {
            evals: evals_total,
            max_evals,
            best_loss,
            start: current_start.get(),
        }) {
            interrupted.set(true);
        }
        (v, lin)
    };
    let start_loss = ask(Ask::Loss(&u0)).0;

    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut best: (Vec<f64>, f64) = (u0.clone(), start_loss);
    // Global phase: a Latin hypercube over the box; the starts after the preset begin at its
    // best points.
    let mut lhs: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n_lhs);
    for u in latin_hypercube(n_lhs, p, &mut rng) {
        if interrupted.get() {
            break;
        }
        let v = ask(Ask::Loss(&u)).0;
        lhs.push((u, v));
    }
    lhs.sort_by(|a, b| a.1.total_cmp(&b.1));
    for s in 0..starts {
        if interrupted.get() {
            break;
        }
        current_start.set(s);
        let x0: Vec<f64> = if s == 0 {
            u0.clone()
        } else if let Some((u, _)) = lhs.get(s - 1) {
            u.clone()
        } else {
            (0..p).map(|_| rng.random::<f64>()).collect()
        };
        used.set(0);
        let budget = opts.max_evals_per_start;
        let (x, v) = levenberg_marquardt(&mut ask, &x0, &mut || {
            interrupted.get() || used.get() + lin_cost > budget
        });
        if v < best.1 {
            best = (x, v);
        }
    }
    let u_best = best.0.clone();
    // The delays at the optimum, fixed from here on (Jacobian, holdout, figures).
    let sims = problem.simulate_all(&u_best, &all);
    for (k, s) in sims.iter().enumerate() {
        if let Some(s) = s {
            delays[k] = estimate_delay(&trials[k], s);
        }
    }
    let loss_of = |u: &[f64], delays: Option<&[f64]>| problem.loss(u, &fit_idx, delays, &sc);
    let fit_loss = loss_of(&u_best, Some(&delays));

    // Jacobian in the unit cube (central differences, one-sided at a bound).
    let r0 = problem
        .fit_residuals(&u_best, &fit_idx, Some(&delays), &sc)
        .ok_or_else(|| CalibrationError::TooFewTrials("the optimum cannot be simulated".into()))?;
    let h = JACOBIAN_STEP;
    let mut jac: Vec<Vec<f64>> = Vec::with_capacity(p);
    for j in 0..p {
        let (lo, hi) = ((u_best[j] - h).max(0.0), (u_best[j] + h).min(1.0));
        let at = |x: f64| {
            let mut u = u_best.clone();
            u[j] = x;
            problem.fit_residuals(&u, &fit_idx, Some(&delays), &sc)
        };
        let col = match (at(lo), at(hi)) {
            (Some(a), Some(b)) if a.len() == r0.len() && b.len() == r0.len() => {
                a.iter().zip(&b).map(|(x, y)| (y - x) / (hi - lo)).collect()
            }
            _ => vec![0.0; r0.len()],
        };
        jac.push(col);
    }
    let jtj: Vec<Vec<f64>> = (0..p)
        .map(|a| {
            (0..p)
                .map(|b| jac[a].iter().zip(&jac[b]).map(|(x, y)| x * y).sum())
                .collect()
        })
        .collect();
    let (eig, vecs) = jacobi_eigen(&jtj);
    let lmax = eig.iter().copied().fold(0.0, f64::max);
    let ssr: f64 = r0.iter().map(|v| v * v).sum();
    let dof = (r0.len().saturating_sub(p)).max(1) as f64;
    // The residuals are low-passed 1 kHz series, strongly correlated from sample to sample:
    // treating them as independent would make the standard errors far too small. An AR(1)
    // correction inflates σ² by (1 + ρ)/(1 − ρ), ρ the lag-1 autocorrelation of the residuals
    // (N_eff = N(1 − ρ)/(1 + ρ)).
    let lag1: f64 = r0.windows(2).map(|w| w[0] * w[1]).sum();
    let rho = if ssr > 0.0 {
        (lag1 / ssr).clamp(0.0, 0.999)
    } else {
        0.0
    };
    let sigma2 = ssr / dof * (1.0 + rho) / (1.0 - rho);
    // Pseudo-inverse over the non-flat directions; flat ones are reported, not inverted.
    let mut flat: Vec<bool> = eig
        .iter()
        .map(|&l| l.is_nan() || l <= FLAT_EIGEN_RATIO * lmax || lmax <= 0.0)
        .collect();
    // Profile checks along the weak directions that the eigenvalue rule did not already call
    // flat: the Jacobian's curvature can be an artefact of event jumps, the loss itself is not.
    let mut profile_checks = Vec::new();
    for e in 0..p {
        let weak = e == 0 || eig[e] <= PROFILE_SUSPECT_RATIO * lmax;
        if flat[e] || !weak || lmax <= 0.0 {
            continue;
        }
        let check = profile_check(
            &|u: &[f64]| problem.fit_residuals(u, &fit_idx, Some(&delays), &sc),
            &u_best,
            ssr,
            &jac,
            &eig,
            &vecs,
            e,
            PROFILE_CHI2 * sigma2,
        );
        flat[e] = check.flat;
        profile_checks.push(check);
    }
    let mut cov_u = vec![vec![0.0; p]; p];
    for (e, &l) in eig.iter().enumerate() {
        if flat[e] {
            continue;
        }
        for a in 0..p {
            for b in 0..p {
                cov_u[a][b] += sigma2 * vecs[e][a] * vecs[e][b] / l;
            }
        }
    }
    // Correlations from the full inverse when it exists (a flat direction makes them ±1).
    let mut correlation = vec![vec![f64::NAN; p]; p];
    for a in 0..p {
        for b in 0..p {
            let d = (cov_u[a][a] * cov_u[b][b]).sqrt();
            correlation[a][b] = if a == b {
                1.0
            } else if d > 0.0 {
                cov_u[a][b] / d
            } else {
                f64::NAN
            };
        }
    }
    let mut keys = Vec::with_capacity(p);
    for (j, f) in opts.free.iter().enumerate() {
        let mut why = Vec::new();
        for (e, &is_flat) in flat.iter().enumerate() {
            if is_flat && vecs[e][j].abs() > 0.3 {
                let others: Vec<&str> = (0..p)
                    .filter(|&k| k != j && vecs[e][k].abs() > 0.3)
                    .map(|k| opts.free[k].key.as_str())
                    .collect();
                why.push(if others.is_empty() {
                    "the data do not depend on it (flat direction of the loss)".to_string()
                } else {
                    format!(
                        "flat direction of the loss together with {}",
                        others.join(", ")
                    )
                });
            }
        }
        let d = f.derivative(u_best[j]);
        let se = cov_u[j][j].max(0.0).sqrt() * d.abs();
        let fitted = f.value(u_best[j]);
        let mut correlated = Vec::new();
        for k in 0..p {
            if k != j && correlation[j][k].abs() > CORRELATION_LIMIT {
                correlated.push(format!(
                    "correlation {:.4} with {}",
                    correlation[j][k], opts.free[k].key
                ));
            }
        }
        // An exactly collinear pair shows up as |corr| ≈ 0.9998 rather than 1 (finite-difference
        // error), and a flat direction may then stay above the eigenvalue threshold: the
        // correlation rule catches it. It also flags pairs the data determine only jointly.
        if !correlated.is_empty() {
            why.push(format!(
                "{} (determined only jointly; standard error {:.3e} if taken alone)",
                correlated.join(", "),
                se
            ));
        }
        let identifiable = why.is_empty();
        keys.push(KeyFit {
            key: f.key.clone(),
            start: start_values[j],
            fitted,
            lower: f.lower,
            upper: f.upper,
            at_bound: u_best[j] <= 1e-3 || u_best[j] >= 1.0 - 1e-3,
            std_error: if identifiable { Some(se) } else { None },
            identifiable,
            why_not: if identifiable {
                None
            } else {
                Some(why.join("; "))
            },
        });
    }

    // Per-trial figures at the optimum.
    let sims_all = problem.simulate_all(&u_best, &all);
    let mut trial_fits = Vec::with_capacity(trials.len());
    let mut series = Vec::new();
    for (k, t) in trials.iter().enumerate() {
        let split_name = if hold_idx.contains(&k) {
            "holdout"
        } else {
            "fit"
        };
        let Some(sim) = sims_all[k].as_ref() else {
            return Err(CalibrationError::Trial {
                path: t.path.clone(),
                why: "the platform cannot simulate this trial with the fitted parameters".into(),
            });
        };
        let n = t.fz_n.len();
        let d = delays[k] / t.dt_s;
        let (fd_end, fp_start) = windows(t, n);
        let shifted: Vec<f64> = (0..n).map(|i| delayed(&sim.fz, d, i)).collect();
        let stat = |name: &'static str, r: &mut dyn Iterator<Item = f64>| {
            let (mut s2, mut mx, mut c) = (0.0, 0.0f64, 0usize);
            for v in r {
                s2 += v * v;
                mx = mx.max(v.abs());
                c += 1;
            }
            SeriesResidual {
                series: name,
                n: c,
                rms: if c > 0 { (s2 / c as f64).sqrt() } else { 0.0 },
                max_abs: mx,
            }
        };
        let mut residuals = vec![
            stat("fd", &mut (0..fd_end).map(|i| shifted[i] - t.fz_n[i])),
            stat("fp", &mut (fp_start..n).map(|i| t.fz_n[i] - shifted[i])),
        ];
        let jitter_sim = t
            .az_mps2
            .as_ref()
            .map(|_| sim.az.iter().map(|v| v.abs()).fold(0.0, f64::max));
        if let Some(az) = &t.az_mps2 {
            residuals.push(stat(
                "imu",
                &mut az
                    .iter()
                    .enumerate()
                    .skip(imu_start(t, az.len()))
                    .map(|(i, a)| sim.az.get(i).copied().unwrap_or(0.0) - a),
            ));
        }
        let times: Vec<f64> = (0..n).map(|i| i as f64 * t.dt_s).collect();
        let simulated = summarise(
            &times,
            &shifted,
            jitter_sim,
            sim.t_switch,
            t.t_switch_s,
            t.t_plate_ready_s,
        );
        if series.len() < 4 {
            let stride = 2;
            series.push(TrialSeries {
                id: t.id.clone(),
                t_s: times.iter().step_by(stride).copied().collect(),
                recorded_fz_n: t.fz_n.iter().step_by(stride).copied().collect(),
                simulated_fz_n: shifted.iter().step_by(stride).copied().collect(),
            });
        }
        trial_fits.push(TrialFit {
            id: t.id.clone(),
            path: t.path.clone(),
            split: split_name,
            delay_s: delays[k],
            residuals,
            recorded: t.recorded,
            simulated,
        });
    }
    let fit_refs: Vec<&TrialFit> = fit_idx.iter().map(|&k| &trial_fits[k]).collect();
    let fit_errors = summary_errors(&fit_refs, fit_loss);
    let (holdout_loss, holdout_errors, holdout_warning) = if hold_idx.is_empty() {
        (None, None, None)
    } else {
        let s = problem.simulate_all(&u_best, &hold_idx);
        let l = problem
            .residuals(&s, &hold_idx, Some(&delays), &sc)
            .map(|r| r.iter().map(|v| v * v).sum::<f64>())
            .unwrap_or(f64::INFINITY);
        let refs: Vec<&TrialFit> = hold_idx.iter().map(|&k| &trial_fits[k]).collect();
        let e = summary_errors(&refs, l);
        // The loss is a mean per sample, so fit and held-out losses are comparable directly.
        let warn = (l > 2.0 * fit_loss).then(|| {
            format!(
                "the held-out error is much worse than the fit error (loss {l:.4} against {fit_loss:.4}): the calibration may be overfitted or the held-out trials differ; do not trust it outside the fitted trials"
            )
        });
        (Some(l), Some(e), warn)
    };
    // Summary targets at the optimum.
    let mut target_fits = Vec::new();
    let mut p_best = noise_free(base);
    for (f, &x) in opts.free.iter().zip(&u_best) {
        set_value(&mut p_best, &f.key, f.value(x))?;
    }
    for t in targets {
        let sim = run_curve(&p_best, t.curve.as_ref());
        for (name, tol) in t.figures() {
            if let Some(tol) = tol {
                let v = sim.as_ref().and_then(|s| target_figure(s, name));
                target_fits.push(TargetFit {
                    source: t.source.clone(),
                    trajectory: t.trajectory.clone(),
                    figure: name,
                    target: tol.value,
                    tol: tol.tol,
                    simulated: v,
                    within: v.is_some_and(|v| (v - tol.value).abs() <= tol.tol),
                });
            }
        }
    }
    Ok(Calibration {
        targets: target_fits,
        optimiser: format!(
            "seeded multi-start Levenberg-Marquardt on the residual vector in the unit cube (log scale for wide bounds; forward-difference Jacobian, step {LM_STEP}; box as an active set): {} start(s), the first at the preset, the others at the best points of a {}-point Latin hypercube; {} evaluations per start at most (a Jacobian counts p + 1)",
            opts.starts.max(1),
            if opts.starts > 1 {
                LHS_POINTS_PER_KEY * p
            } else {
                0
            },
            opts.max_evals_per_start
        ),
        keys,
        correlation,
        eigenvalues: eig,
        profile_checks,
        start_loss,
        fit_loss,
        holdout_loss,
        fit_errors,
        holdout_errors,
        holdout_warning,
        evals: evals_total,
        interrupted: interrupted.get(),
        trials: trial_fits,
        series,
        values: opts
            .free
            .iter()
            .zip(&u_best)
            .map(|(f, &u)| f.value(u))
            .collect(),
        weights: opts.weights,
    })
}

/// The loss of `params` on the fit trials of `opts` (the seeded split of `opts.holdout`) and
/// the summary `targets`, with each trial aligned by its estimated delay and the series scales
/// of those trials: the figure [`calibrate`] minimises, at one point. A fit whose
/// [`Calibration::fit_loss`] is above the loss at known true parameters has failed to
/// optimise (the diagnostic of the recovery tests). The free keys' values are read from
/// `params`; their bounds must contain them.
pub fn loss_at(
    params: &PlatformParams,
    trials: &[CalTrial],
    targets: &[SummaryTarget],
    opts: &Options,
) -> Result<f64, CalibrationError> {
    let values = check_free(params, &opts.free)?;
    let (fit_idx, _) = split(trials.len(), opts.holdout, opts.seed);
    let problem = Problem {
        trials,
        targets,
        target_base: noise_free(params),
        base: trials
            .iter()
            .map(|t| noise_free(&trial_params(params, t)))
            .collect(),
        free: &opts.free,
        weights: opts.weights,
        threads: opts.threads,
    };
    let u: Vec<f64> = opts
        .free
        .iter()
        .zip(&values)
        .map(|(f, &v)| f.unit(v))
        .collect();
    Ok(problem.loss(&u, &fit_idx, None, &scales(trials, &fit_idx)))
}

/// `base` with the fitted values of `cal` set.
pub fn fitted_params(
    base: &PlatformParams,
    cal: &Calibration,
) -> Result<PlatformParams, CalibrationError> {
    let mut p = base.clone();
    for k in &cal.keys {
        set_value(&mut p, &k.key, k.fitted)?;
    }
    p.validate()?;
    Ok(p)
}

/// The platform's noise-free summary figures for a trial's trajectory on `params` (its recorded
/// pre-pressure and dwell; windows from the simulation's own events; no delay): what a
/// calibrated platform predicts, to compare with a recording or with another parameter set.
/// None if the platform cannot simulate it.
pub fn predict(params: &PlatformParams, t: &CalTrial) -> Option<Summary> {
    let sim = run_trial(&noise_free(&trial_params(params, t)), t)?;
    Some(Summary {
        max_fd_n: target_figure(&sim, "max_fd_n")
            .unwrap_or_else(|| sim.fz.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
        max_fp_n: target_figure(&sim, "max_fp_n").unwrap_or(f64::NAN),
        max_jitter_mps2: target_figure(&sim, "max_jitter_mps2"),
        t_detach_s: sim.t_switch,
    })
}

/// The fitted `[platform]` table: the profile's own `[platform]` table with the fitted values
/// set. Surface keys go into `[platform.surface.custom]`, filled with every number of the
/// calibrated surface (a preset cannot be overridden in place), so the table is used with
/// `--surface custom`; the other keys go to their own sub-tables.
pub fn fitted_table(
    profile_table: Option<&toml::Table>,
    base: &PlatformParams,
    keys: &[KeyFit],
) -> toml::Table {
    let mut root = profile_table.cloned().unwrap_or_default();
    let has_surface = keys.iter().any(|k| k.key.starts_with("surface."));
    if has_surface {
        let s = &base.surface;
        let mut c = toml::Table::new();
        c.insert(
            "material".into(),
            toml::Value::String(format!("{} (calibrated)", s.material)),
        );
        c.insert("g0_npm".into(), toml::Value::Float(s.g0_npm));
        c.insert("heterogeneity".into(), toml::Value::Float(s.heterogeneity));
        c.insert(
            "preload_saturation_n".into(),
            toml::Value::Float(s.preload_saturation_n),
        );
        c.insert(
            "contact_stiffness_npm".into(),
            toml::Value::Float(s.contact_stiffness_npm),
        );
        c.insert("friction".into(), toml::Value::Float(s.friction));
        let surface = root
            .entry("surface")
            .or_insert(toml::Value::Table(toml::Table::new()));
        if let Some(t) = surface.as_table_mut() {
            t.insert("custom".into(), toml::Value::Table(c));
        }
    }
    for k in keys {
        let parts: Vec<&str> = k.key.split('.').collect();
        let mut path: Vec<&str> = parts[..parts.len() - 1].to_vec();
        if path.first() == Some(&"surface") {
            path.push("custom");
        }
        let mut t = &mut root;
        for seg in path {
            let e = t
                .entry(seg)
                .or_insert(toml::Value::Table(toml::Table::new()));
            if !e.is_table() {
                *e = toml::Value::Table(toml::Table::new());
            }
            t = e.as_table_mut().expect("made a table above");
        }
        t.insert(
            parts[parts.len() - 1].to_string(),
            toml::Value::Float(k.fitted),
        );
    }
    root
}

#[cfg(test)]
mod tests;
