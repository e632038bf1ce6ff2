//! Parameters of the virtual platform (physics-model.md §3.9–3.10): foot presets for MST-M3F and
//! MST-Q, surface presets glass / painted / rough / custom, the body (IMU) mode, the sensor chain
//! and the platform's timing, and how a profile's `[platform]` table overrides them.
//!
//! Status codes of physics-model.md §3.10 are repeated on each field: **E** established physics or
//! standard value, **P** from the paper, **S** estimated from sources, **C** calibration or
//! modelling choice.

use crate::error::PlatformError;
use ftfof_profile::Profile;
use serde::{Deserialize, Serialize};

/// The foot (pad, film and leg) parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FootParams {
    /// Preset name ("mst-m3f", "mst-q").
    pub preset: String,
    /// Film description (for the recording's metadata).
    pub film: String,
    /// Film thickness h, m (S: 0.25 mm PET).
    pub film_thickness_m: f64,
    /// Pad length l_f, m (P; taken from the profile's foot constants).
    pub pad_length_m: f64,
    /// Pad width b, m (C: not in the paper).
    pub pad_width_m: f64,
    /// Direction of the pad from the foot point along x: +1 = the pad lies ahead (+x)
    /// (modelling choice: the hinged-strip geometry).
    pub pad_dir: f64,
    /// Mechanism transform κ: the hinge moves x_h = x + κ·z_h (C: κ > 0 stands for MST-Q's rack
    /// mechanism that turns a vertical lift into a peel; a modelling choice).
    pub kappa: f64,
    /// Initial free length at the heel a0, m (C: sets the initiation peak).
    pub a0_m: f64,
    /// Process-zone length l_pz, m (S; the snap criterion l_f − a < l_pz is a modelling choice).
    pub process_zone_m: f64,
    /// Tensile stiffness of the strip E·h·b, N (S).
    pub ea_n: f64,
    /// Bending stiffness per unit width D = E h³/12, N·m (S).
    pub bending_stiffness_nm: f64,
    /// Minimum bend radius f_c of the film, m (P; over-bend flag).
    pub min_bend_radius_m: f64,
    /// Sag of the released film below the hinge as the photo switch sees it, m (C: 0; after
    /// release the stiff film springs back flat, so the pad's lowest point is the hinge,
    /// z_h − sag; a modelling choice).
    pub release_sag_m: f64,
    /// Foot-point Cartesian stiffness of servo leg + sensor k_leg, N/m (C; isotropic leg
    /// compliance is a modelling choice).
    pub k_leg_npm: f64,
    /// Reflected leg mass m_leg, kg (C).
    pub m_leg_kg: f64,
    /// Servo damping ratio ζ_s (C).
    pub servo_damping_ratio: f64,
    /// Series foot spring k_foot, N/m, if the foot has one (C: MST-Q's press-in spring).
    pub k_foot_npm: Option<f64>,
    /// Rate-law reference speed v* (peel-front speed at which G doubles), m/s (E/C).
    pub rate_v_star_mps: f64,
    /// Rate-law exponent n, in [0.1, 0.8] (E/C).
    pub rate_exponent: f64,
    /// Bending-dissipation increase with peel angle β_θ (S; a modelling choice).
    pub beta_theta: f64,
    /// Adhesion fraction at zero preload φ_min (C: the φ(F) saturation form is a modelling
    /// choice).
    pub phi_min: f64,
    /// Mixed-mode toughening β_ψ of G_c = … · (1 + β_ψ·s²), s = max(cos θ, 0)·G_K/(G_K + G_B)
    /// the shear share of the loading at the front (C, issue 16): a low-angle, shear-dominated
    /// peel needs more energy per area than an opening (θ ≥ 90°) one. 0 (the physics-model.md
    /// presets) switches it off.
    #[serde(default)]
    pub mode_mix: f64,
    /// How the last bonded ligament fails (issue 16, a modelling choice): [`ReleaseModel::Snap`]
    /// (physics-model.md §3: the whole remaining bond lets go once l_f − a < l_pz) or
    /// [`ReleaseModel::Ligament`] (the process zone is cut off by the pad's end and carries
    /// less and less; whether it then peels out progressively or fails at once is decided by
    /// the loading system's stiffness against the ligament's softening). Recordings made
    /// before the key existed read as `Snap`.
    #[serde(default)]
    pub release: ReleaseModel,
    /// The foot's adhesive against the surface presets' estimates: the peel solve uses
    /// G0 = adhesion_scale · surface G0 (C; 1 for the physics-model.md feet, 1.449 for the
    /// Table 2 calibration, which keeps glass, painted and rough in their estimated ratios).
    /// Recordings made before the key existed read as 1.
    #[serde(default = "one")]
    pub adhesion_scale: f64,
}

fn one() -> f64 {
    1.0
}

/// How the last bonded ligament of the pad fails (`[platform.foot] release`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReleaseModel {
    /// physics-model.md §3 phase C: once the remaining bonded length is shorter than the
    /// process zone the bond fails within the sample, carrying the full peel force.
    #[default]
    Snap,
    /// The cohesive-ligament release (crates/ftfof-platform/README.md, "The release of the last
    /// ligament"): in the last l_pz of the pad the bond's resistance falls in proportion to the
    /// bonded length left, G_c·(l_f − a)/l_pz. The front stays where the arm's tension balances
    /// it (a progressive release, the force ramping down as the hinge moves on) while the
    /// loading system unloads faster than the ligament softens, and runs through otherwise.
    Ligament,
}

impl ReleaseModel {
    /// The name used in `[platform.foot] release` and in recordings.
    pub fn name(self) -> &'static str {
        match self {
            ReleaseModel::Snap => "snap",
            ReleaseModel::Ligament => "ligament",
        }
    }
}

impl FootParams {
    /// The MST-M3F foot, the default since issue 16: the physics-model.md §3.9 structure
    /// ([`FootParams::mst_m3f_v0`]) with the ligament release and the values fitted to the
    /// paper's Table 2 (`ftfof calibrate --targets`, `bench/calibration/`; every value inside
    /// the plausible range written next to it in crates/ftfof-platform/README.md): k_leg =
    /// 1439 N/m, l_pz = 5.31 mm, rate exponent n = 0.221, a0 = 5.99 mm, m_leg = 0.05 kg, servo
    /// damping 0.15, a pad compliance k_foot = 8088 N/m in series with the contact, and the
    /// adhesive 1.449 × the surface presets' G0. The body mode that goes with it is
    /// [`BodyParams::for_foot_preset`].
    pub fn mst_m3f() -> Self {
        FootParams {
            preset: "mst-m3f".into(),
            a0_m: 0.00599,
            process_zone_m: 0.00531,
            k_leg_npm: 1439.0,
            m_leg_kg: 0.05,
            servo_damping_ratio: 0.1503,
            k_foot_npm: Some(8088.0),
            rate_exponent: 0.2212,
            release: ReleaseModel::Ligament,
            adhesion_scale: 1.449,
            ..Self::mst_m3f_v0()
        }
    }

    /// The MST-M3F foot of physics-model.md §3.9 (uncalibrated, the default before issue 16;
    /// `foot_preset = "mst-m3f-v0"` reproduces older runs): l_f = 50 mm, b = 20 mm, κ = 0,
    /// a0 = 2 mm, the snap release.
    pub fn mst_m3f_v0() -> Self {
        FootParams {
            preset: "mst-m3f-v0".into(),
            film: "PET".into(),
            film_thickness_m: 0.25e-3,
            pad_length_m: 0.050,
            pad_width_m: 0.020,
            pad_dir: 1.0,
            kappa: 0.0,
            a0_m: 0.002,
            process_zone_m: 0.002,
            ea_n: 2.0e4,
            bending_stiffness_nm: 5.2e-3,
            min_bend_radius_m: 0.006,
            release_sag_m: 0.0,
            k_leg_npm: 2000.0,
            m_leg_kg: 0.3,
            servo_damping_ratio: 0.35,
            k_foot_npm: None,
            rate_v_star_mps: 0.03,
            rate_exponent: 0.4,
            beta_theta: 0.3,
            phi_min: 0.3,
            mode_mix: 0.0,
            release: ReleaseModel::Snap,
            adhesion_scale: 1.0,
        }
    }

    /// The MST-Q foot, the default since issue 16: the physics-model.md §3.9 placeholder
    /// ([`FootParams::mst_q_v0`]: l_f = 30 mm, κ = 0.36) with the press-in foot spring stiffened
    /// from 400 to 1500 N/m (C, calibrated). Why: with 400 N/m the plate top sits δ_off = a/k_ser
    /// = 15.5 mm above the start, so a 19–23 mm lift leaves the hinge only 4–7 mm above the
    /// plate and 23 % of the MST-Q climbable set gave no valid measurement on glass (no complete
    /// detachment, photo switch not fired, foot low when the plate arrived: the late snap puts
    /// the plate's arrival into the press-in descent). With 1500 N/m δ_off = 4.6 mm and 99.2 %
    /// of 1000 climbable trajectories (sampler seed 1) are valid (crates/ftfof-platform/README.md).
    pub fn mst_q() -> Self {
        FootParams {
            preset: "mst-q".into(),
            k_foot_npm: Some(1500.0),
            ..Self::mst_q_v0()
        }
    }

    /// The MST-Q placeholder foot of physics-model.md §3.9 (uncalibrated, the default before
    /// issue 16; `foot_preset = "mst-q-v0"` reproduces older runs): l_f = 30 mm, κ = 0.36,
    /// k_foot = 400 N/m.
    pub fn mst_q_v0() -> Self {
        FootParams {
            preset: "mst-q-v0".into(),
            pad_length_m: 0.030,
            kappa: 0.36,
            k_foot_npm: Some(400.0),
            ..Self::mst_m3f_v0()
        }
    }

    /// A foot preset by name.
    pub fn preset(name: &str) -> Result<Self, PlatformError> {
        match name.to_ascii_lowercase().replace('_', "-").as_str() {
            "mst-m3f" => Ok(Self::mst_m3f()),
            "mst-m3f-v0" => Ok(Self::mst_m3f_v0()),
            "mst-q" => Ok(Self::mst_q()),
            "mst-q-v0" => Ok(Self::mst_q_v0()),
            _ => Err(PlatformError::UnknownPreset {
                what: "foot",
                name: name.into(),
                known: "mst-m3f, mst-m3f-v0, mst-q, mst-q-v0",
            }),
        }
    }
}

/// Surface (adhesion plate) parameters. All numbers are estimates, not measurements (a modelling
/// choice, physics-model.md §3.12).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceParams {
    /// Surface id ("glass", "painted", "rough", "custom").
    pub id: String,
    /// Material description.
    pub material: String,
    /// Quasi-static adhesion energy G0, N/m (S/C).
    pub g0_npm: f64,
    /// Relative amplitude σ_G of the heterogeneity field g(a) = 1 + σ_G·ξ(a) (C).
    pub heterogeneity: f64,
    /// Preload saturation force F_sat of φ(F) = φ_min + (1 − φ_min)(1 − exp(−F/F_sat)), N (C).
    pub preload_saturation_n: f64,
    /// Pad contact stiffness k_c, N/m (S/C).
    pub contact_stiffness_npm: f64,
    /// Friction coefficient μ (S/C).
    pub friction: f64,
    /// Roughness Ra, µm, if known (metadata only).
    pub roughness_ra_um: Option<f64>,
}

impl SurfaceParams {
    /// Smooth glass: the best MST seal (G0 = 75 N/m).
    pub fn glass() -> Self {
        SurfaceParams {
            id: "glass".into(),
            material: "float glass".into(),
            g0_npm: 75.0,
            heterogeneity: 0.04,
            preload_saturation_n: 1.5,
            contact_stiffness_npm: 10_000.0,
            friction: 0.9,
            roughness_ra_um: None,
        }
    }

    /// Painted board, the default (G0 = 55 N/m), standing in for the unspecified MST-M3F plate.
    pub fn painted() -> Self {
        SurfaceParams {
            id: "painted".into(),
            material: "painted board".into(),
            g0_npm: 55.0,
            heterogeneity: 0.10,
            preload_saturation_n: 2.0,
            contact_stiffness_npm: 8_000.0,
            friction: 0.7,
            roughness_ra_um: None,
        }
    }

    /// Rough plate: suction leaks, more preload needed, crackly peel (G0 = 25 N/m).
    pub fn rough() -> Self {
        SurfaceParams {
            id: "rough".into(),
            material: "rough plate".into(),
            g0_npm: 25.0,
            heterogeneity: 0.25,
            preload_saturation_n: 4.0,
            contact_stiffness_npm: 6_000.0,
            friction: 0.6,
            roughness_ra_um: None,
        }
    }

    /// A surface preset by name; "custom" needs values from the profile's
    /// `[platform.surface.custom]` table (see [`PlatformParams::from_profile`]).
    pub fn preset(name: &str) -> Result<Self, PlatformError> {
        match name.to_ascii_lowercase().as_str() {
            "glass" => Ok(Self::glass()),
            "painted" => Ok(Self::painted()),
            "rough" => Ok(Self::rough()),
            _ => Err(PlatformError::UnknownPreset {
                what: "surface",
                name: name.into(),
                known: "glass, painted, rough, custom (values in the profile's [platform.surface.custom])",
            }),
        }
    }
}

/// Sets a profile's `[platform] foot_preset` (keeping the rest of its `[platform]` table): how a
/// study, a test or an example runs a built-in robot on another foot preset, e.g.
/// `mst-m3f-v0` (physics-model.md's foot) instead of the Table 2 calibration.
pub fn set_foot_preset(profile: &mut Profile, preset: &str) {
    profile
        .platform
        .get_or_insert_with(toml::Table::new)
        .insert("foot_preset".into(), toml::Value::String(preset.into()));
}

/// The body / IMU mode (physics-model.md §3.7). Phenomenological and calibrated: it does not
/// describe the real MST-M3F structure (a modelling choice).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyParams {
    /// Effective modal mass m_eff, kg (C).
    pub modal_mass_kg: f64,
    /// Natural frequency f_n, Hz (C).
    pub natural_frequency_hz: f64,
    /// Damping ratio ζ_b (C).
    pub damping_ratio: f64,
    /// Fraction of the leg's inertial reaction m_leg·z̈_cmd added to the foot force (C: 0.1).
    pub inertial_fraction: f64,
}

impl Default for BodyParams {
    fn default() -> Self {
        BodyParams {
            modal_mass_kg: 0.03,
            natural_frequency_hz: 90.0,
            damping_ratio: 0.05,
            inertial_fraction: 0.1,
        }
    }
}

impl BodyParams {
    /// The body mode calibrated together with a foot preset: the Table 2 fit of the `mst-m3f`
    /// foot came with m_eff = 0.01044 kg, f_n = 54 Hz, ζ_b = 0.30 (C; the mode is
    /// phenomenological, physics-model.md §3.7); every other preset has the physics-model.md
    /// mode ([`BodyParams::default`]: 0.03 kg, 90 Hz, 0.05).
    pub fn for_foot_preset(preset: &str) -> Self {
        match preset {
            "mst-m3f" => BodyParams {
                modal_mass_kg: 0.01044,
                natural_frequency_hz: 54.0,
                damping_ratio: 0.2997,
                ..BodyParams::default()
            },
            _ => BodyParams::default(),
        }
    }
}

/// The force-sensor and IMU chain (physics-model.md §3.8): low-pass, bias, drift, white noise,
/// quantisation, cross-talk and a constant per-recording delay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorParams {
    /// Sample rate of force sensor and IMU, Hz (S: 1 kHz).
    pub sample_rate_hz: f64,
    /// First-order low-pass corner, Hz (S: 150 Hz).
    pub lowpass_hz: f64,
    /// White-noise standard deviation of each force channel, N (S).
    pub noise_n: f64,
    /// Quantisation step of the force channels, N (S).
    pub quantisation_n: f64,
    /// Standard deviation of the per-recording bias of each force channel, N (S).
    pub bias_sd_n: f64,
    /// Largest absolute bias drift rate, N/s (S; drawn uniformly in ±this).
    pub drift_max_nps: f64,
    /// Cross-talk of F_x into F_z, drawn uniformly in [min, max] (S: 1–2 %).
    pub crosstalk_range: [f64; 2],
    /// Per-recording transport delay τ, drawn uniformly in [min, max] s (C).
    pub delay_range_s: [f64; 2],
    /// Measuring range of the force sensor, ±N (metadata; readings are not clipped).
    pub range_n: f64,
    /// Low-pass corner of the IMU, Hz.
    pub imu_lowpass_hz: f64,
    /// IMU white-noise standard deviation, m/s².
    pub imu_noise_mps2: f64,
    /// IMU quantisation step, m/s².
    pub imu_quantisation_mps2: f64,
}

impl Default for SensorParams {
    fn default() -> Self {
        SensorParams {
            sample_rate_hz: 1000.0,
            lowpass_hz: 150.0,
            noise_n: 0.03,
            quantisation_n: 0.005,
            bias_sd_n: 0.05,
            drift_max_nps: 0.02,
            crosstalk_range: [0.01, 0.02],
            delay_range_s: [0.005, 0.025],
            range_n: 150.0,
            imu_lowpass_hz: 150.0,
            imu_noise_mps2: 0.5,
            imu_quantisation_mps2: 0.001,
        }
    }
}

/// Everything the virtual platform needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlatformParams {
    /// Robot profile name (metadata).
    pub profile: String,
    /// Foot, film and leg.
    pub foot: FootParams,
    /// Adhesion plate.
    pub surface: SurfaceParams,
    /// Body / IMU mode.
    pub body: BodyParams,
    /// Sensor chain.
    pub sensor: SensorParams,
    /// The platform's initial pre-pressure a, N (P(≈): the profile's optimal pre-pressure).
    pub preload_n: f64,
    /// Hold at the landing point after T, s, during which the pre-pressure settles.
    pub dwell_s: f64,
    /// Photo-switch height above the plate top, m (P: more than 2 mm).
    pub switch_height_m: f64,
    /// Latency from the switch to the module's start, s (C).
    pub module_latency_s: f64,
    /// Linear-module speed, m/s (C; latency + travel/speed = t_plate ≈ 0.15 s for 0.12 m).
    pub module_speed_mps: f64,
    /// Module travel = landing x − start x, m (from the profile).
    pub module_travel_m: f64,
    /// Dynamic sub-steps per sample for landing and IMU (physics-model.md: 20).
    pub substeps: usize,
    /// Iteration cap of the bracketed peel-front solve (physics-model.md budgets a 40-step
    /// bisection; the Illinois solve used here reaches a 0.1 nm bracket in far fewer).
    pub bisection_iterations: usize,
    /// Contact damping ratio factor: c_c = factor·2·sqrt(k_c·m_leg) (S/C: 0.2).
    pub contact_damping_factor: f64,
    /// Penetration over which contact damping ramps in, m (C: 0.2 mm, Hunt–Crossley spirit).
    pub contact_ramp_m: f64,
    /// Sliding length scale s0 of the adhesion quality Q = φ(max F_p)·exp(−s_slide/s0), m (C).
    pub slide_scale_m: f64,
    /// Number of sinusoids of the heterogeneity field ξ(a) (C: 6–8).
    pub heterogeneity_modes: usize,
    /// Wavelength range of the heterogeneity field, m (C: 0.8–5 mm).
    pub heterogeneity_wavelength_m: [f64; 2],
    /// Velocity limit V_pl (x, z) for the `velocity_limit_exceeded` flag, m/s (P).
    pub velocity_limit_mps: Option<[f64; 2]>,
}

impl PlatformParams {
    /// Parameters with the given foot and surface and the other defaults of physics-model.md.
    pub fn new(foot: FootParams, surface: SurfaceParams) -> Self {
        let body = BodyParams::for_foot_preset(&foot.preset);
        PlatformParams {
            profile: "MST-M3F".into(),
            foot,
            surface,
            body,
            sensor: SensorParams::default(),
            preload_n: 5.0,
            dwell_s: 0.2,
            switch_height_m: 0.002,
            module_latency_s: 0.03,
            module_speed_mps: 1.0,
            module_travel_m: 0.12,
            substeps: 20,
            bisection_iterations: 40,
            contact_damping_factor: 0.2,
            contact_ramp_m: 0.2e-3,
            slide_scale_m: 0.005,
            heterogeneity_modes: 7,
            heterogeneity_wavelength_m: [0.8e-3, 5.0e-3],
            velocity_limit_mps: Some([0.80, 0.77]),
        }
    }

    /// Parameters for a robot profile and a surface preset name ("glass", "painted", "rough",
    /// or "custom"). The foot preset follows the profile (MST-Q → "mst-q", otherwise
    /// "mst-m3f") unless `[platform] foot_preset` says otherwise; pad length, minimum bend radius,
    /// pre-pressure, module travel and velocity limit come from the profile; the profile's
    /// `[platform]` table then overrides values. Unknown keys are errors naming the key.
    pub fn from_profile(profile: &Profile, surface: &str) -> Result<Self, PlatformError> {
        let table = profile.platform.clone().unwrap_or_default();
        let mut preset = if profile.name.eq_ignore_ascii_case("MST-Q") {
            "mst-q".to_string()
        } else {
            "mst-m3f".to_string()
        };
        for (k, v) in &table {
            if k == "foot_preset" {
                preset = v
                    .as_str()
                    .ok_or_else(|| PlatformError::ProfileValue {
                        key: "platform.foot_preset".into(),
                        why: "must be a string (\"mst-m3f\" or \"mst-q\")".into(),
                    })?
                    .to_string();
            }
        }
        let mut foot = FootParams::preset(&preset)?;
        foot.pad_length_m = profile.foot.pad_length_m;
        foot.min_bend_radius_m = profile.foot.min_bend_radius_m;
        let surf = if surface.eq_ignore_ascii_case("custom") {
            SurfaceParams {
                id: "custom".into(),
                material: "custom".into(),
                ..SurfaceParams::painted()
            }
        } else {
            SurfaceParams::preset(surface)?
        };
        let mut p = PlatformParams::new(foot, surf);
        p.profile = profile.name.clone();
        p.preload_n = profile.optimal_prepressure_n;
        p.module_travel_m = (profile.landing.x - profile.start.x).abs();
        p.velocity_limit_mps = Some(profile.limits.velocity_mps);
        let mut custom_given = false;
        for (k, v) in &table {
            match k.as_str() {
                "foot_preset" => {}
                "foot" => apply_foot(&mut p.foot, sub_table(v, "platform.foot")?)?,
                "surface" => {
                    let t = sub_table(v, "platform.surface")?;
                    for (sk, sv) in t {
                        match sk.as_str() {
                            "custom" => {
                                custom_given = true;
                                if p.surface.id == "custom" {
                                    apply_surface(
                                        &mut p.surface,
                                        sub_table(sv, "platform.surface.custom")?,
                                    )?;
                                } else {
                                    // Still validated, so a typo is found whichever surface runs.
                                    let mut scratch = SurfaceParams::painted();
                                    apply_surface(
                                        &mut scratch,
                                        sub_table(sv, "platform.surface.custom")?,
                                    )?;
                                }
                            }
                            other => {
                                return Err(PlatformError::UnknownKey {
                                    key: format!("platform.surface.{other}"),
                                    known: "custom".into(),
                                });
                            }
                        }
                    }
                }
                "body" => apply_body(&mut p.body, sub_table(v, "platform.body")?)?,
                "sensor" => apply_sensor(&mut p.sensor, sub_table(v, "platform.sensor")?)?,
                "dwell_s" => p.dwell_s = number(v, "platform.dwell_s")?,
                "module_latency_s" => p.module_latency_s = number(v, "platform.module_latency_s")?,
                "module_speed_mps" => p.module_speed_mps = number(v, "platform.module_speed_mps")?,
                "switch_height_m" => p.switch_height_m = number(v, "platform.switch_height_m")?,
                other => {
                    return Err(PlatformError::UnknownKey {
                        key: format!("platform.{other}"),
                        known: "foot_preset, foot, surface, body, sensor, dwell_s, module_latency_s, module_speed_mps, switch_height_m".into(),
                    });
                }
            }
        }
        if p.surface.id == "custom" && !custom_given {
            return Err(PlatformError::ProfileValue {
                key: "platform.surface.custom".into(),
                why: "surface `custom` needs a [platform.surface.custom] table in the profile"
                    .into(),
            });
        }
        p.validate()?;
        Ok(p)
    }

    /// The series stiffness k_ser = (1/k_leg + 1/k_c + 1/k_foot)⁻¹, N/m.
    pub fn series_stiffness_npm(&self) -> f64 {
        let mut c = 1.0 / self.foot.k_leg_npm + 1.0 / self.surface.contact_stiffness_npm;
        if let Some(kf) = self.foot.k_foot_npm {
            c += 1.0 / kf;
        }
        1.0 / c
    }

    /// The plate-top offset δ_off = a / k_ser, m: with it the static force at z_cmd = 0 equals
    /// the platform's initial pre-pressure a (how the platform is zeroed).
    pub fn plate_offset_m(&self) -> f64 {
        self.preload_n / self.series_stiffness_npm()
    }

    /// Preload factor φ(F) = φ_min + (1 − φ_min)(1 − exp(−F/F_sat)) (a modelling choice).
    pub fn preload_factor(&self, preload_n: f64) -> f64 {
        let pm = self.foot.phi_min;
        pm + (1.0 - pm) * (1.0 - (-preload_n.max(0.0) / self.surface.preload_saturation_n).exp())
    }

    /// Time from the photo switch to the plate being ready at the landing point, s.
    pub fn plate_transfer_s(&self) -> f64 {
        self.module_latency_s + self.module_travel_m / self.module_speed_mps
    }

    /// Checks every value (finite, in range); the error names the parameter.
    pub fn validate(&self) -> Result<(), PlatformError> {
        let f = &self.foot;
        let s = &self.surface;
        let b = &self.body;
        let c = &self.sensor;
        let positive = [
            ("foot.pad_length_m", f.pad_length_m),
            ("foot.pad_width_m", f.pad_width_m),
            ("foot.a0_m", f.a0_m),
            ("foot.process_zone_m", f.process_zone_m),
            ("foot.ea_n", f.ea_n),
            ("foot.bending_stiffness_nm", f.bending_stiffness_nm),
            ("foot.min_bend_radius_m", f.min_bend_radius_m),
            ("foot.k_leg_npm", f.k_leg_npm),
            ("foot.m_leg_kg", f.m_leg_kg),
            ("foot.servo_damping_ratio", f.servo_damping_ratio),
            ("foot.rate_v_star_mps", f.rate_v_star_mps),
            ("foot.rate_exponent", f.rate_exponent),
            ("foot.film_thickness_m", f.film_thickness_m),
            ("foot.adhesion_scale", f.adhesion_scale),
            ("surface.g0_npm", s.g0_npm),
            ("surface.preload_saturation_n", s.preload_saturation_n),
            ("surface.contact_stiffness_npm", s.contact_stiffness_npm),
            ("body.modal_mass_kg", b.modal_mass_kg),
            ("body.natural_frequency_hz", b.natural_frequency_hz),
            ("sensor.sample_rate_hz", c.sample_rate_hz),
            ("sensor.lowpass_hz", c.lowpass_hz),
            ("sensor.quantisation_n", c.quantisation_n),
            ("sensor.range_n", c.range_n),
            ("sensor.imu_lowpass_hz", c.imu_lowpass_hz),
            ("sensor.imu_quantisation_mps2", c.imu_quantisation_mps2),
            ("preload_n", self.preload_n),
            ("module_speed_mps", self.module_speed_mps),
            ("switch_height_m", self.switch_height_m),
            ("contact_ramp_m", self.contact_ramp_m),
            ("slide_scale_m", self.slide_scale_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(PlatformError::InvalidParameter {
                    name: name.into(),
                    value: v,
                    why: "must be finite and > 0",
                });
            }
        }
        let non_negative = [
            ("foot.kappa", f.kappa),
            ("foot.release_sag_m", f.release_sag_m),
            ("foot.beta_theta", f.beta_theta),
            ("foot.mode_mix", f.mode_mix),
            ("surface.heterogeneity", s.heterogeneity),
            ("surface.friction", s.friction),
            ("body.damping_ratio", b.damping_ratio),
            ("body.inertial_fraction", b.inertial_fraction),
            ("sensor.noise_n", c.noise_n),
            ("sensor.bias_sd_n", c.bias_sd_n),
            ("sensor.drift_max_nps", c.drift_max_nps),
            ("sensor.imu_noise_mps2", c.imu_noise_mps2),
            ("dwell_s", self.dwell_s),
            ("module_latency_s", self.module_latency_s),
            ("module_travel_m", self.module_travel_m),
            ("contact_damping_factor", self.contact_damping_factor),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PlatformError::InvalidParameter {
                    name: name.into(),
                    value: v,
                    why: "must be finite and >= 0",
                });
            }
        }
        if !(f.phi_min.is_finite() && (0.0..=1.0).contains(&f.phi_min)) {
            return Err(PlatformError::InvalidParameter {
                name: "foot.phi_min".into(),
                value: f.phi_min,
                why: "must be in [0, 1]",
            });
        }
        if f.pad_dir != 1.0 && f.pad_dir != -1.0 {
            return Err(PlatformError::InvalidParameter {
                name: "foot.pad_dir".into(),
                value: f.pad_dir,
                why: "must be +1 (pad ahead of the foot point) or -1",
            });
        }
        if let Some(kf) = f.k_foot_npm
            && !(kf.is_finite() && kf > 0.0)
        {
            return Err(PlatformError::InvalidParameter {
                name: "foot.k_foot_npm".into(),
                value: kf,
                why: "must be finite and > 0",
            });
        }
        if f.a0_m + f.process_zone_m >= f.pad_length_m {
            return Err(PlatformError::InvalidParameter {
                name: "foot.a0_m".into(),
                value: f.a0_m,
                why: "a0 + process zone must be shorter than the pad length",
            });
        }
        for (name, r) in [
            ("sensor.crosstalk_range", c.crosstalk_range),
            ("sensor.delay_range_s", c.delay_range_s),
            (
                "heterogeneity_wavelength_m",
                self.heterogeneity_wavelength_m,
            ),
        ] {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] >= 0.0 && r[0] <= r[1]) {
                return Err(PlatformError::InvalidParameter {
                    name: name.into(),
                    value: r[0],
                    why: "must be a finite range [min, max] with 0 <= min <= max",
                });
            }
        }
        if self.heterogeneity_wavelength_m[0] <= 0.0 {
            return Err(PlatformError::InvalidParameter {
                name: "heterogeneity_wavelength_m".into(),
                value: self.heterogeneity_wavelength_m[0],
                why: "wavelengths must be > 0",
            });
        }
        if self.substeps == 0 || self.bisection_iterations == 0 || self.heterogeneity_modes == 0 {
            return Err(PlatformError::InvalidParameter {
                name: "substeps / bisection_iterations / heterogeneity_modes".into(),
                value: 0.0,
                why: "must be at least 1",
            });
        }
        if let Some(v) = self.velocity_limit_mps
            && !(v[0].is_finite() && v[1].is_finite() && v[0] > 0.0 && v[1] > 0.0)
        {
            return Err(PlatformError::InvalidParameter {
                name: "velocity_limit_mps".into(),
                value: v[0],
                why: "must be finite and > 0",
            });
        }
        Ok(())
    }
}

fn sub_table<'a>(v: &'a toml::Value, key: &str) -> Result<&'a toml::Table, PlatformError> {
    v.as_table().ok_or_else(|| PlatformError::ProfileValue {
        key: key.into(),
        why: "must be a table".into(),
    })
}

fn number(v: &toml::Value, key: &str) -> Result<f64, PlatformError> {
    let x = match v {
        toml::Value::Float(f) => *f,
        toml::Value::Integer(i) => *i as f64,
        _ => {
            return Err(PlatformError::ProfileValue {
                key: key.into(),
                why: "must be a number".into(),
            });
        }
    };
    if !x.is_finite() {
        return Err(PlatformError::ProfileValue {
            key: key.into(),
            why: "must be finite".into(),
        });
    }
    Ok(x)
}

fn unknown(prefix: &str, key: &str, known: &[&str]) -> PlatformError {
    PlatformError::UnknownKey {
        key: format!("{prefix}.{key}"),
        known: known.join(", "),
    }
}

fn apply_foot(f: &mut FootParams, t: &toml::Table) -> Result<(), PlatformError> {
    const KNOWN: [&str; 20] = [
        "pad_width_m",
        "release_sag_m",
        "a0_m",
        "process_zone_m",
        "ea_n",
        "bending_stiffness_nm",
        "k_leg_npm",
        "m_leg_kg",
        "servo_damping_ratio",
        "k_foot_npm",
        "kappa",
        "pad_dir",
        "rate_v_star_mps",
        "rate_exponent",
        "beta_theta",
        "phi_min",
        "film_thickness_m",
        "mode_mix",
        "release",
        "adhesion_scale",
    ];
    for (k, v) in t {
        let key = format!("platform.foot.{k}");
        if k == "release" {
            f.release = match v.as_str() {
                Some("snap") => ReleaseModel::Snap,
                Some("ligament") => ReleaseModel::Ligament,
                _ => {
                    return Err(PlatformError::ProfileValue {
                        key,
                        why: format!("must be \"snap\" or \"ligament\", got {v}"),
                    });
                }
            };
            continue;
        }
        let x = number(v, &key)?;
        match k.as_str() {
            "pad_width_m" => f.pad_width_m = x,
            "release_sag_m" => f.release_sag_m = x,
            "a0_m" => f.a0_m = x,
            "process_zone_m" => f.process_zone_m = x,
            "ea_n" => f.ea_n = x,
            "bending_stiffness_nm" => f.bending_stiffness_nm = x,
            "k_leg_npm" => f.k_leg_npm = x,
            "m_leg_kg" => f.m_leg_kg = x,
            "servo_damping_ratio" => f.servo_damping_ratio = x,
            "k_foot_npm" => f.k_foot_npm = Some(x),
            "kappa" => f.kappa = x,
            "pad_dir" => f.pad_dir = x,
            "rate_v_star_mps" => f.rate_v_star_mps = x,
            "rate_exponent" => f.rate_exponent = x,
            "beta_theta" => f.beta_theta = x,
            "phi_min" => f.phi_min = x,
            "film_thickness_m" => f.film_thickness_m = x,
            "mode_mix" => f.mode_mix = x,
            "adhesion_scale" => f.adhesion_scale = x,
            _ => return Err(unknown("platform.foot", k, &KNOWN)),
        }
    }
    Ok(())
}

fn apply_surface(s: &mut SurfaceParams, t: &toml::Table) -> Result<(), PlatformError> {
    const KNOWN: [&str; 7] = [
        "g0_npm",
        "heterogeneity",
        "preload_saturation_n",
        "contact_stiffness_npm",
        "friction",
        "roughness_ra_um",
        "material",
    ];
    for (k, v) in t {
        let key = format!("platform.surface.custom.{k}");
        if k == "material" {
            s.material = v
                .as_str()
                .ok_or_else(|| PlatformError::ProfileValue {
                    key: key.clone(),
                    why: "must be a string".into(),
                })?
                .into();
            continue;
        }
        let x = number(v, &key)?;
        match k.as_str() {
            "g0_npm" => s.g0_npm = x,
            "heterogeneity" => s.heterogeneity = x,
            "preload_saturation_n" => s.preload_saturation_n = x,
            "contact_stiffness_npm" => s.contact_stiffness_npm = x,
            "friction" => s.friction = x,
            "roughness_ra_um" => s.roughness_ra_um = Some(x),
            _ => return Err(unknown("platform.surface.custom", k, &KNOWN)),
        }
    }
    Ok(())
}

fn apply_body(b: &mut BodyParams, t: &toml::Table) -> Result<(), PlatformError> {
    const KNOWN: [&str; 4] = [
        "modal_mass_kg",
        "natural_frequency_hz",
        "damping_ratio",
        "inertial_fraction",
    ];
    for (k, v) in t {
        let x = number(v, &format!("platform.body.{k}"))?;
        match k.as_str() {
            "modal_mass_kg" => b.modal_mass_kg = x,
            "natural_frequency_hz" => b.natural_frequency_hz = x,
            "damping_ratio" => b.damping_ratio = x,
            "inertial_fraction" => b.inertial_fraction = x,
            _ => return Err(unknown("platform.body", k, &KNOWN)),
        }
    }
    Ok(())
}

fn apply_sensor(s: &mut SensorParams, t: &toml::Table) -> Result<(), PlatformError> {
    const KNOWN: [&str; 10] = [
        "lowpass_hz",
        "noise_n",
        "quantisation_n",
        "bias_sd_n",
        "drift_max_nps",
        "delay_min_s",
        "delay_max_s",
        "imu_lowpass_hz",
        "imu_noise_mps2",
        "range_n",
    ];
    for (k, v) in t {
        let x = number(v, &format!("platform.sensor.{k}"))?;
        match k.as_str() {
            "lowpass_hz" => s.lowpass_hz = x,
            "noise_n" => s.noise_n = x,
            "quantisation_n" => s.quantisation_n = x,
            "bias_sd_n" => s.bias_sd_n = x,
            "drift_max_nps" => s.drift_max_nps = x,
            "delay_min_s" => s.delay_range_s[0] = x,
            "delay_max_s" => s.delay_range_s[1] = x,
            "imu_lowpass_hz" => s.imu_lowpass_hz = x,
            "imu_noise_mps2" => s.imu_noise_mps2 = x,
            "range_n" => s.range_n = x,
            _ => return Err(unknown("platform.sensor", k, &KNOWN)),
        }
    }
    Ok(())
}
