//! Adam with PyTorch's update rule (`torch.optim.Adam`, `foreach=False`, `amsgrad=False`) and
//! gradient-norm clipping as `torch.nn.utils.clip_grad_norm_`.
//!
//! Per step `t` (1-based), for every parameter `p` with gradient `g`:
//!
//! ```text
//! g  ← g + weight_decay·p                     (L2 form, only if weight_decay ≠ 0)
//! m  ← m + (1 − β1)·(g − m)                  (= β1·m + (1 − β1)·g, torch's lerp form)
//! v  ← β2·v + (1 − β2)·g²
//! p  ← p − (lr / (1 − β1ᵗ)) · m / (√v / √(1 − β2ᵗ) + eps)
//! ```
//!
//! The bias corrections are computed in f64 (as Python floats in torch) and applied in f32.

use crate::error::{Result, invalid};
use crate::gru::Gru;

/// Adam's hyper-parameters. `Default` gives PyTorch's defaults.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdamConfig {
    /// Learning rate (1e-3).
    pub lr: f64,
    /// β1 (0.9).
    pub beta1: f64,
    /// β2 (0.999).
    pub beta2: f64,
    /// ε (1e-8).
    pub eps: f64,
    /// L2 weight decay added to the gradient (0).
    pub weight_decay: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
        }
    }
}

impl AdamConfig {
    /// Checks that every value is finite and in range.
    pub fn validate(&self) -> Result<()> {
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(invalid("lr", format!("{} must be finite and > 0", self.lr)));
        }
        for (name, b) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(0.0..1.0).contains(&b) {
                return Err(invalid(name, format!("{b} is not in [0, 1)")));
            }
        }
        if !(self.eps.is_finite() && self.eps >= 0.0) {
            return Err(invalid(
                "eps",
                format!("{} must be finite and ≥ 0", self.eps),
            ));
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            return Err(invalid(
                "weight_decay",
                format!("{} must be finite and ≥ 0", self.weight_decay),
            ));
        }
        Ok(())
    }
}

/// Adam's state for one set of parameters (moments with the same layout as the model).
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Hyper-parameters.
    pub config: AdamConfig,
    /// Number of steps taken so far.
    pub step: u64,
    /// First moments `m`, parameter layout.
    pub m: Vec<f32>,
    /// Second moments `v`, parameter layout.
    pub v: Vec<f32>,
}

impl Adam {
    /// Fresh state (zero moments) for `num_params` parameters.
    pub fn new(config: AdamConfig, num_params: usize) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            step: 0,
            m: vec![0.0; num_params],
            v: vec![0.0; num_params],
        })
    }

    /// One update of flat `params` with flat gradients `grads` (same length as the moments).
    pub fn step_slice(&mut self, params: &mut [f32], grads: &[f32]) -> Result<()> {
        crate::error::check_len("params", &[self.m.len()], params.len())?;
        crate::error::check_len("grads", &[self.m.len()], grads.len())?;
        self.step += 1;
        let c = self.coefficients();
        update(params, grads, &mut self.m, &mut self.v, c);
        Ok(())
    }

    /// One update of a [`Gru`] with gradients of the same shape (tensors in [`crate::TENSOR_NAMES`]
    /// order, laid end to end in the moments).
    pub fn step_gru(&mut self, model: &mut Gru, grads: &Gru) -> Result<()> {
        if model.num_params() != self.m.len() || grads.num_params() != self.m.len() {
            return Err(invalid(
                "adam",
                format!(
                    "state has {} parameters, model {} and gradients {}",
                    self.m.len(),
                    model.num_params(),
                    grads.num_params()
                ),
            ));
        }
        self.step += 1;
        let c = self.coefficients();
        let mut off = 0;
        for (p, g) in model.tensors_mut().into_iter().zip(grads.tensors()) {
            let len = p.len();
            update(
                p,
                g,
                &mut self.m[off..off + len],
                &mut self.v[off..off + len],
                c,
            );
            off += len;
        }
        Ok(())
    }

    fn coefficients(&self) -> Coeffs {
        let c = &self.config;
        let t = self.step as i32;
        let bc1 = 1.0 - c.beta1.powi(t);
        let bc2 = 1.0 - c.beta2.powi(t);
        Coeffs {
            beta2: c.beta2 as f32,
            // As torch: `1 − β` is formed in f64 (Python floats), then used as an f32 scalar.
            one_minus_beta1: (1.0 - c.beta1) as f32,
            one_minus_beta2: (1.0 - c.beta2) as f32,
            step_size: (c.lr / bc1) as f32,
            bc2_sqrt: bc2.sqrt() as f32,
            eps: c.eps as f32,
            wd: c.weight_decay as f32,
        }
    }
}

#[derive(Clone, Copy)]
struct Coeffs {
    beta2: f32,
    one_minus_beta1: f32,
    one_minus_beta2: f32,
    step_size: f32,
    bc2_sqrt: f32,
    eps: f32,
    wd: f32,
}

fn update(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], c: Coeffs) {
    for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        let g = if c.wd != 0.0 { g + c.wd * *p } else { g };
        // torch: exp_avg.lerp_(grad, 1 − β1), i.e. m + (1 − β1)(g − m).
        *m += c.one_minus_beta1 * (g - *m);
        *v = c.beta2 * *v + c.one_minus_beta2 * g * g;
        let denom = v.sqrt() / c.bc2_sqrt + c.eps;
        *p -= c.step_size * (*m / denom);
    }
}

/// Scales `grads` in place so that their global Euclidean norm is at most `max_norm`, as
/// `torch.nn.utils.clip_grad_norm_` (factor `max_norm / (norm + 1e-6)`, applied only if < 1).
/// Returns the norm before clipping.
pub fn clip_grad_norm(grads: &mut Gru, max_norm: f64) -> Result<f64> {
    if !(max_norm.is_finite() && max_norm > 0.0) {
        return Err(invalid(
            "max_norm",
            format!("{max_norm} must be finite and > 0"),
        ));
    }
    let norm = grads.global_norm();
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        let c = coef as f32;
        for t in grads.tensors_mut() {
            for v in t.iter_mut() {
                *v *= c;
            }
        }
    }
    Ok(norm)
}
