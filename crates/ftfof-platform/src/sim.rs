//! The virtual platform: physics-model.md §3, phases A–D, the body/IMU mode and the sensor chain.
//!
//! One call of [`simulate`] runs one trial: the commanded foot trajectory (any [`FootCurve`],
//! evaluated analytically at the sensor's sample instants) goes through
//!
//! * **Phase A** (quasi-static): unloading the pre-pressure, F_z = −k_ser·(δ_off − z_cmd) while
//!   the hinge is below the plate top;
//! * **Phase B** (quasi-static, one solve per sample): the hinged-strip peel through the leg's
//!   compliance, Kendall's elastic peel energy plus a stiff-film (cantilever) term against a
//!   rate-, preload- and position-dependent adhesion energy, with the peel front found by
//!   bisection;
//! * **Phase C**: snap-off when the bonded length left is shorter than the process zone, the
//!   photo switch, and the linear module carrying the plate to the landing point;
//! * **Phase D** (dynamic, sub-stepped): the landing on the moved plate, a servo spring-damper
//!   leg with reflected mass on a Kelvin–Voigt contact, which gives the pre-pressure;
//! * the body/IMU mode driven by the foot force, and the sensor chain (low-pass, bias, drift,
//!   noise, quantisation, cross-talk, a per-recording delay).
//!
//! Established physics (physics-model.md §3.12): Kendall's energy balance, the rate law's form,
//! preload-then-saturate, the elastica tip curvature and small-slope cantilever formulas, the
//! peak acceleration of a force step, Kelvin–Voigt contact, the sensor models. Every other
//! ingredient is a **modelling choice** and is marked so where it is implemented.

use crate::error::PlatformError;
use crate::params::{PlatformParams, ReleaseModel};
use ftfof_core::{FootCurve, KinematicState, Point3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Version of the simulator written into virtual recordings (model 2: the touchdown waits for
/// the plate, issue 14 §5, and `pet_overbend` is the film's elastica radius, issue 23).
pub const SIMULATOR_VERSION: &str =
    concat!("ftfof-platform ", env!("CARGO_PKG_VERSION"), " model 2");

/// Flags of one trial (physics-model.md §3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct TrialFlags {
    /// The peel front never reached l_f − l_pz: the pad did not detach completely.
    pub no_complete_detachment: bool,
    /// The commanded foot was already below δ_off + 0.1 mm when the plate arrived at the
    /// landing point (the real platform would mis-measure the pre-pressure).
    pub foot_low_when_plate_arrived: bool,
    /// The film's smallest bend radius during the peel ([`film_bend_radius`], the tensioned
    /// elastica between the peel front and the hinge) fell below its minimum bend radius f_c
    /// (permanent deformation of the PET film).
    pub pet_overbend: bool,
    /// The commanded velocity exceeded V_pl in x or z.
    pub velocity_limit_exceeded: bool,
    /// The pad detached but the photo switch never fired (the pad never rose 2 mm above the
    /// plate), so the plate was never moved and no pre-pressure was measured.
    pub photo_switch_not_fired: bool,
}

impl TrialFlags {
    /// True when the recording cannot serve as a training sample: no complete detachment, no
    /// photo switch, or a foot that was already low when the plate arrived.
    pub fn invalidates_measurement(&self) -> bool {
        self.no_complete_detachment
            || self.foot_low_when_plate_arrived
            || self.photo_switch_not_fired
    }

    /// Names of the flags that are set.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.no_complete_detachment {
            v.push("no_complete_detachment");
        }
        if self.foot_low_when_plate_arrived {
            v.push("foot_low_when_plate_arrived");
        }
        if self.pet_overbend {
            v.push("pet_overbend");
        }
        if self.velocity_limit_exceeded {
            v.push("velocity_limit_exceeded");
        }
        if self.photo_switch_not_fired {
            v.push("photo_switch_not_fired");
        }
        v
    }
}

/// Event times of one trial, s (None when the event did not happen).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrialEvents {
    /// Start of the detachment motion (t = 0).
    pub t_detach_start: Option<f64>,
    /// First advance of the peel front.
    pub t_peel_start: Option<f64>,
    /// Snap-off (complete detachment).
    pub t_detach: Option<f64>,
    /// Photo switch 0 → 1.
    pub t_switch: Option<f64>,
    /// The linear module starts moving.
    pub t_plate_move_start: Option<f64>,
    /// The plate is at the landing point.
    pub t_plate_ready: Option<f64>,
    /// First contact of the foot with the moved plate.
    pub t_touchdown: Option<f64>,
    /// End of the recording (T + dwell).
    pub t_end: Option<f64>,
}

/// Diagnostics of one trial (physics-model.md §3.1).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Diagnostics {
    /// Normal force carried at the moment of final release, N.
    pub release_tension_n: Option<f64>,
    /// Adhesion quality Q = φ(max F_p)·exp(−s_slide/s0) for the next stance (a modelling
    /// choice).
    pub adhesion_quality: Option<f64>,
    /// Distance slid under load at landing, m.
    pub slide_distance_m: f64,
    /// Smallest fold-back turn radius R_geo = z_h/(1 − cos θ) seen during a fold-back peel, m
    /// (the geometric room for the turn at the hinge height; a diagnostic, not the flag).
    pub min_fold_back_radius_m: Option<f64>,
    /// Smallest bend radius of the PET film during the peel, m ([`film_bend_radius`] of every
    /// peel step; None when the film never carried tension, i.e. stayed unbent).
    pub min_film_bend_radius_m: Option<f64>,
    /// Smallest elastica tip radius R_tip = sqrt(D/(2G_c)) during the peel, m (diagnostic
    /// only: it is below f_c for most surfaces, physics-model.md §3.10 "flag bug to avoid").
    pub min_tip_radius_m: Option<f64>,
    /// Plate-top offset δ_off, m.
    pub plate_offset_m: f64,
    /// Peel front at the end of the trial, m.
    pub final_peel_front_m: f64,
    /// Largest true normal pull before complete detachment, N.
    pub max_fd_true_n: f64,
    /// Largest true pre-pressure on the moved plate, N.
    pub max_fp_true_n: f64,
    /// Largest |a_body| of the IMU mode after the IMU low-pass, without noise, m/s².
    pub max_body_accel_mps2: f64,
}

/// The random draws of one recording (the simulator's ground truth for tests).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorDraws {
    /// Transport delay τ of the force channels, s.
    pub delay_s: f64,
    /// Bias of fx, fy, fz, N.
    pub bias_n: [f64; 3],
    /// Bias drift of fx, fy, fz, N/s.
    pub drift_nps: [f64; 3],
    /// Cross-talk of F_x into F_z.
    pub crosstalk: f64,
    /// Tare reading of fx, fy, fz taken on the unloaded plate before the trial, N.
    pub tare_n: [f64; 3],
}

/// One simulated trial: true and sensed series on the sensor's 1 kHz grid, events, flags,
/// diagnostics and the recording's random draws.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// The trial's seed.
    pub seed: u64,
    /// Duration T of the commanded trajectory, s.
    pub duration_s: f64,
    /// Sample period, s.
    pub dt_s: f64,
    /// Sample instants, s (0 … T + dwell).
    pub t_s: Vec<f64>,
    /// Commanded foot x, m.
    pub x_cmd_m: Vec<f64>,
    /// Commanded foot z, m.
    pub z_cmd_m: Vec<f64>,
    /// Commanded foot velocity x, m/s.
    pub vx_cmd_mps: Vec<f64>,
    /// Commanded foot velocity z, m/s.
    pub vz_cmd_mps: Vec<f64>,
    /// Phase label: 0 detachment, 1 swing, 2 adhesion (and the dwell).
    pub phase: Vec<u8>,
    /// True tangential force on the plate, N.
    pub fx_true_n: Vec<f64>,
    /// True normal force on the plate (pull positive), N.
    pub fz_true_n: Vec<f64>,
    /// Sensed fx, N.
    pub fx_n: Vec<f64>,
    /// Sensed fy, N.
    pub fy_n: Vec<f64>,
    /// Sensed fz, N.
    pub fz_n: Vec<f64>,
    /// Photo switch (0/1).
    pub photo_switch: Vec<u8>,
    /// Position of the linear module along its travel, m.
    pub module_pos_m: Vec<f64>,
    /// True body acceleration after the IMU low-pass (no noise), m/s².
    pub accel_true_mps2: Vec<f64>,
    /// Sensed IMU acceleration x, y, z, m/s² (the body mode acts along z).
    pub accel_mps2: [Vec<f64>; 3],
    /// Peel front a(t), m.
    pub peel_front_m: Vec<f64>,
    /// Peel angle θ(t), rad (NaN when the hinge is on the plate or the pad is detached).
    pub peel_angle_rad: Vec<f64>,
    /// Events.
    pub events: TrialEvents,
    /// Flags.
    pub flags: TrialFlags,
    /// Diagnostics.
    pub diagnostics: Diagnostics,
    /// Random draws of the recording.
    pub draws: SensorDraws,
}

/// Derives the seed of trial `index` from the master seed (SplitMix64 finaliser of both), so a
/// trial's draws never depend on which thread runs it or in what order.
pub fn trial_seed(master: u64, index: u64) -> u64 {
    let mut z = master ^ index.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Standard normal deviates (polar Box–Muller), both of each pair used (the stream is a fixed
/// function of the seed).
struct Normal {
    spare: Option<f64>,
}

impl Normal {
    fn new() -> Self {
        Normal { spare: None }
    }

    fn sample(&mut self, rng: &mut ChaCha8Rng) -> f64 {
        if let Some(v) = self.spare.take() {
            return v;
        }
        // Marsaglia's polar form of Box–Muller: no trigonometric call.
        loop {
            let u = 2.0 * rng.random::<f64>() - 1.0;
            let v = 2.0 * rng.random::<f64>() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * s.ln() / s).sqrt();
                self.spare = Some(v * f);
                return u * f;
            }
        }
    }
}

/// The surface heterogeneity g(a) = max(0.05, 1 + σ_G·ξ(a)), tabulated at 25 µm and read by
/// linear interpolation. ξ is a sum of K sinusoids of random wavelength (0.8–5 mm) and random
/// phase, scaled to unit variance, seeded per recording. **Modelling choice** (physics-model.md
/// §3.4, §3.12); the floor at 0.05 only matters for custom σ_G above ≈ 0.25.
#[derive(Debug, Clone)]
struct Heterogeneity {
    table: Vec<f64>,
    inv_step: f64,
}

impl Heterogeneity {
    const STEP_M: f64 = 25e-6;

    fn new(rng: &mut ChaCha8Rng, p: &PlatformParams) -> Self {
        let k = p.heterogeneity_modes;
        let [lmin, lmax] = p.heterogeneity_wavelength_m;
        let modes: Vec<(f64, f64)> = (0..k)
            .map(|_| {
                let lambda = lmin + (lmax - lmin) * rng.random::<f64>();
                let phase = 2.0 * PI * rng.random::<f64>();
                (lambda, phase)
            })
            .collect();
        let n = (p.foot.pad_length_m / Self::STEP_M).ceil() as usize + 2;
        let mut table = vec![0.0; n];
        let amp = (2.0 / k as f64).sqrt() * p.surface.heterogeneity;
        for (lambda, phase) in modes {
            // sin(phase + j·w) by rotation: no trigonometric call per table entry.
            let w = 2.0 * PI * Self::STEP_M / lambda;
            let (sw, cw) = w.sin_cos();
            let (mut s, mut c) = phase.sin_cos();
            for v in table.iter_mut() {
                *v += amp * s;
                let s2 = s * cw + c * sw;
                c = c * cw - s * sw;
                s = s2;
            }
        }
        for v in table.iter_mut() {
            *v = (1.0 + *v).max(0.05);
        }
        Heterogeneity {
            table,
            inv_step: 1.0 / Self::STEP_M,
        }
    }

    #[inline]
    fn at(&self, a: f64) -> f64 {
        let u = (a.max(0.0)) * self.inv_step;
        let i = (u as usize).min(self.table.len() - 2);
        let f = (u - i as f64).min(1.0);
        self.table[i] + f * (self.table[i + 1] - self.table[i])
    }
}

/// The state of the free arm for one peel-front position.
#[derive(Debug, Clone, Copy)]
struct Arm {
    /// Kendall energy release rate G_K, N/m.
    gk: f64,
    /// Stiff-film energy release rate G_B, N/m.
    gb: f64,
    /// cos θ.
    cos_t: f64,
    /// Normal force on the plate, N.
    fz: f64,
    /// Tangential force on the plate, N.
    fx: f64,
    /// Arm tension T, N.
    tension: f64,
    /// Chord length from the peel front to the hinge, m.
    chord: f64,
}

impl Arm {
    /// The shear share of the loading at the peel front, for the mixed-mode factor: the in-plane
    /// share of the arm tension, max(cos θ, 0), weighted by the membrane (Kendall) share of the
    /// drive, G_K/(G_K + G_B). Why the weight: at initiation the chord angle is small only
    /// because the hinge has barely left the plate; the load there is the stiff film's bending
    /// (a cantilever opening its tip, mode I), not a tension dragging along the interface.
    #[inline]
    fn shear(&self) -> f64 {
        let drive = self.gk + self.gb;
        if drive > 0.0 {
            self.cos_t.max(0.0) * self.gk / drive
        } else {
            0.0
        }
    }
}

/// Constants of the peel solve.
struct Peel<'a> {
    pad_dir: f64,
    l_f: f64,
    b: f64,
    ea: f64,
    d: f64,
    db: f64,
    k: f64,
    g0: f64,
    v_star: f64,
    n: f64,
    beta: f64,
    mode_mix: f64,
    /// The cohesive-ligament release ([`crate::params::ReleaseModel::Ligament`]) is on.
    ligament: bool,
    /// Process-zone length l_pz, m.
    l_pz: f64,
    field: &'a Heterogeneity,
}

impl Peel<'_> {
    /// The hinged strip (a **modelling choice** that reproduces the paper's P10 circle and l_d):
    /// the foot hinge holds the rear end of the pad, the free arm of unstretched length s = a
    /// runs to the peel front q = (pad_dir·a, 0), and an isotropic leg spring k (**modelling
    /// choice**) is in series with the strip's tensile stiffness EA.
    #[inline]
    fn arm(&self, a: f64, xh: f64, zh: f64) -> Arm {
        let dx = xh - self.pad_dir * a;
        let dist = (dx * dx + zh * zh).sqrt();
        let cos_t = -self.pad_dir * dx / dist;
        let sin_e = zh / dist;
        let s = a;
        let t = if zh <= 0.0 || dist <= s {
            0.0
        } else {
            let l = (self.k * dist + self.ea) / (self.k + self.ea / s);
            self.k * (dist - l)
        };
        // Kendall (1975), established: G_K = (T/b)(1 − cos θ) + (T/b)²/(2EA/b).
        let tb = t / self.b;
        let gk = tb * (1.0 - cos_t) + tb * tb * self.b / (2.0 * self.ea);
        // Stiff-film (small-slope cantilever, established) in series with the leg; adding G_B to
        // G_K is a **modelling choice** (valid in its two limits).
        let ell = (self.pad_dir * a - xh).abs().max(1e-4);
        let h = zh.min(0.5 * ell).max(0.0);
        let fb = 3.0 * self.db * h / (ell * ell * ell + 3.0 * self.db / self.k);
        let kappa_tip = fb * ell / self.db;
        let gb = 0.5 * self.d * kappa_tip * kappa_tip;
        Arm {
            gk,
            gb,
            cos_t,
            fz: t * sin_e + fb,
            fx: -self.pad_dir * t * cos_t,
            tension: t,
            chord: dist,
        }
    }

    /// The resistance G_c(a, v) = G0·φ(F_pre)·g(a)·(1 + (v/v*)^n)·(1 + β_θ(1 − cos θ)/2)
    /// ·(1 + β_ψ·s²), with s the shear share of the loading ([`Arm::shear`]).
    /// The rate law's form is established (physics-model.md R1); β_θ bending dissipation, the
    /// heterogeneity g(a) and the mixed-mode factor's form are **modelling choices** (that an
    /// interface is tougher the larger the shear share of the loading is established: Hutchinson
    /// & Suo 1992; the shear share of the arm tension at the front is cos θ, zero from 90° on).
    #[inline]
    fn resistance(&self, a: f64, v: f64, cos_t: f64, shear: f64) -> f64 {
        let rate = if v > 0.0 {
            1.0 + (v / self.v_star).powf(self.n)
        } else {
            1.0
        };
        self.g0
            * self.field.at(a)
            * rate
            * (1.0 + 0.5 * self.beta * (1.0 - cos_t))
            * (1.0 + self.mode_mix * shear * shear)
            * self.ligament_share(a)
    }

    /// The share of the full process zone still bonded ahead of a front at `a`: 1 until the
    /// process zone reaches the pad's end, then (l_f − a)/l_pz (the cohesive ligament's
    /// resistance, a **modelling choice**; always 1 with the snap release).
    #[inline]
    fn ligament_share(&self, a: f64) -> f64 {
        if self.ligament {
            ((self.l_f - a) / self.l_pz).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// Advances the peel front from `a` for a step of `dt`: the root a' ∈ (a, l_f] of
    /// G_K(a') + G_B(a') = G_c(a', (a' − a)/dt), or l_f when the drive still wins there
    /// (catastrophic). A bracketed solve (Illinois regula falsi, which keeps the bracket like
    /// bisection but converges superlinearly) to a 0.1 nm bracket, at most `iters` iterations.
    fn advance(&self, a: f64, xh: f64, zh: f64, dt: f64, iters: usize) -> f64 {
        let f = |ap: f64| {
            let s = self.arm(ap, xh, zh);
            s.gk + s.gb - self.resistance(ap, (ap - a) / dt, s.cos_t, s.shear())
        };
        if !self.ligament {
            let f_hi = f(self.l_f);
            if f_hi > 0.0 {
                return self.l_f;
            }
            return illinois(&f, a, self.l_f, f(a), f_hi, iters);
        }
        // The ligament release: the resistance falls to zero at l_f, so the drive may win again
        // there after an equilibrium inside; the front stops at the *first* equilibrium ahead
        // of it. Before the process zone reaches the pad's end the resistance is the full one
        // (one bracket, as above); inside that last l_pz a scan finds the first sign change.
        let zone = self.l_f - self.l_pz;
        let (mut lo, mut f_prev) = (a, f(a));
        if a < zone {
            let f_zone = f(zone);
            if f_zone <= 0.0 {
                return illinois(&f, a, zone, f_prev, f_zone, iters);
            }
            (lo, f_prev) = (zone, f_zone);
        }
        const SCAN: usize = 16;
        let mut prev = lo;
        for k in 1..=SCAN {
            let ap = if k == SCAN {
                self.l_f
            } else {
                lo + (self.l_f - lo) * k as f64 / SCAN as f64
            };
            let fa = f(ap);
            if fa <= 0.0 {
                return illinois(&f, prev, ap, f_prev, fa, iters);
            }
            (prev, f_prev) = (ap, fa);
        }
        // The drive wins over the whole remaining ligament: it fails at once.
        self.l_f
    }
}

/// The root of `f` in (lo, hi) with f(lo) > 0 ≥ f(hi): Illinois regula falsi, which keeps the
/// bracket like bisection but converges superlinearly, to a 0.1 nm bracket, at most `iters`
/// iterations.
fn illinois(
    f: &impl Fn(f64) -> f64,
    mut lo: f64,
    mut hi: f64,
    mut f_lo: f64,
    mut f_hi: f64,
    iters: usize,
) -> f64 {
    let mut side = 0i8;
    for _ in 0..iters {
        if hi - lo < 1e-10 {
            break;
        }
        // Regula falsi point, kept inside the bracket; bisection if it degenerates.
        let mut m = hi - f_hi * (hi - lo) / (f_hi - f_lo);
        if !(m > lo && m < hi) {
            m = 0.5 * (lo + hi);
        }
        let fm = f(m);
        if fm > 0.0 {
            lo = m;
            f_lo = fm;
            if side == 1 {
                f_hi *= 0.5;
            }
            side = 1;
        } else {
            hi = m;
            f_hi = fm;
            if side == -1 {
                f_lo *= 0.5;
            }
            side = -1;
        }
        if fm == 0.0 {
            return m;
        }
    }
    0.5 * (lo + hi)
}

/// The smallest bend radius of the free film between the peel front and the hinge, m.
///
/// **Modelling choice** (issue 23): the film is an elastica of bending stiffness `d` (per
/// width, N·m/m) tangent to the plate at the peel front, pinned at the hinge, carrying the arm
/// tension `t_per_width` (N/m) along the chord (length `chord`, peel angle θ with cos θ =
/// `cos_t`). Its curvature is largest at the front:
///
/// * a tensioned elastica whose hinge is far from the front (≫ λ = sqrt(D/t)) turns through θ in
///   a boundary layer of length λ, with κ₀ = 2 sin(θ/2)/λ = sqrt(2t(1 − cos θ)/D) (the first
///   integral D κ²/2 = t(1 − cos(φ − θ)) at φ = 0);
/// * the moment at the front can be no more than the tension times the distance to the pinned
///   hinge, so κ₀ ≤ t·chord/D = chord/λ² (the bound that takes over when the hinge is close);
///
/// R = 1/min(2 sin(θ/2)/λ, chord/λ²). No tension (a slack or unloaded film) gives R = ∞: the
/// film sags, it does not fold.
pub fn film_bend_radius(t_per_width: f64, d: f64, cos_t: f64, chord: f64) -> f64 {
    let loaded = t_per_width > 0.0 && d > 0.0;
    if !loaded {
        return f64::INFINITY;
    }
    let inv_lambda2 = t_per_width / d;
    // 2 sin(θ/2) = sqrt(2(1 − cos θ)).
    let k_layer = (2.0 * (1.0 - cos_t.clamp(-1.0, 1.0)) * inv_lambda2).sqrt();
    let k_moment = chord.max(0.0) * inv_lambda2;
    let k = k_layer.min(k_moment);
    if k > 0.0 { 1.0 / k } else { f64::INFINITY }
}

/// Largest number of samples of one trial (10 minutes at 1 kHz).
pub const MAX_SAMPLES: usize = 600_000;

/// Height above the plate top at which the landing dynamics start, m.
const LANDING_APPROACH_M: f64 = 0.005;

/// First-order low-pass coefficient for a corner `hz` at step `dt`.
fn lowpass_alpha(hz: f64, dt: f64) -> f64 {
    1.0 - (-2.0 * PI * hz * dt).exp()
}

/// Rounds to a quantisation step q so that the result is the double nearest to a short decimal
/// (k·q written with a few digits reads back bit-identically).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Quantiser {
    q: f64,
    m: f64,
    scale: f64,
}

impl Quantiser {
    pub(crate) fn new(q: f64) -> Self {
        for d in 0..=9 {
            let scale = 10f64.powi(d);
            let m = q * scale;
            if (m - m.round()).abs() < 1e-9 * m.max(1.0) {
                return Quantiser {
                    q,
                    m: m.round(),
                    scale,
                };
            }
        }
        Quantiser {
            q,
            m: q,
            scale: 1.0,
        }
    }

    #[inline]
    pub(crate) fn apply(&self, v: f64) -> f64 {
        ((v / self.q).round() * self.m) / self.scale
    }
}

/// The sensor chain of physics-model.md §3.8 on one channel: first-order low-pass (starting in
/// steady state), a constant transport delay (fractional, by linear interpolation), bias,
/// linear drift, white noise and quantisation.
#[allow(clippy::too_many_arguments)]
fn sensor_channel(
    x: &[f64],
    dt: f64,
    lowpass_hz: f64,
    delay_s: f64,
    bias: f64,
    drift: f64,
    noise_sd: f64,
    q: Quantiser,
    normal: &mut Normal,
    rng: &mut ChaCha8Rng,
) -> Vec<f64> {
    let alpha = lowpass_alpha(lowpass_hz, dt);
    let mut y = Vec::with_capacity(x.len());
    let mut state = x.first().copied().unwrap_or(0.0);
    for &v in x {
        state += alpha * (v - state);
        y.push(state);
    }
    let d = delay_s / dt;
    (0..x.len())
        .map(|i| {
            let src = i as f64 - d;
            let delayed = if src <= 0.0 {
                y[0]
            } else {
                let j = src.floor() as usize;
                let f = src - j as f64;
                if j + 1 < y.len() {
                    y[j] + f * (y[j + 1] - y[j])
                } else {
                    y[y.len() - 1]
                }
            };
            let t = i as f64 * dt;
            q.apply(delayed + bias + drift * t + noise_sd * normal.sample(rng))
        })
        .collect()
}

/// Cubic Hermite interpolation of position and velocity between two samples, τ ∈ [0, 1].
#[inline]
fn hermite(p0: f64, v0: f64, p1: f64, v1: f64, dt: f64, tau: f64) -> (f64, f64) {
    let t2 = tau * tau;
    let t3 = t2 * tau;
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + tau;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    let p = h00 * p0 + h10 * dt * v0 + h01 * p1 + h11 * dt * v1;
    let dh00 = 6.0 * t2 - 6.0 * tau;
    let dh10 = 3.0 * t2 - 4.0 * tau + 1.0;
    let dh01 = -6.0 * t2 + 6.0 * tau;
    let dh11 = 3.0 * t2 - 2.0 * tau;
    let v = (dh00 * p0 + dh01 * p1) / dt + dh10 * v0 + dh11 * v1;
    (p, v)
}

/// Runs one trial of the virtual platform for the commanded trajectory `curve` with the
/// parameters `p` and the recording's `seed` (surface field, delay, bias, drift, cross-talk and
/// noise all come from it, in a fixed order).
pub fn simulate(
    curve: &dyn FootCurve,
    p: &PlatformParams,
    seed: u64,
) -> Result<Simulation, PlatformError> {
    p.validate()?;
    let duration = curve.duration();
    if !(duration.is_finite() && duration > 0.0) {
        return Err(PlatformError::Trajectory(format!(
            "duration must be finite and > 0 s, got {duration}"
        )));
    }
    let fs = p.sensor.sample_rate_hz;
    let n = (duration * fs).round() as usize;
    if n < 10 {
        return Err(PlatformError::Trajectory(format!(
            "duration {duration} s gives only {n} samples at {fs} Hz (need at least 10)"
        )));
    }
    if n > MAX_SAMPLES {
        return Err(PlatformError::Trajectory(format!(
            "duration {duration} s gives {n} samples at {fs} Hz; at most {MAX_SAMPLES} are simulated"
        )));
    }
    let fs_eff = n as f64 / duration;
    let dt = 1.0 / fs_eff;
    let n_dwell = (p.dwell_s * fs_eff).round() as usize;
    let len = n + 1 + n_dwell;
    let foot = &p.foot;
    let k_ser = p.series_stiffness_npm();
    let delta_off = p.plate_offset_m();
    let phi = p.preload_factor(p.preload_n);

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut gauss = Normal::new();
    let quant = Quantiser::new(p.sensor.quantisation_n);
    let field = Heterogeneity::new(&mut rng, p);
    let [dmin, dmax] = p.sensor.delay_range_s;
    let delay_s = dmin + (dmax - dmin) * rng.random::<f64>();
    let bias_n: [f64; 3] = std::array::from_fn(|_| p.sensor.bias_sd_n * gauss.sample(&mut rng));
    let drift_nps: [f64; 3] =
        std::array::from_fn(|_| p.sensor.drift_max_nps * (2.0 * rng.random::<f64>() - 1.0));
    let [cmin, cmax] = p.sensor.crosstalk_range;
    let crosstalk = cmin + (cmax - cmin) * rng.random::<f64>();
    // The tare: the mean of 100 readings of the unloaded plate before the trial.
    let tare_n: [f64; 3] = std::array::from_fn(|c| {
        quant.apply(bias_n[c] + p.sensor.noise_n / 10.0 * gauss.sample(&mut rng))
    });

    // Commanded kinematics at the sample instants (analytic; held at the landing point during
    // the dwell).
    let end = curve.state(duration);
    let hold = KinematicState {
        position: end.position,
        velocity: Point3::ZERO,
        acceleration: Point3::ZERO,
    };
    let mut t_s = Vec::with_capacity(len);
    let mut kin = Vec::with_capacity(len);
    for i in 0..len {
        let t = i as f64 / fs_eff;
        let st = if i <= n {
            curve.state(t.min(duration))
        } else {
            hold
        };
        if !(st.position.is_finite() && st.velocity.is_finite() && st.acceleration.is_finite()) {
            return Err(PlatformError::Trajectory(format!(
                "the curve's state at t = {t} s is not finite"
            )));
        }
        t_s.push(t);
        kin.push(st);
    }
    let phase_times = curve.phase_end_times();

    let mut flags = TrialFlags::default();
    if let Some([vxl, vzl]) = p.velocity_limit_mps {
        flags.velocity_limit_exceeded = kin.iter().any(|s| {
            s.velocity.x.abs() > vxl * (1.0 + 1e-9) || s.velocity.z.abs() > vzl * (1.0 + 1e-9)
        });
    }

    let peel = Peel {
        pad_dir: foot.pad_dir,
        l_f: foot.pad_length_m,
        b: foot.pad_width_m,
        ea: foot.ea_n,
        d: foot.bending_stiffness_nm,
        db: foot.bending_stiffness_nm * foot.pad_width_m,
        k: foot.k_leg_npm,
        g0: p.surface.g0_npm * foot.adhesion_scale * phi,
        v_star: foot.rate_v_star_mps,
        n: foot.rate_exponent,
        beta: foot.beta_theta,
        mode_mix: foot.mode_mix,
        ligament: foot.release == ReleaseModel::Ligament,
        l_pz: foot.process_zone_m,
        field: &field,
    };
    // The snap release lets go once the front enters the process zone; the ligament release
    // once the ligament is all but gone (its resistance, hence the force it can carry, is then
    // a thousandth of the full one).
    let snap_at = match foot.release {
        ReleaseModel::Snap => foot.pad_length_m - foot.process_zone_m,
        ReleaseModel::Ligament => foot.pad_length_m - 1e-3 * foot.process_zone_m,
    };

    let mut fz = vec![0.0; len];
    let mut fx = vec![0.0; len];
    let mut accel_true = vec![0.0; len];
    let mut photo = vec![0u8; len];
    let mut module = vec![0.0; len];
    let mut front = vec![0.0; len];
    let mut angle = vec![f64::NAN; len];

    let mut events = TrialEvents {
        t_detach_start: Some(0.0),
        t_end: Some(t_s[len - 1]),
        ..Default::default()
    };
    let mut diag = Diagnostics {
        plate_offset_m: delta_off,
        ..Default::default()
    };
    let mut a = foot.a0_m;
    let mut attached = true;
    let t_plate = p.plate_transfer_s();

    // Landing / IMU state.
    let m_leg = foot.m_leg_kg;
    let k_s = foot.k_leg_npm;
    let c_s = 2.0 * foot.servo_damping_ratio * (k_s * m_leg).sqrt();
    let k_ce = match foot.k_foot_npm {
        Some(kf) => 1.0 / (1.0 / p.surface.contact_stiffness_npm + 1.0 / kf),
        None => p.surface.contact_stiffness_npm,
    };
    let c_c = p.contact_damping_factor * 2.0 * (p.surface.contact_stiffness_npm * m_leg).sqrt();
    let mu = p.surface.friction;
    let mut leg: Option<(f64, f64)> = None; // (z, ż) of the landing dynamics
    let mut plate_ready_idx: Option<usize> = None;

    let m_b = p.body.modal_mass_kg;
    let w_b = 2.0 * PI * p.body.natural_frequency_hz;
    let k_b = m_b * w_b * w_b;
    let c_b = 2.0 * p.body.damping_ratio * w_b * m_b;
    let sub = p.substeps;
    let h = dt / sub as f64;
    let imu_alpha = lowpass_alpha(p.sensor.imu_lowpass_hz, h);
    let body_force = |f: f64, az: f64| f - p.body.inertial_fraction * m_leg * az;
    // One sub-step of the IMU mode (semi-implicit Euler) and its low-pass, on [x, v, a_lp]:
    // one-way coupling from the foot force (**modelling choice**), calibrated m_eff and f_n
    // (**modelling choice**).
    let imu_substep = |st: &mut [f64; 3], fb: f64| {
        let acc = (fb - c_b * st[1] - k_b * st[0]) / m_b;
        st[1] += acc * h;
        st[0] += st[1] * h;
        st[2] += imu_alpha * (acc - st[2]);
    };
    // Between samples whose force is known (all but the landing), the input is linear in time
    // and the sub-stepped IMU mode is an affine map of its state and the two end inputs:
    // s' = M s + g0 u0 + g1 u1. Built once by running the same sub-steps on basis inputs, it
    // replaces the sub-steps there (same result up to rounding).
    let run_interval = |mut st: [f64; 3], u0: f64, u1: f64| {
        for j in 1..=sub {
            let tau = j as f64 / sub as f64;
            imu_substep(&mut st, u0 + tau * (u1 - u0));
        }
        st
    };
    let cols = [
        run_interval([1.0, 0.0, 0.0], 0.0, 0.0),
        run_interval([0.0, 1.0, 0.0], 0.0, 0.0),
        run_interval([0.0, 0.0, 1.0], 0.0, 0.0),
    ];
    let g0 = run_interval([0.0; 3], 1.0, 0.0);
    let g1 = run_interval([0.0; 3], 0.0, 1.0);
    let imu_map = |st: [f64; 3], u0: f64, u1: f64| -> [f64; 3] {
        std::array::from_fn(|r| {
            cols[0][r] * st[0] + cols[1][r] * st[1] + cols[2][r] * st[2] + g0[r] * u0 + g1[r] * u1
        })
    };

    // Initial state: the pre-pressure applied, quasi-static.
    let z_init = kin[0].position.z;
    fz[0] = if z_init < delta_off {
        -k_ser * (delta_off - z_init)
    } else {
        0.0
    };
    front[0] = a;
    // The IMU mode starts in equilibrium with the initial pre-pressure (physics-model.md §3.7).
    let f_body0 = body_force(fz[0], kin[0].acceleration.z);
    let mut imu_state = [f_body0 / k_b, 0.0, 0.0];

    for i in 1..len {
        let t = t_s[i];
        let st = &kin[i];
        let (x, z) = (st.position.x, st.position.z);

        // Quasi-static phases A–C at this sample.
        if attached {
            let zh = z - delta_off;
            if zh <= 0.0 {
                // Phase A: the pre-pressure unloads through the series stiffness, no peel.
                fz[i] = -k_ser * (delta_off - z);
                fx[i] = 0.0;
            } else {
                // Phase B. The mechanism transform x_h = x + κ·z_h is a **modelling choice**.
                let xh = x + foot.kappa * zh;
                let before = peel.arm(a, xh, zh);
                if before.gk + before.gb > peel.resistance(a, 0.0, before.cos_t, before.shear()) {
                    events.t_peel_start.get_or_insert(t);
                    a = peel.advance(a, xh, zh, dt, p.bisection_iterations);
                }
                let now = peel.arm(a, xh, zh);
                angle[i] = now.cos_t.clamp(-1.0, 1.0).acos();
                // The fold-back geometry R_geo (a diagnostic since issue 23: it goes to zero
                // whenever the hinge is near the plate at a fold-back chord angle, which the
                // film's mechanics does not follow). The over-bend flag is the film's
                // elastica radius below.
                if now.cos_t < 0.0 {
                    let r_geo = zh / (1.0 - now.cos_t);
                    diag.min_fold_back_radius_m =
                        Some(diag.min_fold_back_radius_m.map_or(r_geo, |m| m.min(r_geo)));
                }
                let r_film = film_bend_radius(
                    now.tension / foot.pad_width_m,
                    foot.bending_stiffness_nm,
                    now.cos_t,
                    now.chord,
                );
                if r_film.is_finite() {
                    diag.min_film_bend_radius_m = Some(
                        diag.min_film_bend_radius_m
                            .map_or(r_film, |m| m.min(r_film)),
                    );
                }
                if r_film < foot.min_bend_radius_m {
                    flags.pet_overbend = true;
                }
                let gc = peel.resistance(a, 0.0, now.cos_t, now.shear());
                let r_tip = (foot.bending_stiffness_nm / (2.0 * gc)).sqrt();
                diag.min_tip_radius_m = Some(diag.min_tip_radius_m.map_or(r_tip, |m| m.min(r_tip)));
                fz[i] = now.fz;
                fx[i] = now.fx;
                if a >= snap_at {
                    // Phase C, snap-off (the l_pz criterion is a **modelling choice**): this
                    // sample's force, with the front entering the process zone, is the release
                    // force T_release; the force is zero from the next sample.
                    diag.release_tension_n = Some(now.fz);
                    attached = false;
                    events.t_detach = Some(t);
                }
            }
            if fz[i] > diag.max_fd_true_n {
                diag.max_fd_true_n = fz[i];
            }
        } else if events.t_switch.is_none() {
            // Photo switch: the lowest point of the pad more than the switch height above the
            // plate. The released stiff film springs back flat against the foot
            // (**modelling choice**), so the lowest point is the hinge less a sag (default 0).
            let zh = z - delta_off;
            let tip = zh - foot.release_sag_m;
            if zh.min(tip) > p.switch_height_m {
                events.t_switch = Some(t);
                events.t_plate_move_start = Some(t + p.module_latency_s);
                events.t_plate_ready = Some(t + t_plate);
            }
        }
        front[i] = a;
        if let Some(ts) = events.t_switch {
            photo[i] = 1;
            let moved = (t - ts - p.module_latency_s).max(0.0) * p.module_speed_mps;
            module[i] = moved.min(p.module_travel_m);
        }
        // Phase D starts at the first sample at or after the plate is ready.
        if plate_ready_idx.is_none()
            && let Some(tr) = events.t_plate_ready
            && t >= tr - 1e-12
        {
            plate_ready_idx = Some(i);
            if z < delta_off + 1e-4 {
                flags.foot_low_when_plate_arrived = true;
            }
        }
        // The landing dynamics start once the plate is ready and the commanded foot comes within
        // a few millimetres of the plate top (before that the foot is in the air and exerts no
        // force), on the servo's quasi-static tracking error so that no spurious transient
        // appears. The plate is there only from t_plate_ready on: the sub-steps of (t_{i−1}, t_i]
        // may touch it only when t_{i−1} is at or after the plate-ready sample (issue 14 §5:
        // the photo switch, the module and the plate run on one clock, so a touchdown never
        // precedes t_plate_ready).
        if leg.is_none()
            && plate_ready_idx.is_some_and(|k| i > k)
            && kin[i - 1].position.z.min(z) < delta_off + LANDING_APPROACH_M
        {
            let zs = kin[i - 1].position.z - m_leg * kin[i - 1].acceleration.z / k_s;
            leg = Some((zs, kin[i - 1].velocity.z));
        }

        // Sub-steps over (t_{i−1}, t_i]: landing dynamics (phase D) and the IMU mode.
        let prev = &kin[i - 1];
        let Some((ref mut zl, ref mut vl)) = leg else {
            imu_state = imu_map(
                imu_state,
                body_force(fz[i - 1], prev.acceleration.z),
                body_force(fz[i], st.acceleration.z),
            );
            accel_true[i] = imu_state[2];
            continue;
        };
        for j in 1..=sub {
            let tau = j as f64 / sub as f64;
            let az_cmd = prev.acceleration.z + tau * (st.acceleration.z - prev.acceleration.z);
            let f_sub = {
                let (zc, vzc) = hermite(
                    prev.position.z,
                    prev.velocity.z,
                    st.position.z,
                    st.velocity.z,
                    dt,
                    tau,
                );
                let pen = delta_off - *zl;
                // Kelvin–Voigt contact with a damping ramp (Hunt–Crossley spirit).
                let fc = if pen > 0.0 {
                    (k_ce * pen + c_c * (-*vl) * (pen / p.contact_ramp_m).min(1.0)).max(0.0)
                } else {
                    0.0
                };
                if fc > 0.0 {
                    let tsub = t_s[i - 1] + tau * dt;
                    events.t_touchdown.get_or_insert(tsub);
                    let vxc = prev.velocity.x + tau * (st.velocity.x - prev.velocity.x);
                    if vxc.abs() > 1e-4 {
                        diag.slide_distance_m += vxc.abs() * h;
                    }
                }
                let acc = (k_s * (zc - *zl) + c_s * (vzc - *vl) + fc) / m_leg;
                *vl += acc * h;
                *zl += *vl * h;
                if j == sub {
                    fz[i] = -fc;
                    let vxc = st.velocity.x;
                    // Sliding friction while the commanded foot still moves (**modelling
                    // choice**: no stick phase).
                    fx[i] = if fc > 0.0 && vxc.abs() > 1e-4 {
                        -mu * fc * vxc.signum()
                    } else {
                        0.0
                    };
                }
                -fc
            };
            imu_substep(&mut imu_state, body_force(f_sub, az_cmd));
        }
        accel_true[i] = imu_state[2];
        if -fz[i] > diag.max_fp_true_n {
            diag.max_fp_true_n = -fz[i];
        }
    }
    diag.final_peel_front_m = a;
    diag.max_body_accel_mps2 = accel_true.iter().fold(0.0, |m, v| m.max(v.abs()));
    if attached {
        flags.no_complete_detachment = true;
    } else if events.t_switch.is_none() {
        flags.photo_switch_not_fired = true;
    }
    if leg.is_some() {
        diag.adhesion_quality = Some(
            p.preload_factor(diag.max_fp_true_n) * (-diag.slide_distance_m / p.slide_scale_m).exp(),
        );
    }

    // Phase labels: the curve's own segment times when it has them; otherwise detachment until
    // the snap (or the apex), swing until the apex, adhesion after it.
    let apex_t = {
        let mut best = (0.0, f64::NEG_INFINITY);
        for (ti, s) in t_s.iter().zip(&kin).take(n + 1) {
            if s.position.z > best.1 {
                best = (*ti, s.position.z);
            }
        }
        best.0
    };
    let phase: Vec<u8> = t_s
        .iter()
        .map(|&t| match phase_times {
            Some([t1, t2, _]) => {
                if t <= t1 {
                    0
                } else if t <= t2 {
                    1
                } else {
                    2
                }
            }
            None => {
                let td = events.t_detach.unwrap_or(apex_t).min(apex_t);
                if t <= td {
                    0
                } else if t <= apex_t {
                    1
                } else {
                    2
                }
            }
        })
        .collect();

    // Sensor chain.
    let sc = &p.sensor;
    let fz_in: Vec<f64> = fz.iter().zip(&fx).map(|(z, x)| z + crosstalk * x).collect();
    let zeros = vec![0.0; len];
    let fx_n = sensor_channel(
        &fx,
        dt,
        sc.lowpass_hz,
        delay_s,
        bias_n[0],
        drift_nps[0],
        sc.noise_n,
        quant,
        &mut gauss,
        &mut rng,
    );
    let fy_n = sensor_channel(
        &zeros,
        dt,
        sc.lowpass_hz,
        delay_s,
        bias_n[1],
        drift_nps[1],
        sc.noise_n,
        quant,
        &mut gauss,
        &mut rng,
    );
    let fz_n = sensor_channel(
        &fz_in,
        dt,
        sc.lowpass_hz,
        delay_s,
        bias_n[2],
        drift_nps[2],
        sc.noise_n,
        quant,
        &mut gauss,
        &mut rng,
    );
    // The IMU is read on the controller's clock (no transport delay); its low-pass was applied
    // in the sub-steps.
    let imu_quant = Quantiser::new(sc.imu_quantisation_mps2);
    let mut imu = |src: &[f64]| -> Vec<f64> {
        src.iter()
            .map(|v| imu_quant.apply(v + sc.imu_noise_mps2 * gauss.sample(&mut rng)))
            .collect()
    };
    let ax = imu(&zeros);
    let ay = imu(&zeros);
    let az = imu(&accel_true);

    // The NaN/Inf guard: every series and diagnostic the recording is built from, checked here
    // where it arises (a non-finite value would otherwise be written into force.csv and only
    // surface, without its cause, in training or a report). The peel angle is NaN by design
    // while no peel is under way, so it is checked for infinities only.
    let series: [(&'static str, &[f64]); 11] = [
        ("true normal force fz_true_n", &fz),
        ("true tangential force fx_true_n", &fx),
        ("body acceleration accel_true_mps2", &accel_true),
        ("measured force fx_n", &fx_n),
        ("measured force fy_n", &fy_n),
        ("measured force fz_n", &fz_n),
        ("IMU acceleration ax", &ax),
        ("IMU acceleration ay", &ay),
        ("IMU acceleration az", &az),
        ("module position module_pos_m", &module),
        ("peel front peel_front_m", &front),
    ];
    for (quantity, values) in series {
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(PlatformError::NonFinite {
                quantity,
                value: values[i],
                at: format!("at sample {i} (t = {} s)", t_s[i]),
                seed,
            });
        }
    }
    if let Some(i) = angle.iter().position(|v| v.is_infinite()) {
        return Err(PlatformError::NonFinite {
            quantity: "peel angle peel_angle_rad",
            value: angle[i],
            at: format!("at sample {i} (t = {} s)", t_s[i]),
            seed,
        });
    }
    let scalars = [
        ("diagnostic max_fd_true_n", Some(diag.max_fd_true_n)),
        ("diagnostic max_fp_true_n", Some(diag.max_fp_true_n)),
        (
            "diagnostic max_body_accel_mps2",
            Some(diag.max_body_accel_mps2),
        ),
        ("diagnostic slide_distance_m", Some(diag.slide_distance_m)),
        ("diagnostic release_tension_n", diag.release_tension_n),
        ("diagnostic adhesion_quality", diag.adhesion_quality),
        ("diagnostic min_tip_radius_m", diag.min_tip_radius_m),
        (
            "diagnostic min_film_bend_radius_m",
            diag.min_film_bend_radius_m,
        ),
        (
            "diagnostic min_fold_back_radius_m",
            diag.min_fold_back_radius_m,
        ),
        (
            "diagnostic final_peel_front_m",
            Some(diag.final_peel_front_m),
        ),
    ];
    for (quantity, v) in scalars {
        if let Some(v) = v.filter(|v| !v.is_finite()) {
            return Err(PlatformError::NonFinite {
                quantity,
                value: v,
                at: "in the trial's summary".into(),
                seed,
            });
        }
    }

    let x_cmd_m = kin.iter().map(|s| s.position.x).collect();
    Ok(Simulation {
        seed,
        duration_s: duration,
        dt_s: dt,
        x_cmd_m,
        z_cmd_m: kin.iter().map(|s| s.position.z).collect(),
        vx_cmd_mps: kin.iter().map(|s| s.velocity.x).collect(),
        vz_cmd_mps: kin.iter().map(|s| s.velocity.z).collect(),
        t_s,
        phase,
        fx_true_n: fx,
        fz_true_n: fz,
        fx_n,
        fy_n,
        fz_n,
        photo_switch: photo,
        module_pos_m: module,
        accel_true_mps2: accel_true,
        accel_mps2: [ax, ay, az],
        peel_front_m: front,
        peel_angle_rad: angle,
        events,
        flags,
        diagnostics: diag,
        draws: SensorDraws {
            delay_s,
            bias_n,
            drift_nps,
            crosstalk,
            tare_n,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{FootParams, SurfaceParams};

    /// A foot pressed 1e308 m into the plate: every commanded state is finite, but the series
    /// stiffness turns the penetration into an infinite force.
    struct ThroughThePlate;

    impl FootCurve for ThroughThePlate {
        fn duration(&self) -> f64 {
            0.3
        }

        fn state(&self, _t: f64) -> KinematicState {
            KinematicState {
                position: Point3::xz(0.0, -1e308),
                velocity: Point3::ZERO,
                acceleration: Point3::ZERO,
            }
        }
    }

    #[test]
    fn a_non_finite_simulated_value_is_refused_where_it_arises_with_its_context() {
        let p = PlatformParams::new(FootParams::mst_m3f(), SurfaceParams::painted());
        // Not unwrap_err: a Simulation's Debug output is megabytes.
        let Err(e) = simulate(&ThroughThePlate, &p, 7) else {
            panic!("an infinite force was simulated without an error");
        };
        let msg = e.to_string();
        match &e {
            PlatformError::NonFinite {
                quantity, value, ..
            } => {
                assert_eq!(*quantity, "true normal force fz_true_n", "{msg}");
                assert!(value.is_infinite(), "{msg}");
            }
            other => panic!("{other:?}"),
        }
        assert!(msg.contains("at sample 0 (t = 0 s)"), "{msg}");
        assert!(msg.contains("seed 7"), "{msg}");
    }

    const D_PET: f64 = 5.2e-3; // N·m/m, 0.25 mm PET

    /// λ = sqrt(D/t) for t = 100 N/m: 7.2111 mm (hand calculation).
    const LAMBDA_100: f64 = 7.211_102_550_927_978e-3;

    #[test]
    fn film_radius_of_a_90_degree_pull_far_from_the_plate_is_lambda_over_root_two() {
        // Hinge 50 mm straight above the front: R = λ/(2 sin 45°) = λ/√2 = 5.0990 mm.
        let r = film_bend_radius(100.0, D_PET, 0.0, 0.05);
        assert!((r - LAMBDA_100 / 2f64.sqrt()).abs() < 1e-9, "{r}");
        assert!((r - 5.0990e-3).abs() < 1e-7, "{r}");
        // The steady 90° Kendall peel (t = G): the elastica tip result D κ²/2 = G.
        let g = 100.0;
        assert!((r - (D_PET / (2.0 * g)).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn film_radius_of_a_near_flat_drag_is_large() {
        // θ = 2°: R = λ/(2 sin 1°) = 206.6 mm, far above f_c.
        let r = film_bend_radius(100.0, D_PET, 2f64.to_radians().cos(), 0.05);
        assert!((r - LAMBDA_100 / (2.0 * 1f64.to_radians().sin())).abs() < 1e-9);
        assert!((r - 0.2066).abs() < 1e-3, "{r}");
    }

    #[test]
    fn film_radius_of_a_fold_back_with_a_high_hinge_is_the_elastica_not_the_geometry() {
        // θ = 150°, hinge 40 mm along the chord (20 mm above the plate): the geometry leaves
        // room for a 10.7 mm turn (z_h/(1 − cos θ)), the tension bends the film to
        // λ/(2 sin 75°) = 3.733 mm.
        let th = 150f64.to_radians();
        let r = film_bend_radius(100.0, D_PET, th.cos(), 0.04);
        assert!((r - 3.7330e-3).abs() < 1e-6, "{r}");
        let r_geo = 0.04 * th.sin() / (1.0 - th.cos());
        assert!((r_geo - 0.010718).abs() < 1e-5 && r < r_geo);
        // Full fold-back: R = λ/2.
        let r = film_bend_radius(100.0, D_PET, -1.0, 0.04);
        assert!((r - LAMBDA_100 / 2.0).abs() < 1e-12);
    }

    #[test]
    fn film_radius_near_the_hinge_is_bounded_by_the_moment_the_tension_can_exert() {
        // Hinge 1 mm from the front: the moment at the front is at most t·1 mm, so
        // κ ≤ t·chord/D = 19.23 1/m, R ≥ 52.0 mm (the boundary layer would be 5.1 mm).
        let r = film_bend_radius(100.0, D_PET, 0.0, 0.001);
        assert!((r - D_PET / (100.0 * 0.001)).abs() < 1e-12);
        assert!((r - 0.052).abs() < 1e-9);
        // A hinge on the front: no moment, no bend.
        assert_eq!(film_bend_radius(100.0, D_PET, -1.0, 0.0), f64::INFINITY);
    }

    #[test]
    fn film_radius_grows_without_bound_as_the_tension_vanishes() {
        assert_eq!(film_bend_radius(0.0, D_PET, -1.0, 0.01), f64::INFINITY);
        let mut last = 0.0;
        for t in [1e3, 1e2, 1.0, 1e-3, 1e-9] {
            let r = film_bend_radius(t, D_PET, -1.0, 0.01);
            assert!(r > last, "t = {t}: {r}");
            last = r;
        }
        assert!(last > 1e3, "{last} m at 1 nN/m");
    }

    /// An independent check of κ₀ = 2 sin(θ/2)/λ: integrate the tensioned elastica
    /// D φ'' = t sin(φ − θ) (φ the film's angle from the plate, arc length from the front, the
    /// tension t along θ) from the front with φ(0) = 0, φ'(0) = κ₀; the film must straighten
    /// towards θ without overshooting (a smaller κ₀ falls back to the plate, a larger one
    /// overshoots past θ).
    #[test]
    fn film_radius_is_the_separatrix_of_the_tensioned_elastica() {
        let (t, th) = (100.0, 120f64.to_radians());
        let k0 = 1.0 / film_bend_radius(t, D_PET, th.cos(), 1.0);
        let run = |k: f64| {
            let (mut phi, mut dphi) = (0.0f64, k);
            let h = 1e-6;
            let f = |p: f64| t / D_PET * (p - th).sin();
            let mut max_phi: f64 = 0.0;
            for _ in 0..40_000 {
                // RK4 on (φ, φ').
                let (k1p, k1v) = (dphi, f(phi));
                let (k2p, k2v) = (dphi + 0.5 * h * k1v, f(phi + 0.5 * h * k1p));
                let (k3p, k3v) = (dphi + 0.5 * h * k2v, f(phi + 0.5 * h * k2p));
                let (k4p, k4v) = (dphi + h * k3v, f(phi + h * k3p));
                phi += h / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p);
                dphi += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
                max_phi = max_phi.max(phi);
            }
            (phi, max_phi)
        };
        // 40 mm of film (≈ 5.5 λ): the separatrix approaches θ.
        let (phi, max_phi) = run(k0);
        assert!((phi - th).abs() < 0.02, "φ(40 mm) = {phi}, θ = {th}");
        assert!(max_phi <= th + 1e-6);
        assert!(run(0.97 * k0).0 < 0.5 * th, "a smaller κ₀ falls back");
        assert!(run(1.03 * k0).1 > th + 0.05, "a larger κ₀ overshoots");
    }

    #[test]
    fn quantised_values_round_trip_through_their_shortest_decimal() {
        for q in [0.005, 0.001, 0.25, 1.0, 0.0125] {
            let qz = Quantiser::new(q);
            for i in -2000..2000 {
                let v = qz.apply(i as f64 * 0.00137 + 0.3);
                let back: f64 = format!("{v}").parse().unwrap();
                assert_eq!(back.to_bits(), v.to_bits());
                let k = v / q;
                assert!((k - k.round()).abs() < 1e-9);
                assert!(format!("{v}").len() <= 12, "{v}");
            }
        }
    }

    #[test]
    fn heterogeneity_has_mean_one_and_the_surface_amplitude() {
        let mut p = PlatformParams::new(FootParams::mst_m3f(), SurfaceParams::rough());
        p.heterogeneity_modes = 8;
        let mut sd_sum = 0.0;
        for seed in 0..50 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let h = Heterogeneity::new(&mut rng, &p);
            let n = 2000;
            let v: Vec<f64> = (0..n).map(|i| h.at(0.05 * i as f64 / n as f64)).collect();
            let mean = v.iter().sum::<f64>() / n as f64;
            let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
            assert!((mean - 1.0).abs() < 0.15, "seed {seed}: mean {mean}");
            assert!(v.iter().all(|x| *x >= 0.05));
            sd_sum += sd;
        }
        let sd = sd_sum / 50.0;
        assert!((sd - 0.25).abs() < 0.05, "mean sd {sd}, σ_G = 0.25");
    }

    #[test]
    fn shear_share_is_the_in_plane_share_weighted_by_the_membrane_drive() {
        let arm = |gk: f64, gb: f64, cos_t: f64| Arm {
            gk,
            gb,
            cos_t,
            fz: 0.0,
            fx: 0.0,
            tension: 0.0,
            chord: 0.0,
        };
        assert_eq!(arm(10.0, 0.0, 0.5).shear(), 0.5);
        assert_eq!(arm(10.0, 10.0, 0.5).shear(), 0.25);
        // Stiff-film bending alone (initiation) and opening angles carry no shear share.
        assert_eq!(arm(0.0, 10.0, 0.9).shear(), 0.0);
        assert_eq!(arm(10.0, 0.0, -0.3).shear(), 0.0);
        assert_eq!(arm(0.0, 0.0, 1.0).shear(), 0.0);
    }

    #[test]
    fn mode_mix_multiplies_the_resistance_by_one_plus_beta_cos_squared_below_90_degrees() {
        let mut p = PlatformParams::new(FootParams::mst_m3f(), SurfaceParams::painted());
        p.surface.heterogeneity = 0.0;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let field = Heterogeneity::new(&mut rng, &p);
        let peel = |mode_mix: f64| Peel {
            pad_dir: 1.0,
            l_f: 0.05,
            b: 0.02,
            ea: 2e4,
            d: 5.2e-3,
            db: 5.2e-3 * 0.02,
            k: 2000.0,
            g0: 50.0,
            v_star: 0.03,
            n: 0.4,
            beta: 0.0,
            mode_mix,
            ligament: false,
            l_pz: 0.002,
            field: &field,
        };
        let (off, on) = (peel(0.0), peel(2.0));
        // No heterogeneity, no rate, no β_θ: G_c = G0 = 50 N/m without mode mixing.
        assert_eq!(off.resistance(0.01, 0.0, 0.5, 0.5), 50.0);
        // θ = 60°: × (1 + 2·0.25) = 1.5; θ = 120° and 90°: unchanged.
        assert!((on.resistance(0.01, 0.0, 0.5, 0.5) - 75.0).abs() < 1e-12);
        assert_eq!(on.resistance(0.01, 0.0, -0.5, 0.0), 50.0);
        assert_eq!(on.resistance(0.01, 0.0, 0.0, 0.0), 50.0);
    }

    #[test]
    fn illinois_solve_finds_the_energy_balance_root() {
        let p = PlatformParams::new(FootParams::mst_m3f(), SurfaceParams::painted());
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let field = Heterogeneity::new(&mut rng, &p);
        let f = &p.foot;
        let peel = Peel {
            pad_dir: 1.0,
            l_f: f.pad_length_m,
            b: f.pad_width_m,
            ea: f.ea_n,
            d: f.bending_stiffness_nm,
            db: f.bending_stiffness_nm * f.pad_width_m,
            k: f.k_leg_npm,
            g0: p.surface.g0_npm,
            v_star: f.rate_v_star_mps,
            n: f.rate_exponent,
            beta: f.beta_theta,
            mode_mix: f.mode_mix,
            ligament: false,
            l_pz: f.process_zone_m,
            field: &field,
        };
        let (a, xh, zh, dt) = (0.010, 0.004, 0.012, 1e-3);
        let s = peel.arm(a, xh, zh);
        assert!(
            s.gk + s.gb > peel.resistance(a, 0.0, s.cos_t, s.shear()),
            "the drive wins at a"
        );
        let root = peel.advance(a, xh, zh, dt, 40);
        assert!(root > a && root < f.pad_length_m);
        let r = peel.arm(root, xh, zh);
        let residual = r.gk + r.gb - peel.resistance(root, (root - a) / dt, r.cos_t, r.shear());
        let scale = peel.resistance(root, (root - a) / dt, r.cos_t, r.shear());
        assert!(
            residual.abs() < 1e-3 * scale,
            "residual {residual} of {scale} N/m"
        );
    }

    /// A peel solve with only Kendall's membrane term and a constant resistance: no stiff
    /// film, an inextensible strip, no rate law, no β_θ, no heterogeneity; G0 = 50 N/m,
    /// b = 20 mm (G·b = 1 N), k = 2000 N/m, l_pz = 2 mm, l_f = 50 mm.
    fn kendall_peel(field: &Heterogeneity, ligament: bool) -> Peel<'_> {
        Peel {
            pad_dir: 1.0,
            l_f: 0.05,
            b: 0.02,
            ea: 1e12,
            d: 1e-12,
            db: 1e-12 * 0.02,
            k: 2000.0,
            g0: 50.0,
            v_star: 1e12,
            n: 0.4,
            beta: 0.0,
            mode_mix: 0.0,
            ligament,
            l_pz: 0.002,
            field,
        }
    }

    fn flat_field() -> Heterogeneity {
        let mut p = PlatformParams::new(FootParams::mst_m3f(), SurfaceParams::painted());
        p.surface.heterogeneity = 0.0;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        Heterogeneity::new(&mut rng, &p)
    }

    /// The hinge that pulls the front at `a` at peel angle θ with arm tension `t` (N) through
    /// the 2000 N/m spring: at distance s + t/k from the front along the angle.
    fn hinge_at(a: f64, theta_deg: f64, t: f64) -> (f64, f64) {
        let dist = a + t / 2000.0;
        let th = theta_deg.to_radians();
        (a - dist * th.cos(), dist * th.sin())
    }

    #[test]
    fn the_ligament_share_is_one_until_the_process_zone_meets_the_pads_end_then_linear() {
        let field = flat_field();
        let (on, off) = (kendall_peel(&field, true), kendall_peel(&field, false));
        assert_eq!(on.ligament_share(0.030), 1.0);
        assert_eq!(on.ligament_share(0.048), 1.0);
        assert!((on.ligament_share(0.049) - 0.5).abs() < 1e-12);
        assert!((on.ligament_share(0.0495) - 0.25).abs() < 1e-12);
        assert_eq!(on.ligament_share(0.05), 0.0);
        assert_eq!(off.ligament_share(0.0495), 1.0);
        // The resistance carries the share: G0 · ½ at 1 mm from the end.
        assert!((on.resistance(0.049, 0.0, 0.0, 0.0) - 25.0).abs() < 1e-9);
    }

    /// The stability of the last ligament (the release model of the calibrated foot): with the
    /// hinge held, advancing the front by da relaxes the arm's tension by k(1 − cos θ)·da while
    /// the ligament's capacity G·b·share/(1 − cos θ) falls by G·b/((1 − cos θ)·l_pz)·da. The
    /// front stops at an equilibrium inside the ligament when k·l_pz·(1 − cos θ)² > G·b (here
    /// 4 N·(1 − cos θ)² against 1 N: θ > 60°), and runs through otherwise — independent of the
    /// implementation (the solve only balances G_K against the shared resistance).
    #[test]
    fn the_last_ligament_peels_out_when_the_leg_unloads_faster_than_it_softens() {
        let field = flat_field();
        let peel = kendall_peel(&field, true);
        let a = 0.048; // the process zone has just reached the pad's end
        for (theta, stable) in [(90.0, true), (70.0, true), (50.0, false), (30.0, false)] {
            let c = f64::cos(f64::to_radians(theta));
            let t_ss = 1.0 / (1.0 - c); // the tension that balances G·b = 1 N at θ
            let (xh, zh) = hinge_at(a, theta, 1.01 * t_ss);
            let s = peel.arm(a, xh, zh);
            assert!(
                s.gk > peel.resistance(a, 0.0, s.cos_t, 0.0),
                "θ = {theta}°: drive wins"
            );
            let next = peel.advance(a, xh, zh, 1e-3, 60);
            if stable {
                // The linearised equilibrium: u = 0.01·T_ss / (k(1 − cos θ) − T_ss/l_pz).
                let u = 0.01 * t_ss / (2000.0 * (1.0 - c) - t_ss / 0.002);
                assert!(next < 0.05, "θ = {theta}°: ran through");
                assert!(
                    ((next - a) - u).abs() < 0.2 * u,
                    "θ = {theta}°: front moved {} µm, linear theory {} µm",
                    (next - a) * 1e6,
                    u * 1e6
                );
            } else {
                assert_eq!(next, 0.05, "θ = {theta}°: should run through");
            }
        }
        // The snap release at the same state: the front is inside the process zone, so the
        // stage lets go whatever the angle (the solve itself finds the full-resistance root).
        let snap = kendall_peel(&field, false);
        let (xh, zh) = hinge_at(a, 90.0, 1.01);
        assert!(snap.advance(a, xh, zh, 1e-3, 60) > a);
    }
}
