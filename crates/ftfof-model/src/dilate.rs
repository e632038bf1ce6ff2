//! The DILATE loss (Le Guen & Thome, NeurIPS 2019) in f64, and the MSE loss.
//!
//! Implements `dilate.md` §3.3 exactly: one soft-DTW forward pass with +∞ borders and a max-shifted
//! soft-min, whose soft-min weights `P` are reused for the soft-DTW value, the expected alignment
//! `E = ∂sdtw/∂Δ`, the temporal term `tdi = ⟨E, Ω⟩` with `Ω[i,j] = (i−j)²/N²`, and the
//! Hessian-vector product that gives `∂tdi/∂Δ`.
//!
//! The loss of a batch is `L = α·mean_k sdtw_k + (1−α)·mean_k tdi_k`. The gradient returned is the
//! **true** gradient of `L` with respect to the predictions ([`GradientForm::True`]). The reference
//! code's autograd returns `B` times that ([`GradientForm::Reference`]); both are tested against
//! the reference vectors.
//!
//! Rows of the cost matrix index the target, columns the prediction: `Δ[i,j] = (y_i − ŷ_j)²`.

use crate::error::{Result, check_finite_f64, check_len, invalid};

/// The weights of DILATE's two terms and the soft-min smoothing.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DilateConfig {
    /// Weight of the shape (soft-DTW) term, in `[0, 1]`; `1 − alpha` weighs the temporal term.
    pub alpha: f64,
    /// Soft-min smoothing γ > 0.
    pub gamma: f64,
}

impl Default for DilateConfig {
    /// The paper's defaults: α = 0.5, γ = 0.01.
    fn default() -> Self {
        Self {
            alpha: 0.5,
            gamma: 0.01,
        }
    }
}

impl DilateConfig {
    /// Checks α ∈ [0, 1] and γ finite and > 0.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.alpha) {
            return Err(invalid("alpha", format!("{} is not in [0, 1]", self.alpha)));
        }
        if !(self.gamma.is_finite() && self.gamma > 0.0) {
            return Err(invalid(
                "gamma",
                format!("{} is not finite and > 0", self.gamma),
            ));
        }
        Ok(())
    }
}

/// Which scaling of the gradient to return.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GradientForm {
    /// The true gradient of the batch-mean loss (what training uses).
    #[default]
    True,
    /// The gradient the reference implementation's autograd returns: `B` × the true gradient
    /// (its backward does not divide by the batch size, dilate.md §3.2 item 1).
    Reference,
}

/// Value of the DILATE loss of a batch and its two terms (batch means).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DilateValue {
    /// `alpha · shape + (1 − alpha) · temporal`.
    pub loss: f64,
    /// Batch mean of soft-DTW.
    pub shape: f64,
    /// Batch mean of TDI = ⟨E, Ω⟩.
    pub temporal: f64,
}

/// Reusable buffers for one series length `N` (about `11·(N+2)²` f64 values; 3.6 MB at N = 200).
///
/// One workspace serves one thread; give [`dilate_loss`] several to spread the batch over threads.
#[derive(Debug, Clone, Default)]
pub struct DilateWorkspace {
    n: usize,
    r: Vec<f64>,
    pl: Vec<f64>,
    pd: Vec<f64>,
    pu: Vec<f64>,
    e: Vec<f64>,
    vdot: Vec<f64>,
    pdl: Vec<f64>,
    pdd: Vec<f64>,
    pdu: Vec<f64>,
    edot: Vec<f64>,
    omega: Vec<f64>,
    delta: Vec<f64>,
}

impl DilateWorkspace {
    /// Creates a workspace sized for series of length `n` (resized on demand if used with another).
    pub fn new(n: usize) -> Self {
        let mut ws = Self::default();
        ws.resize(n);
        ws
    }

    fn resize(&mut self, n: usize) {
        if self.n == n && !self.r.is_empty() {
            return;
        }
        self.n = n;
        let m = (n + 2) * (n + 2);
        for v in [
            &mut self.r,
            &mut self.pl,
            &mut self.pd,
            &mut self.pu,
            &mut self.e,
            &mut self.vdot,
            &mut self.pdl,
            &mut self.pdd,
            &mut self.pdu,
            &mut self.edot,
        ] {
            v.clear();
            v.resize(m, 0.0);
        }
        let w = n + 2;
        // Padding: R borders +∞ (except R[0,0] = 0); P[N+1,N+1,·] = 1 and E[N+1,N+1] = 1.
        for i in 0..w {
            self.r[i * w] = f64::INFINITY;
            self.r[i] = f64::INFINITY;
        }
        self.r[0] = 0.0;
        let last = (n + 1) * w + (n + 1);
        self.pl[last] = 1.0;
        self.pd[last] = 1.0;
        self.pu[last] = 1.0;
        self.e[last] = 1.0;
        let nn = (n * n) as f64;
        self.omega = (0..n * n)
            .map(|k| {
                let (i, j) = ((k / n) as f64, (k % n) as f64);
                (i - j) * (i - j) / nn
            })
            .collect();
        self.delta = vec![0.0; n * n];
    }

    /// Series length this workspace is currently sized for.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True if sized for empty series.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The expected alignment `E[i,j]` (i: target index, j: prediction index, both 0-based) of the
    /// last sample evaluated; `None` outside `0..N`.
    pub fn alignment(&self, i: usize, j: usize) -> Option<f64> {
        (i < self.n && j < self.n).then(|| self.e[(i + 1) * (self.n + 2) + j + 1])
    }

    /// Soft-DTW forward and expected alignment for one sample; returns `(sdtw, tdi)`.
    fn forward(&mut self, pred: &[f64], target: &[f64], gamma: f64) -> (f64, f64) {
        let n = self.n;
        let w = n + 2;
        for i in 0..n {
            for j in 0..n {
                let d = target[i] - pred[j];
                self.delta[i * n + j] = d * d;
            }
        }
        let inv_g = 1.0 / gamma;
        for i in 1..=n {
            for j in 1..=n {
                let k = i * w + j;
                let a = [self.r[k - 1], self.r[k - w - 1], self.r[k - w]];
                let u = [-a[0] * inv_g, -a[1] * inv_g, -a[2] * inv_g];
                let m = u[0].max(u[1]).max(u[2]);
                // e^(u − m), skipping `exp` for +∞ neighbours (0) and for the maximum (exactly 1).
                let w = |ul: f64, al: f64| {
                    if !al.is_finite() {
                        0.0
                    } else if ul == m {
                        1.0
                    } else {
                        (ul - m).exp()
                    }
                };
                let ex = [w(u[0], a[0]), w(u[1], a[1]), w(u[2], a[2])];
                let s = ex[0] + ex[1] + ex[2];
                let softmin = -gamma * (m + s.ln());
                self.r[k] = self.delta[(i - 1) * n + (j - 1)] + softmin;
                let inv_s = 1.0 / s;
                self.pl[k] = ex[0] * inv_s;
                self.pd[k] = ex[1] * inv_s;
                self.pu[k] = ex[2] * inv_s;
            }
        }
        let sdtw = self.r[n * w + n];
        let mut tdi = 0.0;
        for i in (1..=n).rev() {
            for j in (1..=n).rev() {
                let k = i * w + j;
                let e = self.pl[k + 1] * self.e[k + 1]
                    + self.pd[k + w + 1] * self.e[k + w + 1]
                    + self.pu[k + w] * self.e[k + w];
                self.e[k] = e;
                tdi += e * self.omega[(i - 1) * n + (j - 1)];
            }
        }
        (sdtw, tdi)
    }

    /// Hessian-vector product `∂⟨E(Δ), Z⟩/∂Δ` for `Z = Ω`, into `edot` (padded layout).
    /// Requires [`Self::forward`] to have run on the same sample.
    fn hvp_omega(&mut self, gamma: f64) {
        let n = self.n;
        let w = n + 2;
        let inv_g = 1.0 / gamma;
        for i in 1..=n {
            for j in 1..=n {
                let k = i * w + j;
                let (vl, vd, vu) = (self.vdot[k - 1], self.vdot[k - w - 1], self.vdot[k - w]);
                let (pl, pd, pu) = (self.pl[k], self.pd[k], self.pu[k]);
                let s = pl * vl + pd * vd + pu * vu;
                self.vdot[k] = self.omega[(i - 1) * n + (j - 1)] + s;
                self.pdl[k] = -pl * (vl - s) * inv_g;
                self.pdd[k] = -pd * (vd - s) * inv_g;
                self.pdu[k] = -pu * (vu - s) * inv_g;
            }
        }
        for i in (1..=n).rev() {
            for j in (1..=n).rev() {
                let k = i * w + j;
                let (kl, kd, ku) = (k + 1, k + w + 1, k + w);
                self.edot[k] = self.pdl[kl] * self.e[kl]
                    + self.pl[kl] * self.edot[kl]
                    + self.pdd[kd] * self.e[kd]
                    + self.pd[kd] * self.edot[kd]
                    + self.pdu[ku] * self.e[ku]
                    + self.pu[ku] * self.edot[ku];
            }
        }
    }

    /// Evaluates one sample: returns `(sdtw, tdi)` and, if `grad` is given, writes
    /// `wa·∂sdtw/∂ŷ + wt·∂tdi/∂ŷ` into it (overwriting).
    fn sample(
        &mut self,
        pred: &[f64],
        target: &[f64],
        gamma: f64,
        weights: (f64, f64),
        grad: Option<&mut [f64]>,
    ) -> (f64, f64) {
        let n = pred.len();
        self.resize(n);
        let (sdtw, tdi) = self.forward(pred, target, gamma);
        if let Some(g) = grad {
            let (wa, wt) = weights;
            if wt != 0.0 {
                self.hvp_omega(gamma);
            }
            let w = n + 2;
            g.fill(0.0);
            for i in 0..n {
                let row = (i + 1) * w + 1;
                for j in 0..n {
                    let mut gij = wa * self.e[row + j];
                    if wt != 0.0 {
                        gij += wt * self.edot[row + j];
                    }
                    g[j] += gij * 2.0 * (pred[j] - target[i]);
                }
            }
        }
        (sdtw, tdi)
    }
}

fn validate_batch(pred: &[f64], target: &[f64], batch: usize, n: usize) -> Result<()> {
    if batch == 0 || n == 0 {
        return Err(invalid(
            "batch/n",
            format!("batch {batch} and n {n} must be ≥ 1"),
        ));
    }
    check_len("prediction", &[batch, n], pred.len())?;
    check_len("target", &[batch, n], target.len())?;
    check_finite_f64("prediction", pred, n)?;
    check_finite_f64("target", target, n)?;
    Ok(())
}

/// DILATE loss of a batch of `batch` series of length `n` (row-major `[batch, n]`).
///
/// If `grad` is given (length `batch·n`), it receives the gradient of the batch-mean loss with
/// respect to `pred`, in the requested [`GradientForm`]. The samples are spread over
/// `workspaces.len()` threads (at least one workspace is required); the result is bit-identical
/// for any number of threads because every sample is evaluated independently and the batch
/// sums are taken in sample order afterwards.
pub fn dilate_loss(
    pred: &[f64],
    target: &[f64],
    batch: usize,
    n: usize,
    config: DilateConfig,
    grad: Option<(&mut [f64], GradientForm)>,
    workspaces: &mut [DilateWorkspace],
) -> Result<DilateValue> {
    config.validate()?;
    validate_batch(pred, target, batch, n)?;
    if workspaces.is_empty() {
        return Err(invalid(
            "workspaces",
            "at least one DilateWorkspace is needed",
        ));
    }
    let (mut grad, form) = match grad {
        Some((g, form)) => {
            check_len("gradient", &[batch, n], g.len())?;
            (Some(g), form)
        }
        None => (None, GradientForm::True),
    };
    let scale = match form {
        GradientForm::True => 1.0 / batch as f64,
        GradientForm::Reference => 1.0,
    };
    let weights = (config.alpha * scale, (1.0 - config.alpha) * scale);
    let mut per_sample = vec![(0.0f64, 0.0f64); batch];
    let threads = workspaces.len().min(batch);
    let chunk = batch.div_ceil(threads);
    let gamma = config.gamma;
    let run = |ws: &mut DilateWorkspace,
               first: usize,
               out: &mut [(f64, f64)],
               mut g: Option<&mut [f64]>| {
        for (s, o) in out.iter_mut().enumerate() {
            let k = first + s;
            let p = &pred[k * n..(k + 1) * n];
            let t = &target[k * n..(k + 1) * n];
            let gs = g.as_deref_mut().map(|g| &mut g[s * n..(s + 1) * n]);
            *o = ws.sample(p, t, gamma, weights, gs);
        }
    };
    if threads == 1 {
        run(&mut workspaces[0], 0, &mut per_sample, grad.as_deref_mut());
    } else {
        std::thread::scope(|scope| {
            let mut grad_chunks: Vec<Option<&mut [f64]>> = match grad {
                Some(g) => g.chunks_mut(chunk * n).map(Some).collect(),
                None => (0..threads).map(|_| None).collect(),
            };
            for (t, ((ws, out), g)) in workspaces
                .iter_mut()
                .zip(per_sample.chunks_mut(chunk))
                .zip(grad_chunks.drain(..))
                .enumerate()
            {
                let run = &run;
                scope.spawn(move || run(ws, t * chunk, out, g));
            }
        });
    }
    let (mut shape, mut temporal) = (0.0, 0.0);
    for &(s, t) in &per_sample {
        shape += s;
        temporal += t;
    }
    shape /= batch as f64;
    temporal /= batch as f64;
    Ok(DilateValue {
        loss: config.alpha * shape + (1.0 - config.alpha) * temporal,
        shape,
        temporal,
    })
}

/// Mean squared error over all `batch·n` elements; if `grad` is given it receives the true
/// gradient `2(ŷ − y)/(batch·n)`.
pub fn mse_loss(
    pred: &[f64],
    target: &[f64],
    batch: usize,
    n: usize,
    grad: Option<&mut [f64]>,
) -> Result<f64> {
    validate_batch(pred, target, batch, n)?;
    let count = (batch * n) as f64;
    let mut sum = 0.0;
    for (p, t) in pred.iter().zip(target) {
        sum += (p - t) * (p - t);
    }
    if let Some(g) = grad {
        check_len("gradient", &[batch, n], g.len())?;
        for ((g, p), t) in g.iter_mut().zip(pred).zip(target) {
            *g = 2.0 * (p - t) / count;
        }
    }
    Ok(sum / count)
}

/// Soft-DTW value and TDI of one pair of series (no gradient), as used by the validation metrics.
/// Returns `(sdtw, tdi)`.
pub fn soft_dtw_and_tdi(
    pred: &[f64],
    target: &[f64],
    gamma: f64,
    workspace: &mut DilateWorkspace,
) -> Result<(f64, f64)> {
    DilateConfig { alpha: 0.5, gamma }.validate()?;
    validate_batch(pred, target, 1, pred.len())?;
    Ok(workspace.sample(pred, target, gamma, (0.0, 0.0), None))
}

/// Hard dynamic-time-warping distance with squared-difference cost (the γ → 0 limit of soft-DTW).
pub fn dtw(pred: &[f64], target: &[f64]) -> Result<f64> {
    let n = pred.len();
    validate_batch(pred, target, 1, n)?;
    let w = n + 1;
    let mut r = vec![f64::INFINITY; w * w];
    r[0] = 0.0;
    for i in 1..=n {
        for j in 1..=n {
            let d = target[i - 1] - pred[j - 1];
            let best = r[i * w + j - 1]
                .min(r[(i - 1) * w + j - 1])
                .min(r[(i - 1) * w + j]);
            r[i * w + j] = d * d + best;
        }
    }
    Ok(r[n * w + n])
}
