//! The GRU with a linear read-out: forward pass (inference and training), backward through time.
//!
//! Equations and layout are PyTorch's `torch.nn.GRU` (one layer, `batch_first=True`, zero initial
//! state) followed by `torch.nn.Linear(H, 1)` applied at every time step:
//!
//! ```text
//! r  = σ(W_ir x + b_ir + W_hr h + b_hr)
//! z  = σ(W_iz x + b_iz + W_hz h + b_hz)
//! n  = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))
//! h' = (1 − z) ⊙ n + z ⊙ h
//! y  = w · h' + c
//! ```
//!
//! The parameter tensors and their names (see [`TENSOR_NAMES`]) are
//! `gru.weight_ih_l0` `[3H, in]`, `gru.weight_hh_l0` `[3H, H]`, `gru.bias_ih_l0` `[3H]`,
//! `gru.bias_hh_l0` `[3H]` (row blocks r | z | n), `head.weight` `[1, H]` and `head.bias` `[1]`,
//! all row-major f32.
//!
//! Inputs are `[B, T, in]` row-major and outputs `[B, T]`. Each time step costs one small input
//! projection GEMM `[B, in] × [in, 3H]`, one recurrent GEMM `[B, H] × [H, 3H]` and vectorised gate
//! loops. All buffers live in a reusable [`GruWorkspace`] (for inference) or [`GruTape`] (for
//! training): once they are sized this crate allocates nothing per call.
//!
//! On CPUs with AVX-512F, or with AVX2 + FMA, the per-step GEMMs are this module's own
//! register-tiled kernels (`rows_gemm`: 6 × 64 `zmm` tiles, or 6 × 16 `ymm` tiles), which read
//! the weights transposed once per call into the workspace and process the batch in blocks of 12
//! rows whose projections and gates run back to back; they allocate nothing. Both compute every
//! output element as one FMA chain in the same order, so they give the same bits. Otherwise (or
//! with `FTFOF_GEMM=portable`, see [`GEMM_ENV`]) the GEMMs go through `matrixmultiply`, which
//! takes a packing buffer (≈ 100 KB at B = 200, H = 64, served from the heap, not mmap) for every
//! GEMM call, i.e. two per time step regardless of the batch size; the `no_alloc` test bounds
//! both. The two kinds of path sum in different orders (and `matrixmultiply` chooses its own
//! kernels by CPU), so outputs agree to float rounding, not bit for bit, between them; on one
//! path they are deterministic and independent of the threads.
//!
//! The gate kernels are compiled three times (baseline, AVX2 + FMA, AVX-512F) and chosen at run
//! time; all three give bit-identical results. Multi-threading is the caller's choice:
//! [`Gru::forward_parallel`] splits the batch over scoped std threads (spawned per call, ~tens of
//! µs), or a caller with its own pool calls [`Gru::forward`] on batch chunks.

use crate::error::{ModelError, Result, check_finite_f32, check_len, invalid};
use crate::gemm::sgemm;
use crate::math;
use rand::{RngExt, SeedableRng};

/// PyTorch names of the six parameter tensors, in the order used by [`Gru::tensors`].
pub const TENSOR_NAMES: [&str; 6] = [
    "gru.weight_ih_l0",
    "gru.weight_hh_l0",
    "gru.bias_ih_l0",
    "gru.bias_hh_l0",
    "head.weight",
    "head.bias",
];

/// A one-layer GRU with a scalar linear read-out at every time step.
///
/// The same type holds parameter gradients (see [`Gru::zeros`] and [`Gru::backward`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Gru {
    input_size: usize,
    hidden_size: usize,
    /// `gru.weight_ih_l0`, [3H, in].
    w_ih: Vec<f32>,
    /// `gru.weight_hh_l0`, [3H, H].
    w_hh: Vec<f32>,
    /// `gru.bias_ih_l0`, [3H].
    b_ih: Vec<f32>,
    /// `gru.bias_hh_l0`, [3H].
    b_hh: Vec<f32>,
    /// `head.weight`, [1, H].
    head_w: Vec<f32>,
    /// `head.bias`, [1].
    head_b: Vec<f32>,
}

fn check_sizes(input_size: usize, hidden_size: usize) -> Result<()> {
    if input_size == 0 || hidden_size == 0 {
        return Err(invalid(
            "input_size/hidden_size",
            format!("both must be ≥ 1 (got {input_size}, {hidden_size})"),
        ));
    }
    Ok(())
}

impl Gru {
    /// All-zero parameters (also the neutral gradient accumulator).
    pub fn zeros(input_size: usize, hidden_size: usize) -> Result<Self> {
        check_sizes(input_size, hidden_size)?;
        let g = 3 * hidden_size;
        Ok(Self {
            input_size,
            hidden_size,
            w_ih: vec![0.0; g * input_size],
            w_hh: vec![0.0; g * hidden_size],
            b_ih: vec![0.0; g],
            b_hh: vec![0.0; g],
            head_w: vec![0.0; hidden_size],
            head_b: vec![0.0; 1],
        })
    }

    /// PyTorch's default initialisation: every parameter `U(−1/√H, 1/√H)` (for the GRU this is
    /// `torch.nn.GRU`'s rule; for `Linear(H, 1)` Kaiming-uniform with a = √5 gives the same bound),
    /// drawn from a ChaCha8 stream seeded with `seed`, tensor by tensor in [`TENSOR_NAMES`] order.
    pub fn init(input_size: usize, hidden_size: usize, seed: u64) -> Result<Self> {
        let mut g = Self::zeros(input_size, hidden_size)?;
        let k = 1.0 / (hidden_size as f32).sqrt();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for t in g.tensors_mut() {
            for v in t.iter_mut() {
                *v = rng.random_range(-k..k);
            }
        }
        Ok(g)
    }

    /// Builds a model from the six tensors (row-major, PyTorch layout), checking every length.
    #[allow(clippy::too_many_arguments)]
    pub fn from_tensors(
        input_size: usize,
        hidden_size: usize,
        weight_ih: Vec<f32>,
        weight_hh: Vec<f32>,
        bias_ih: Vec<f32>,
        bias_hh: Vec<f32>,
        head_weight: Vec<f32>,
        head_bias: Vec<f32>,
    ) -> Result<Self> {
        check_sizes(input_size, hidden_size)?;
        let g = Self {
            input_size,
            hidden_size,
            w_ih: weight_ih,
            w_hh: weight_hh,
            b_ih: bias_ih,
            b_hh: bias_hh,
            head_w: head_weight,
            head_b: head_bias,
        };
        let shapes = g.shapes();
        for ((name, t), shape) in TENSOR_NAMES.iter().zip(g.tensors()).zip(shapes.iter()) {
            if t.len() != shape.iter().product::<usize>() {
                return Err(ModelError::WrongShape {
                    name: name.to_string(),
                    expected: shape.clone(),
                    got: vec![t.len()],
                });
            }
            if let Some(i) = t.iter().position(|v| !v.is_finite()) {
                return Err(ModelError::NonFiniteData {
                    what: format!("tensor {name}"),
                    row: 0,
                    index: i,
                    value: f64::from(t[i]),
                });
            }
        }
        Ok(g)
    }

    /// Number of input features per time step.
    pub fn input_size(&self) -> usize {
        self.input_size
    }

    /// Hidden size H.
    pub fn hidden_size(&self) -> usize {
        self.hidden_size
    }

    /// Total number of scalar parameters.
    pub fn num_params(&self) -> usize {
        self.tensors().iter().map(|t| t.len()).sum()
    }

    /// PyTorch shapes of the six tensors, in [`TENSOR_NAMES`] order.
    pub fn shapes(&self) -> [Vec<usize>; 6] {
        let (i, h) = (self.input_size, self.hidden_size);
        [
            vec![3 * h, i],
            vec![3 * h, h],
            vec![3 * h],
            vec![3 * h],
            vec![1, h],
            vec![1],
        ]
    }

    /// The six tensors, in [`TENSOR_NAMES`] order.
    pub fn tensors(&self) -> [&[f32]; 6] {
        [
            &self.w_ih,
            &self.w_hh,
            &self.b_ih,
            &self.b_hh,
            &self.head_w,
            &self.head_b,
        ]
    }

    /// The six tensors, mutably, in [`TENSOR_NAMES`] order.
    pub fn tensors_mut(&mut self) -> [&mut [f32]; 6] {
        [
            &mut self.w_ih,
            &mut self.w_hh,
            &mut self.b_ih,
            &mut self.b_hh,
            &mut self.head_w,
            &mut self.head_b,
        ]
    }

    /// Sets every parameter to zero (keeps the sizes).
    pub fn fill_zero(&mut self) {
        for t in self.tensors_mut() {
            t.fill(0.0);
        }
    }

    /// Euclidean norm of all parameters taken together (computed in f64, in a fixed order).
    pub fn global_norm(&self) -> f64 {
        self.tensors()
            .iter()
            .flat_map(|t| t.iter())
            .map(|&v| f64::from(v) * f64::from(v))
            .sum::<f64>()
            .sqrt()
    }

    /// True if every parameter is finite.
    pub fn all_finite(&self) -> bool {
        self.tensors()
            .iter()
            .all(|t| t.iter().all(|v| v.is_finite()))
    }

    /// Folds an affine input normalisation `x_n = (x − mean)/std` and an output de-normalisation
    /// `y = y_n·out_std + out_mean` into the weights, so that the returned model maps raw inputs to
    /// physical outputs at no extra cost per evaluation.
    pub fn fold_normalisation(
        &self,
        in_mean: &[f32],
        in_std: &[f32],
        out_mean: f32,
        out_std: f32,
    ) -> Result<Self> {
        check_len("input mean", &[self.input_size], in_mean.len())?;
        check_len("input std", &[self.input_size], in_std.len())?;
        if in_std
            .iter()
            .chain([&out_std])
            .any(|s| !(s.is_finite() && *s > 0.0))
        {
            return Err(invalid(
                "std",
                "every standard deviation must be finite and > 0",
            ));
        }
        let mut g = self.clone();
        let i = self.input_size;
        for row in 0..3 * self.hidden_size {
            let mut shift = 0.0f32;
            for c in 0..i {
                let w = self.w_ih[row * i + c] / in_std[c];
                g.w_ih[row * i + c] = w;
                shift += w * in_mean[c];
            }
            g.b_ih[row] -= shift;
        }
        for w in g.head_w.iter_mut() {
            *w *= out_std;
        }
        g.head_b[0] = self.head_b[0] * out_std + out_mean;
        Ok(g)
    }

    fn check_input(&self, x: &[f32], batch: usize, steps: usize) -> Result<()> {
        if batch == 0 || steps == 0 {
            return Err(invalid("batch/steps", "both must be ≥ 1"));
        }
        check_len(
            "input x [B, T, in]",
            &[batch, steps, self.input_size],
            x.len(),
        )?;
        check_finite_f32("input x", x, steps * self.input_size)
    }

    /// Writes the folded biases `[b_ir + b_hr, b_iz + b_hz, b_in]` into `bias` (length 3H).
    fn folded_bias(&self, bias: &mut [f32]) {
        let h = self.hidden_size;
        for (j, v) in bias.iter_mut().enumerate() {
            *v = if j < 2 * h {
                self.b_ih[j] + self.b_hh[j]
            } else {
                self.b_ih[j]
            };
        }
    }

    /// Writes the weights transposed for [`rows_gemm`]: `whh_t` `[H, 3H]` and `wih_t` `[in, 3H]`
    /// (row `k` holds input `k`'s weight into every gate unit). Once per forward call: the
    /// steps then read them in place.
    fn pack_weights(&self, whh_t: &mut Vec<f32>, wih_t: &mut Vec<f32>) {
        let (i, h) = (self.input_size, self.hidden_size);
        let g = 3 * h;
        for (dst, src, k) in [(whh_t, &self.w_hh, h), (wih_t, &self.w_ih, i)] {
            dst.resize(k * g, 0.0);
            for (unit, row) in src.chunks_exact(k).enumerate() {
                for (kk, &v) in row.iter().enumerate() {
                    dst[kk * g + unit] = v;
                }
            }
        }
    }

    /// `gh ← h·W_hhᵀ` ([B, H] × [H, 3H]) for one step.
    fn hidden_projection(&self, batch: usize, hs: &[f32], whh_t: &[f32], gh: &mut [f32]) {
        let (h, g) = (self.hidden_size, 3 * self.hidden_size);
        if !rows_gemm(batch, h, g, hs, h, whh_t, Init::Zero, gh, g) {
            sgemm(
                batch,
                h,
                g,
                1.0,
                hs,
                (h, 1),
                &self.w_hh,
                (1, h),
                0.0,
                gh,
                (g, 1),
            );
        }
    }

    /// Fills `gi` ([B, 3H]) with the input projection of time step `t` plus the folded biases:
    /// one `[B, in] × [in, 3H]` GEMM reading `x` with row stride `T·in`.
    ///
    /// The projection is done step by step rather than for all steps in one GEMM: the all-steps
    /// buffer is `B·T·3H` floats (15 MB at B = 200, T = 100, H = 64), and reading it back step by
    /// step from memory made the forward pass about 2× slower than keeping one step's projection
    /// in L2 (measured 30 ms against 18 ms, and 9 ms after vectorising the gates). Fusing the
    /// projection into the gate loop instead was measured slower again (13 ms against 9 ms).
    #[allow(clippy::too_many_arguments)]
    fn step_projection(
        &self,
        x: &[f32],
        steps: usize,
        t: usize,
        batch: usize,
        bias: &[f32],
        wih_t: &[f32],
        gi: &mut [f32],
    ) {
        let (i, g) = (self.input_size, 3 * self.hidden_size);
        let xt = &x[t * i..];
        if rows_gemm(batch, i, g, xt, steps * i, wih_t, Init::Row(bias), gi, g) {
            return;
        }
        for row in gi[..batch * g].chunks_exact_mut(g) {
            row.copy_from_slice(bias);
        }
        sgemm(
            batch,
            i,
            g,
            1.0,
            xt,
            (steps * i, 1),
            &self.w_ih,
            (1, i),
            1.0,
            gi,
            (g, 1),
        );
    }

    /// Batched forward pass: `x` is `[batch, steps, in]`, `out` receives `[batch, steps]`.
    /// No allocation by this crate once `ws` has been sized by a first call of the same (or larger)
    /// size (see the module doc for `matrixmultiply`'s packing buffers).
    pub fn forward(
        &self,
        x: &[f32],
        batch: usize,
        steps: usize,
        out: &mut [f32],
        ws: &mut GruWorkspace,
    ) -> Result<()> {
        self.check_input(x, batch, steps)?;
        check_len("output [B, T]", &[batch, steps], out.len())?;
        self.forward_unchecked(x, batch, steps, out, None, ws);
        Ok(())
    }

    /// Like [`Gru::forward`], also writing the hidden state of every step into `hidden`
    /// (`[batch, steps, H]`, PyTorch's GRU output).
    pub fn forward_with_hidden(
        &self,
        x: &[f32],
        batch: usize,
        steps: usize,
        out: &mut [f32],
        hidden: &mut [f32],
        ws: &mut GruWorkspace,
    ) -> Result<()> {
        self.check_input(x, batch, steps)?;
        check_len("output [B, T]", &[batch, steps], out.len())?;
        check_len(
            "hidden [B, T, H]",
            &[batch, steps, self.hidden_size],
            hidden.len(),
        )?;
        self.forward_unchecked(x, batch, steps, out, Some(hidden), ws);
        Ok(())
    }

    /// Batched forward pass spread over `workspaces.len()` threads (scoped std threads; the batch
    /// is split into contiguous chunks, each run single-threaded). Results are identical to
    /// [`Gru::forward`] for any number of threads.
    pub fn forward_parallel(
        &self,
        x: &[f32],
        batch: usize,
        steps: usize,
        out: &mut [f32],
        workspaces: &mut [GruWorkspace],
    ) -> Result<()> {
        self.check_input(x, batch, steps)?;
        check_len("output [B, T]", &[batch, steps], out.len())?;
        if workspaces.is_empty() {
            return Err(invalid("workspaces", "at least one GruWorkspace is needed"));
        }
        let threads = workspaces.len().min(batch);
        if threads == 1 {
            self.forward_unchecked(x, batch, steps, out, None, &mut workspaces[0]);
            return Ok(());
        }
        let chunk = batch.div_ceil(threads);
        let xs = steps * self.input_size;
        std::thread::scope(|scope| {
            for ((xc, oc), ws) in x
                .chunks(chunk * xs)
                .zip(out.chunks_mut(chunk * steps))
                .zip(workspaces.iter_mut())
            {
                let b = oc.len() / steps;
                scope.spawn(move || self.forward_unchecked(xc, b, steps, oc, None, ws));
            }
        });
        Ok(())
    }

    fn forward_unchecked(
        &self,
        x: &[f32],
        batch: usize,
        steps: usize,
        out: &mut [f32],
        mut hidden: Option<&mut [f32]>,
        ws: &mut GruWorkspace,
    ) {
        let h = self.hidden_size;
        let g = 3 * h;
        ws.ensure(batch, steps, h, self.input_size);
        let GruWorkspace {
            gi,
            gh,
            h: hs,
            bias,
            whh_t,
            wih_t,
        } = ws;
        self.folded_bias(bias);
        self.pack_weights(whh_t, wih_t);
        let hs = &mut hs[..batch * h];
        hs.fill(0.0);
        let gh = &mut gh[..batch * g];
        let b_hn = &self.b_hh[2 * h..];
        let hb = self.head_b[0];
        let gate = gate_fn();
        let (i, block) = (self.input_size, step_block(batch));
        for t in 0..steps {
            for b0 in (0..batch).step_by(block) {
                let nb = block.min(batch - b0);
                let hblk = &mut hs[b0 * h..][..nb * h];
                let (ghb, gib) = (&mut gh[..nb * g], &mut gi[..nb * g]);
                if t == 0 {
                    ghb.fill(0.0);
                } else {
                    self.hidden_projection(nb, hblk, whh_t, ghb);
                }
                self.step_projection(&x[b0 * steps * i..], steps, t, nb, bias, wih_t, gib);
                for r in 0..nb {
                    let b = b0 + r;
                    let hrow = &mut hblk[r * h..][..h];
                    gate(&mut gib[r * g..][..g], &ghb[r * g..][..g], b_hn, hrow);
                    out[b * steps + t] = dot(hrow, &self.head_w) + hb;
                    if let Some(hid) = hidden.as_deref_mut() {
                        hid[(b * steps + t) * h..][..h].copy_from_slice(hrow);
                    }
                }
            }
        }
    }

    /// Training forward pass: like [`Gru::forward`] but records in `tape` what
    /// [`Gru::backward`] needs.
    pub fn forward_train(
        &self,
        x: &[f32],
        batch: usize,
        steps: usize,
        out: &mut [f32],
        tape: &mut GruTape,
    ) -> Result<()> {
        self.check_input(x, batch, steps)?;
        check_len("output [B, T]", &[batch, steps], out.len())?;
        let h = self.hidden_size;
        let g = 3 * h;
        tape.ensure(batch, steps, h, self.input_size);
        tape.batch = batch;
        tape.steps = steps;
        tape.hidden = h;
        self.folded_bias(&mut tape.bias);
        self.pack_weights(&mut tape.whh_t, &mut tape.wih_t);
        let kernel = train_fn();
        let bh = batch * h;
        tape.hs[..bh].fill(0.0);
        let b_hn = &self.b_hh[2 * h..];
        let hb = self.head_b[0];
        let (i, block) = (self.input_size, step_block(batch));
        for t in 0..steps {
            let (prev, next) = tape.hs.split_at_mut((t + 1) * bh);
            let hprev = &prev[t * bh..];
            let hnext = &mut next[..bh];
            let off = t * bh;
            for b0 in (0..batch).step_by(block) {
                let nb = block.min(batch - b0);
                let hp = &hprev[b0 * h..][..nb * h];
                let ghb = &mut tape.gh[..nb * g];
                if t == 0 {
                    ghb.fill(0.0);
                } else {
                    self.hidden_projection(nb, hp, &tape.whh_t, ghb);
                }
                let gib = &mut tape.gi[..nb * g];
                let xb = &x[b0 * steps * i..];
                self.step_projection(xb, steps, t, nb, &tape.bias, &tape.wih_t, gib);
                for r in 0..nb {
                    let b = b0 + r;
                    let hn = &mut hnext[b * h..][..h];
                    kernel(
                        &gib[r * g..][..g],
                        &ghb[r * g..][..g],
                        b_hn,
                        &hp[r * h..][..h],
                        &mut *hn,
                        &mut tape.r[off + b * h..][..h],
                        &mut tape.z[off + b * h..][..h],
                        &mut tape.n[off + b * h..][..h],
                        &mut tape.ghn[off + b * h..][..h],
                    );
                    out[b * steps + t] = dot(hn, &self.head_w) + hb;
                }
            }
        }
        Ok(())
    }

    /// Backward through time. `x` must be the input given to the [`Gru::forward_train`] call that
    /// filled `tape`, `dy` (`[batch, steps]`) the gradient of the loss with respect to the outputs.
    /// Writes (overwrites) the parameter gradients into `grads`.
    pub fn backward(
        &self,
        x: &[f32],
        dy: &[f32],
        tape: &mut GruTape,
        grads: &mut Gru,
    ) -> Result<()> {
        let (batch, steps, h) = (tape.batch, tape.steps, tape.hidden);
        if batch == 0 || h != self.hidden_size {
            return Err(invalid("tape", "run forward_train with this model first"));
        }
        check_len(
            "input x [B, T, in]",
            &[batch, steps, self.input_size],
            x.len(),
        )?;
        check_len("dy [B, T]", &[batch, steps], dy.len())?;
        check_finite_f32("dy", dy, steps)?;
        if grads.input_size != self.input_size || grads.hidden_size != h {
            return Err(invalid(
                "grads",
                format!(
                    "gradient holder is ({}, {}), model is ({}, {})",
                    grads.input_size, grads.hidden_size, self.input_size, h
                ),
            ));
        }
        let g = 3 * h;
        let bh = batch * h;
        let i = self.input_size;
        grads.fill_zero();
        let GruTape {
            hs,
            r,
            z,
            n,
            ghn,
            dgi,
            dgh,
            dh,
            dh2,
            ..
        } = tape;
        let mut dh: &mut [f32] = &mut dh[..bh];
        let mut dh2: &mut [f32] = &mut dh2[..bh];
        dh.fill(0.0);
        // Head gradients.
        for t in 0..steps {
            for b in 0..batch {
                let d = dy[b * steps + t];
                grads.head_b[0] += d;
                let hrow = &hs[(t + 1) * bh + b * h..][..h];
                for (gw, &hv) in grads.head_w.iter_mut().zip(hrow) {
                    *gw += d * hv;
                }
            }
        }
        let kernel = back_fn();
        for t in (0..steps).rev() {
            let off = t * bh;
            for b in 0..batch {
                kernel(
                    &dh[b * h..][..h],
                    dy[b * steps + t],
                    &self.head_w,
                    &hs[off + b * h..][..h],
                    &r[off + b * h..][..h],
                    &z[off + b * h..][..h],
                    &n[off + b * h..][..h],
                    &ghn[off + b * h..][..h],
                    &mut dh2[b * h..][..h],
                    &mut dgi[(b * steps + t) * g..][..g],
                    &mut dgh[(t * batch + b) * g..][..g],
                );
            }
            if t > 0 {
                let dgh_t = &dgh[t * batch * g..][..batch * g];
                // dh_{t−1} += dGh_t · W_hh: W_hh [3H, H] is already laid out as the k × cols
                // operand, so the fast path needs no packing at all.
                let fast = rows_gemm(
                    batch,
                    g,
                    h,
                    dgh_t,
                    g,
                    &self.w_hh,
                    Init::Accumulate,
                    &mut *dh2,
                    h,
                );
                if !fast {
                    sgemm(
                        batch,
                        g,
                        h,
                        1.0,
                        dgh_t,
                        (g, 1),
                        &self.w_hh,
                        (h, 1),
                        1.0,
                        &mut *dh2,
                        (h, 1),
                    );
                }
            }
            std::mem::swap(&mut dh, &mut dh2);
        }
        let rows = batch * steps;
        // dW_ih = dGiᵀ X  ([3H, B·T] × [B·T, in]); dW_hh = dGhᵀ H_prev ([3H, T·B] × [T·B, H]).
        sgemm(
            g,
            rows,
            i,
            1.0,
            dgi,
            (1, g),
            x,
            (i, 1),
            0.0,
            &mut grads.w_ih,
            (i, 1),
        );
        sgemm(
            g,
            rows,
            h,
            1.0,
            dgh,
            (1, g),
            hs,
            (h, 1),
            0.0,
            &mut grads.w_hh,
            (h, 1),
        );
        bias_grads(&dgi[..rows * g], &dgh[..rows * g], grads);
        Ok(())
    }
}

/// `b_ih += Σ_rows dGi`, `b_hh += Σ_rows dGh` (rows in order, the same on every path).
fn bias_grads(dgi: &[f32], dgh: &[f32], grads: &mut Gru) {
    let g = grads.b_ih.len();
    for row in dgi.chunks_exact(g) {
        for (acc, v) in grads.b_ih.iter_mut().zip(row) {
            *acc += v;
        }
    }
    for row in dgh.chunks_exact(g) {
        for (acc, v) in grads.b_hh.iter_mut().zip(row) {
            *acc += v;
        }
    }
}

/// Builds, for an `#[inline(always)]` kernel, a selector that returns the widest available
/// build of it: AVX-512F or AVX2 + FMA (runtime detection) or the baseline. Every build performs
/// the same IEEE operations in the same order (Rust never contracts `a * b + c` into an FMA), so
/// the results are bit-identical whatever the CPU.
macro_rules! multiversion {
    ($select:ident, $kernel:ident, fn($($arg:ident: $ty:ty),* $(,)?) $(,)?) => {
        fn $select() -> fn($($ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                #[allow(clippy::too_many_arguments)]
                fn avx512($($arg: $ty),*) {
                    $kernel($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                fn avx2($($arg: $ty),*) {
                    $kernel($($arg),*)
                }
                #[allow(clippy::too_many_arguments)]
                fn avx512_entry($($arg: $ty),*) {
                    // SAFETY: only returned after AVX-512F was detected at run time.
                    unsafe { avx512($($arg),*) }
                }
                #[allow(clippy::too_many_arguments)]
                fn avx2_entry($($arg: $ty),*) {
                    // SAFETY: only returned after AVX2 and FMA were detected at run time.
                    unsafe { avx2($($arg),*) }
                }
                if std::arch::is_x86_feature_detected!("avx512f") {
                    return avx512_entry;
                }
                if std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    return avx2_entry;
                }
            }
            $kernel
        }
    };
}

multiversion!(
    gate_fn,
    infer_row,
    fn(gi: &mut [f32], gh: &[f32], b_hn: &[f32], h: &mut [f32])
);
multiversion!(
    train_fn,
    train_row,
    fn(
        gi: &[f32],
        gh: &[f32],
        b_hn: &[f32],
        hp: &[f32],
        hn: &mut [f32],
        r: &mut [f32],
        z: &mut [f32],
        n: &mut [f32],
        ghn: &mut [f32],
    )
);
multiversion!(
    back_fn,
    back_row,
    fn(
        dh: &[f32],
        dy: f32,
        head_w: &[f32],
        hp: &[f32],
        r: &[f32],
        z: &[f32],
        n: &[f32],
        ghn: &[f32],
        carry: &mut [f32],
        dgi: &mut [f32],
        dgh: &mut [f32],
    )
);

/// One GRU step of one batch row for inference: updates `h` in place from the input projection
/// `gi` (with folded biases) and the hidden projection `gh` (without biases). `gi`'s r and z
/// thirds are overwritten with the gate values (scratch: the next step recomputes `gi`).
///
/// Two passes over the row instead of one: each element's r → n → h' is a long dependent
/// chain (two exponentials, two divisions) and one pass has ≈ 90 instructions per vector, so
/// the reorder buffer held only a few elements' chains and the loop waited on latency. The r
/// and z gates are independent of each other and n only needs r, so computing r and z for the
/// whole row first, then n and h', gives the same operations per element (the same bits) with
/// shorter chains per pass (measured on AMD EPYC: −8 to −10 % forward CPU time).
#[inline(always)]
fn infer_row(gi: &mut [f32], gh: &[f32], b_hn: &[f32], h: &mut [f32]) {
    let hn = h.len();
    let (gi_r, rest) = gi[..3 * hn].split_at_mut(hn);
    let (gi_z, gi_n) = rest.split_at_mut(hn);
    let (gh_r, gh_z, gh_n) = (&gh[..hn], &gh[hn..2 * hn], &gh[2 * hn..3 * hn]);
    let b_hn = &b_hn[..hn];
    for j in 0..hn {
        gi_r[j] = math::sigmoid(gi_r[j] + gh_r[j]);
        gi_z[j] = math::sigmoid(gi_z[j] + gh_z[j]);
    }
    for j in 0..hn {
        let (r, z) = (gi_r[j], gi_z[j]);
        let n = math::tanh(gi_n[j] + r * (gh_n[j] + b_hn[j]));
        h[j] = n + z * (h[j] - n);
    }
}

/// Training version of [`infer_row`] (same arithmetic, same two passes) for one batch row:
/// `hn` ← the new hidden state from `gi`, `gh` (as in `infer_row`) and the previous state `hp`,
/// recording r, z, n and `W_hn h + b_hn` (`ghn`).
///
/// The slices are separate arguments, not fields of a struct, because only function arguments
/// carry Rust's no-alias guarantee to LLVM: with nine slices behind one `&mut` struct the loop
/// needed more run-time overlap checks than LLVM emits and stayed scalar (measured: two thirds
/// of its time in scalar `vaddss`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn train_row(
    gi: &[f32],
    gh: &[f32],
    b_hn: &[f32],
    hp: &[f32],
    hn: &mut [f32],
    r: &mut [f32],
    z: &mut [f32],
    n: &mut [f32],
    ghn: &mut [f32],
) {
    let h = hn.len();
    let (gi, gh) = (&gi[..3 * h], &gh[..3 * h]);
    let (hp, b_hn) = (&hp[..h], &b_hn[..h]);
    let (r, z, n, ghn) = (&mut r[..h], &mut z[..h], &mut n[..h], &mut ghn[..h]);
    for j in 0..h {
        r[j] = math::sigmoid(gi[j] + gh[j]);
        z[j] = math::sigmoid(gi[h + j] + gh[h + j]);
    }
    for j in 0..h {
        let (rv, zv) = (r[j], z[j]);
        let hnv = gh[2 * h + j] + b_hn[j];
        let nv = math::tanh(gi[2 * h + j] + rv * hnv);
        n[j] = nv;
        ghn[j] = hnv;
        hn[j] = nv + zv * (hp[j] - nv);
    }
}

/// One backward step of one batch row. In: `dh` (∂L/∂h_t from later steps), `dy` (∂L/∂y_t),
/// the head weight, the previous state `hp` and the recorded r, z, n, `ghn`. Out: `carry` (the
/// direct part of ∂L/∂h_{t−1}, `dh ⊙ z`), `dgi` (gradients of the input-side pre-activations
/// [r | z | n]) and `dgh` (hidden side, [r | z | W_hn h + b_hn]). Separate slice arguments for
/// the reason given at [`train_row`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn back_row(
    dh: &[f32],
    dy: f32,
    head_w: &[f32],
    hp: &[f32],
    r: &[f32],
    z: &[f32],
    n: &[f32],
    ghn: &[f32],
    carry: &mut [f32],
    dgi: &mut [f32],
    dgh: &mut [f32],
) {
    let h = carry.len();
    let (dh, hw, hp) = (&dh[..h], &head_w[..h], &hp[..h]);
    let (rr, zz, nn, gn) = (&r[..h], &z[..h], &n[..h], &ghn[..h]);
    let (dgi_r, rest) = dgi[..3 * h].split_at_mut(h);
    let (dgi_z, dgi_n) = rest.split_at_mut(h);
    let (dgh_r, rest) = dgh[..3 * h].split_at_mut(h);
    let (dgh_z, dgh_n) = rest.split_at_mut(h);
    let d = dy;
    let carry = &mut carry[..h];
    for j in 0..h {
        let dhv = dh[j] + d * hw[j];
        let (rv, zv, nv) = (rr[j], zz[j], nn[j]);
        let dn = dhv * (1.0 - zv);
        let dz = dhv * (hp[j] - nv);
        let dan = dn * (1.0 - nv * nv);
        let dar = dan * gn[j] * rv * (1.0 - rv);
        let daz = dz * zv * (1.0 - zv);
        dgi_r[j] = dar;
        dgi_z[j] = daz;
        dgi_n[j] = dan;
        dgh_r[j] = dar;
        dgh_z[j] = daz;
        dgh_n[j] = dan * rv;
        carry[j] = dhv * zv;
    }
}

/// Dot product with 8 independent accumulators (vectorisable; fixed order, so deterministic).
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Batch rows per block of one time step: with the fast GEMM ([`rows_gemm`]), each block's two
/// projections and its gates run back to back, so the block's `gh` and `gi` rows (2 × 12 × 3H
/// floats, 18 KB at H = 64) are still in L1 when the gates read them, instead of a [B, 3H] pair
/// (300 KB at B = 200) written to L2 by one GEMM over the whole batch and read back by the gates.
/// Without it (`sgemm` packs on every call, so small calls cost more) the whole batch is one block.
fn step_block(batch: usize) -> usize {
    const FUSED_ROWS: usize = 12;
    if fast_gemm_available() {
        FUSED_ROWS.min(batch)
    } else {
        batch
    }
}

/// Which GEMM path the GRU uses on this CPU: `"avx512"` or `"avx2"` (the register-tiled
/// kernels) or `"matrixmultiply"` (the portable path). The two register-tiled kernels compute
/// the same FMA chains, but `matrixmultiply` rounds differently, so outputs are bit-identical
/// only between machines on the same path; run manifests record it.
pub fn gemm_kernel() -> &'static str {
    match fast_gemm() {
        FastGemm::Avx512 => "avx512",
        FastGemm::Avx2 => "avx2",
        FastGemm::Portable => "matrixmultiply",
    }
}

/// The environment variable that chooses the GEMM path: unset or `auto` takes the fastest
/// path the CPU has, `portable` forces the `matrixmultiply` path that every CPU can run. It
/// lets a machine with AVX-512F or AVX2 + FMA reproduce, bit for bit, what a CPU with neither
/// computes (CI runs the study tests both ways), and is read once per process.
pub const GEMM_ENV: &str = "FTFOF_GEMM";

/// The GEMM path asked for through [`GEMM_ENV`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GemmRequest {
    /// The fastest path this CPU has (the default).
    Auto,
    /// The portable `matrixmultiply` path, whatever the CPU.
    Portable,
}

/// Reads [`GEMM_ENV`]: unset or empty is [`GemmRequest::Auto`]; any value other than `auto`
/// or `portable` is an error naming the variable and the values it takes (front ends call this
/// at start-up so that a typo is reported instead of silently ignored).
pub fn gemm_request() -> crate::Result<GemmRequest> {
    match std::env::var(GEMM_ENV) {
        Err(std::env::VarError::NotPresent) => Ok(GemmRequest::Auto),
        Ok(v) if v.is_empty() || v.eq_ignore_ascii_case("auto") => Ok(GemmRequest::Auto),
        Ok(v) if v.eq_ignore_ascii_case("portable") => Ok(GemmRequest::Portable),
        Ok(v) => Err(crate::ModelError::InvalidArgument {
            what: GEMM_ENV.into(),
            why: format!("`{v}` is not a GEMM path; use `auto` (the default) or `portable`"),
        }),
        Err(std::env::VarError::NotUnicode(_)) => Err(crate::ModelError::InvalidArgument {
            what: GEMM_ENV.into(),
            why: "not valid Unicode; use `auto` (the default) or `portable`".into(),
        }),
    }
}

/// The register-tiled GEMM kernel this process runs, chosen once from the CPU and [`GEMM_ENV`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FastGemm {
    /// 6 × 64 tiles of 16-lane `zmm` FMAs.
    Avx512,
    /// 6 × 16 tiles of 8-lane `ymm` FMAs, for CPUs with AVX2 + FMA but no AVX-512F.
    Avx2,
    /// None: the `matrixmultiply` path (forced, or a CPU without AVX2 + FMA).
    Portable,
}

/// Which kernel [`rows_gemm`] runs: AVX-512F if the CPU has it, else AVX2 + FMA, else none;
/// always none when [`GEMM_ENV`] asks for the portable path (an invalid value counts as `auto`
/// here; [`gemm_request`] reports it).
fn fast_gemm() -> FastGemm {
    #[cfg(test)]
    if tests::FORCE_PORTABLE.get() {
        return FastGemm::Portable;
    }
    static FAST: std::sync::OnceLock<FastGemm> = std::sync::OnceLock::new();
    *FAST.get_or_init(|| {
        if matches!(gemm_request(), Ok(GemmRequest::Portable)) {
            return FastGemm::Portable;
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return FastGemm::Avx512;
            }
            if avx2_fma_detected() {
                return FastGemm::Avx2;
            }
        }
        FastGemm::Portable
    })
}

/// True if the CPU has AVX2 and FMA (every AVX-512F CPU this crate targets has both).
#[cfg(target_arch = "x86_64")]
fn avx2_fma_detected() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// True if [`rows_gemm`] runs (either register-tiled kernel) instead of `sgemm`.
fn fast_gemm_available() -> bool {
    fast_gemm() != FastGemm::Portable
}

/// How [`rows_gemm`] starts each output element before adding the products.
#[derive(Clone, Copy)]
enum Init<'a> {
    /// From 0 (`C = A·B`).
    Zero,
    /// From a row vector added to every row (`C = 1·bᵀ + A·B`; the folded biases).
    Row(&'a [f32]),
    /// From the current contents (`C += A·B`).
    Accumulate,
}

/// `C[r, :] ← init + Σ_k A[r, k]·B[k, :]` for `rows` rows, where `B` is `k × cols` row-major and
/// contiguous (a weight packed once per call), `A` rows start `lda` apart and `C` rows `ldc`.
///
/// This replaces `matrixmultiply::sgemm` for the per-step GEMMs on CPUs with AVX-512F or
/// AVX2 + FMA:
/// `sgemm` packs both operands on every call, so the constant weight was repacked at each of
/// the T steps, and the packing was ≈ 28 % of the GEMM time in the profile of a full run. Here
/// the weight is read in place and `A` straight from its rows. Every element is one fused
/// multiply-add chain over `k` in increasing order, started from `init`, so the result does not
/// depend on the register tiling or on how the rows are split over threads.
///
/// The AVX-512 and AVX2 kernels compute the same chains, so they give the same bits.
///
/// Returns `false` (doing nothing) on the portable path (forced by [`GEMM_ENV`], or a CPU
/// without AVX-512F and without AVX2 + FMA); the caller then uses `sgemm`.
#[allow(clippy::too_many_arguments)]
fn rows_gemm(
    rows: usize,
    k: usize,
    cols: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    init: Init<'_>,
    c: &mut [f32],
    ldc: usize,
) -> bool {
    if rows == 0 || cols == 0 {
        return true;
    }
    assert!(
        k == 0 || (rows - 1) * lda + k <= a.len(),
        "rows_gemm A out of range"
    );
    assert!(k * cols <= b.len(), "rows_gemm B out of range");
    assert!(
        (rows - 1) * ldc + cols <= c.len(),
        "rows_gemm C out of range"
    );
    if let Init::Row(v) = init {
        assert!(v.len() >= cols, "rows_gemm init row too short");
    }
    #[cfg(target_arch = "x86_64")]
    match fast_gemm() {
        FastGemm::Avx512 => {
            // SAFETY: AVX-512F was detected; every address the kernel touches is inside the
            // slices (checked above: rows of A up to `k`, B `k × cols`, rows of C up to `cols`),
            // and `c` is uniquely borrowed, so it does not alias `a`, `b` or the init row.
            unsafe { avx512::rows_gemm(rows, k, cols, a, lda, b, init, c, ldc) };
            return true;
        }
        FastGemm::Avx2 => {
            // SAFETY: AVX2 and FMA were detected; the bounds are the ones checked above (A row
            // `r`, element `kk` at `r·lda + kk`; B row `kk` at `kk·cols`), `c` is unique.
            unsafe {
                avx2::gemm(
                    rows,
                    k,
                    cols,
                    a.as_ptr(),
                    (lda, 1),
                    b.as_ptr(),
                    init,
                    c.as_mut_ptr(),
                    ldc,
                )
            };
            return true;
        }
        FastGemm::Portable => {}
    }
    false
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::Init;
    use std::arch::x86_64::*;

    /// Output rows per register tile.
    const MR: usize = 6;
    /// 8-lane vectors per register tile (16 columns): 6 × 2 accumulators, 2 weight vectors and
    /// a broadcast fit the 16 ymm registers, and 12 independent FMA chains cover the FMA
    /// latency × throughput of current cores.
    const NV: usize = 2;

    /// `C[r, :] ← init + Σ_kk A(r, kk)·B[kk, :]` where `A(r, kk)` is at `a + r·sa.0 + kk·sa.1`
    /// (so the same kernel reads a row-major operand, `(lda, 1)`, or a transposed one, `(1, m)`),
    /// `B` is `k × cols` row-major and contiguous, and `C` rows are `ldc` apart. Each element is
    /// one FMA chain over `kk` in increasing order from `init`, exactly like the AVX-512 kernel,
    /// so the two give the same bits.
    ///
    /// # Safety
    /// The CPU must have AVX2 and FMA, and every address described above must be valid
    /// (`c` writable and not aliasing `a`, `b` or the init row, which must hold `cols` values).
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn gemm(
        rows: usize,
        k: usize,
        cols: usize,
        a: *const f32,
        sa: (usize, usize),
        b: *const f32,
        init: Init<'_>,
        c: *mut f32,
        ldc: usize,
    ) {
        // Column tiles outermost: a 16-column slice of B (4 KB at k = 64) stays in L1 while
        // all row tiles stream past it.
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let mut c0 = 0;
        while c0 < cols {
            let w = (cols - c0).min(8 * NV);
            let nv = w.div_ceil(8);
            let tail = w - 8 * (nv - 1);
            // Lanes below `tail` of the last vector are live (sign bit set for maskload).
            let mask = _mm256_cmpgt_epi32(_mm256_set1_epi32(tail as i32), lanes);
            let p = Tile {
                k,
                a,
                sa,
                b,
                ldb: cols,
                init,
                c,
                ldc,
                c0,
                mask,
            };
            // SAFETY (all calls below): the tiles stay inside rows × cols (c0 + w ≤ cols,
            // r0 + R ≤ rows), as the caller guarantees.
            unsafe {
                let mut r0 = 0;
                while r0 + MR <= rows {
                    row_tile::<MR>(&p, r0, nv, tail);
                    r0 += MR;
                }
                // The remaining 1–5 rows as one tile, not row by row: a one-row tile has only
                // one or two FMA chains, which wait on the FMA latency (the 32-row training
                // batch leaves two rows per 12-row block and in the BPTT GEMM).
                match rows - r0 {
                    0 => {}
                    1 => row_tile::<1>(&p, r0, nv, tail),
                    2 => row_tile::<2>(&p, r0, nv, tail),
                    3 => row_tile::<3>(&p, r0, nv, tail),
                    4 => row_tile::<4>(&p, r0, nv, tail),
                    _ => row_tile::<5>(&p, r0, nv, tail),
                }
            }
            c0 += w;
        }
    }

    /// One `R`-row tile at `r0` of the column tile `p` (`nv` vectors, `tail` live lanes in
    /// the last).
    ///
    /// # Safety
    /// As [`tile`].
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn row_tile<const R: usize>(p: &Tile<'_>, r0: usize, nv: usize, tail: usize) {
        // SAFETY: forwarded from the caller.
        unsafe {
            match (nv, tail == 8) {
                (2, true) => tile::<R, 2, false>(p, r0),
                (2, false) => tile::<R, 2, true>(p, r0),
                (_, true) => tile::<R, 1, false>(p, r0),
                (_, false) => tile::<R, 1, true>(p, r0),
            }
        }
    }

    /// The operands of one column tile (see [`gemm`]).
    struct Tile<'a> {
        k: usize,
        a: *const f32,
        sa: (usize, usize),
        b: *const f32,
        ldb: usize,
        init: Init<'a>,
        c: *mut f32,
        ldc: usize,
        c0: usize,
        mask: __m256i,
    }

    /// One `R × 8V` tile at row `r0`; with `M` the last vector of each row is masked.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn tile<const R: usize, const V: usize, const M: bool>(p: &Tile<'_>, r0: usize) {
        let Tile {
            k,
            a,
            sa,
            b,
            ldb,
            init,
            c,
            ldc,
            c0,
            mask,
        } = *p;
        // SAFETY: addresses inside the tile, see `gemm`. Masked lanes are neither read nor
        // written (maskload/maskstore do not touch them, so they may lie past the slices).
        unsafe {
            let load = |q: *const f32, v: usize| {
                if M && v + 1 == V {
                    _mm256_maskload_ps(q.add(8 * v), mask)
                } else {
                    _mm256_loadu_ps(q.add(8 * v))
                }
            };
            let mut acc = [[_mm256_setzero_ps(); V]; R];
            match init {
                Init::Zero => {}
                Init::Row(row) => {
                    let q = row.as_ptr().add(c0);
                    for v in 0..V {
                        let x = load(q, v);
                        for ar in acc.iter_mut() {
                            ar[v] = x;
                        }
                    }
                }
                Init::Accumulate => {
                    for (r, ar) in acc.iter_mut().enumerate() {
                        let q = c.add((r0 + r) * ldc + c0);
                        for (v, x) in ar.iter_mut().enumerate() {
                            *x = load(q, v);
                        }
                    }
                }
            }
            let arow = a.add(r0 * sa.0);
            for kk in 0..k {
                let bp = b.add(kk * ldb + c0);
                let mut bv = [_mm256_setzero_ps(); V];
                for (v, x) in bv.iter_mut().enumerate() {
                    *x = load(bp, v);
                }
                let ak = arow.add(kk * sa.1);
                for (r, ar) in acc.iter_mut().enumerate() {
                    let av = _mm256_broadcast_ss(&*ak.add(r * sa.0));
                    for v in 0..V {
                        ar[v] = _mm256_fmadd_ps(av, bv[v], ar[v]);
                    }
                }
            }
            for (r, ar) in acc.iter().enumerate() {
                let q = c.add((r0 + r) * ldc + c0);
                for (v, x) in ar.iter().enumerate() {
                    if M && v + 1 == V {
                        _mm256_maskstore_ps(q.add(8 * v), mask, *x);
                    } else {
                        _mm256_storeu_ps(q.add(8 * v), *x);
                    }
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::Init;
    use std::arch::x86_64::*;

    /// Output rows per register tile.
    const MR: usize = 6;
    /// 16-lane vectors per register tile (64 columns): 6 × 4 accumulators + 4 weight vectors
    /// fit the 32 zmm registers.
    const NV: usize = 4;

    /// See [`super::rows_gemm`]; bounds are the caller's.
    #[target_feature(enable = "avx512f")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn rows_gemm(
        rows: usize,
        k: usize,
        cols: usize,
        a: &[f32],
        lda: usize,
        b: &[f32],
        init: Init<'_>,
        c: &mut [f32],
        ldc: usize,
    ) {
        let (a, b, c) = (a.as_ptr(), b.as_ptr(), c.as_mut_ptr());
        // Column tiles outermost: a 64-column slice of B (16 KB at k = 64) stays in L1 while
        // all row blocks stream past it.
        let mut c0 = 0;
        while c0 < cols {
            let w = (cols - c0).min(16 * NV);
            let nv = w.div_ceil(16);
            let tail = w - 16 * (nv - 1);
            let mask: __mmask16 = if tail == 16 {
                0xFFFF
            } else {
                (1u16 << tail) - 1
            };
            let mut r0 = 0;
            // SAFETY (all calls below): the tiles stay inside rows × cols (c0 + w ≤ cols,
            // r0 + MR ≤ rows or a single remaining row), as the caller checked for the slices.
            unsafe {
                while r0 + MR <= rows {
                    match nv {
                        4 => tile::<MR, 4>(k, a, lda, b, cols, init, c, ldc, r0, c0, mask),
                        3 => tile::<MR, 3>(k, a, lda, b, cols, init, c, ldc, r0, c0, mask),
                        2 => tile::<MR, 2>(k, a, lda, b, cols, init, c, ldc, r0, c0, mask),
                        _ => tile::<MR, 1>(k, a, lda, b, cols, init, c, ldc, r0, c0, mask),
                    }
                    r0 += MR;
                }
                while r0 < rows {
                    match nv {
                        4 => tile::<1, 4>(k, a, lda, b, cols, init, c, ldc, r0, c0, mask),
                        3 => tile::<1, 3>(k, a, lda, b, cols, init, c, ldc, r0, c0, mask),
                        2 => tile::<1, 2>(k, a, lda, b, cols, init, c, ldc, r0, c0, mask),
                        _ => tile::<1, 1>(k, a, lda, b, cols, init, c, ldc, r0, c0, mask),
                    }
                    r0 += 1;
                }
            }
            c0 += w;
        }
    }

    /// One `R × 16V` tile at (r0, c0); the last vector of each row uses `mask`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn tile<const R: usize, const V: usize>(
        k: usize,
        a: *const f32,
        lda: usize,
        b: *const f32,
        ldb: usize,
        init: Init<'_>,
        c: *mut f32,
        ldc: usize,
        r0: usize,
        c0: usize,
        mask: __mmask16,
    ) {
        // SAFETY: addresses inside the tile, see `rows_gemm`.
        unsafe {
            let load = |p: *const f32, v: usize| {
                if v + 1 == V {
                    _mm512_maskz_loadu_ps(mask, p.add(16 * v))
                } else {
                    _mm512_loadu_ps(p.add(16 * v))
                }
            };
            let mut acc = [[_mm512_setzero_ps(); V]; R];
            match init {
                Init::Zero => {}
                Init::Row(row) => {
                    let p = row.as_ptr().add(c0);
                    for v in 0..V {
                        let x = load(p, v);
                        for ar in acc.iter_mut() {
                            ar[v] = x;
                        }
                    }
                }
                Init::Accumulate => {
                    for (r, ar) in acc.iter_mut().enumerate() {
                        let p = c.add((r0 + r) * ldc + c0);
                        for (v, x) in ar.iter_mut().enumerate() {
                            *x = load(p, v);
                        }
                    }
                }
            }
            let arow = a.add(r0 * lda);
            for kk in 0..k {
                let bp = b.add(kk * ldb + c0);
                let mut bv = [_mm512_setzero_ps(); V];
                for (v, x) in bv.iter_mut().enumerate() {
                    *x = load(bp, v);
                }
                for (r, ar) in acc.iter_mut().enumerate() {
                    let av = _mm512_set1_ps(*arow.add(r * lda + kk));
                    for v in 0..V {
                        ar[v] = _mm512_fmadd_ps(av, bv[v], ar[v]);
                    }
                }
            }
            for (r, ar) in acc.iter().enumerate() {
                let p = c.add((r0 + r) * ldc + c0);
                for (v, x) in ar.iter().enumerate() {
                    if v + 1 == V {
                        _mm512_mask_storeu_ps(p.add(16 * v), mask, *x);
                    } else {
                        _mm512_storeu_ps(p.add(16 * v), *x);
                    }
                }
            }
        }
    }
}

/// Reusable buffers of the inference forward pass (one per thread).
#[derive(Debug, Clone, Default)]
pub struct GruWorkspace {
    gi: Vec<f32>,
    gh: Vec<f32>,
    h: Vec<f32>,
    bias: Vec<f32>,
    /// `W_hh` transposed, `[H, 3H]` (see [`Gru::pack_weights`]).
    whh_t: Vec<f32>,
    /// `W_ih` transposed, `[in, 3H]`.
    wih_t: Vec<f32>,
}

impl GruWorkspace {
    /// An empty workspace; it grows on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// A workspace already sized for `batch × steps` at hidden size `hidden` and `input` features.
    pub fn with_capacity(batch: usize, steps: usize, hidden: usize, input: usize) -> Self {
        let mut ws = Self::default();
        ws.ensure(batch, steps, hidden, input);
        ws
    }

    fn ensure(&mut self, batch: usize, steps: usize, hidden: usize, input: usize) {
        let _ = steps;
        grow(&mut self.gi, batch * 3 * hidden);
        grow(&mut self.gh, batch * 3 * hidden);
        grow(&mut self.h, batch * hidden);
        self.bias.resize(3 * hidden, 0.0);
        self.whh_t.resize(3 * hidden * hidden, 0.0);
        self.wih_t.resize(3 * hidden * input, 0.0);
    }
}

fn grow(v: &mut Vec<f32>, n: usize) {
    if v.len() < n {
        v.resize(n, 0.0);
    }
}

/// What the training forward pass records for the backward pass, plus the backward's buffers.
#[derive(Debug, Clone, Default)]
pub struct GruTape {
    batch: usize,
    steps: usize,
    hidden: usize,
    gi: Vec<f32>,
    gh: Vec<f32>,
    bias: Vec<f32>,
    /// `W_hh` and `W_ih` transposed (see [`Gru::pack_weights`]).
    whh_t: Vec<f32>,
    wih_t: Vec<f32>,
    /// Hidden states `[T+1, B, H]`, slot 0 the zero initial state.
    hs: Vec<f32>,
    r: Vec<f32>,
    z: Vec<f32>,
    n: Vec<f32>,
    ghn: Vec<f32>,
    dgi: Vec<f32>,
    dgh: Vec<f32>,
    dh: Vec<f32>,
    dh2: Vec<f32>,
}

impl GruTape {
    /// An empty tape; it grows on first use.
    pub fn new() -> Self {
        Self::default()
    }

    fn ensure(&mut self, batch: usize, steps: usize, hidden: usize, input: usize) {
        let bth = batch * steps * hidden;
        grow(&mut self.gi, 3 * batch * hidden);
        self.whh_t.resize(3 * hidden * hidden, 0.0);
        self.wih_t.resize(3 * hidden * input, 0.0);
        grow(&mut self.gh, 3 * batch * hidden);
        self.bias.resize(3 * hidden, 0.0);
        grow(&mut self.hs, bth + batch * hidden);
        for v in [&mut self.r, &mut self.z, &mut self.n, &mut self.ghn] {
            grow(v, bth);
        }
        grow(&mut self.dgi, 3 * bth);
        grow(&mut self.dgh, 3 * bth);
        grow(&mut self.dh, batch * hidden);
        grow(&mut self.dh2, batch * hidden);
    }
}

#[cfg(test)]
mod tests {
    use super::{Gru, GruTape, GruWorkspace, Init, fast_gemm_available, rows_gemm};

    thread_local! {
        /// Forces the portable path on this thread, so that one test process can compare both.
        pub(super) static FORCE_PORTABLE: std::cell::Cell<bool> =
            const { std::cell::Cell::new(false) };
    }

    /// Runs `f` on the portable path (this thread only).
    fn portable<T>(f: impl FnOnce() -> T) -> T {
        FORCE_PORTABLE.set(true);
        let out = f();
        FORCE_PORTABLE.set(false);
        out
    }

    fn val(s: usize) -> f32 {
        ((s as f32) * 0.618_034).sin()
    }

    /// The AVX2 kernel computes each element as one `f32::mul_add` chain over k in increasing
    /// order from its initial value — bit for bit, for row-major and transposed A, ragged
    /// shapes (masked columns, remainder rows) and all three ways of starting the sum — and
    /// gives the same bits on a second call. The AVX-512 kernel computes the same chains.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_kernel_is_one_fma_chain_per_element() {
        if !super::avx2_fma_detected() {
            return;
        }
        let mut checked = 0;
        for rows in [1, 2, 3, 4, 5, 6, 7, 8, 10, 11, 12, 13] {
            for cols in [1, 5, 7, 8, 9, 16, 17, 64, 65, 192] {
                for k in [0, 1, 5, 16, 67] {
                    for transposed in [false, true] {
                        // A(r, kk) at r·sa.0 + kk·sa.1.
                        let sa = if transposed {
                            (1, rows + 2)
                        } else {
                            (k + 3, 1)
                        };
                        let a: Vec<f32> = (0..(rows + 3) * (k + 3)).map(val).collect();
                        let b: Vec<f32> = (0..k * cols).map(|s| val(s + 7)).collect();
                        let row: Vec<f32> = (0..cols).map(|s| val(s + 11)).collect();
                        let ldc = cols + 2;
                        let c0: Vec<f32> = (0..rows * ldc).map(|s| val(s + 13)).collect();
                        for mode in 0..3 {
                            let init = match mode {
                                0 => Init::Zero,
                                1 => Init::Row(&row),
                                _ => Init::Accumulate,
                            };
                            let run = || {
                                let mut c = c0.clone();
                                // SAFETY: AVX2 + FMA detected; A, B, C and the row are sized
                                // for these strides above.
                                unsafe {
                                    super::avx2::gemm(
                                        rows,
                                        k,
                                        cols,
                                        a.as_ptr(),
                                        sa,
                                        b.as_ptr(),
                                        init,
                                        c.as_mut_ptr(),
                                        ldc,
                                    )
                                };
                                c
                            };
                            let (c, again) = (run(), run());
                            for r in 0..rows {
                                for j in 0..ldc {
                                    let got = c[r * ldc + j];
                                    assert_eq!(got.to_bits(), again[r * ldc + j].to_bits());
                                    if j >= cols {
                                        assert_eq!(got, c0[r * ldc + j], "wrote outside the row");
                                        continue;
                                    }
                                    let mut want = match mode {
                                        0 => 0.0f32,
                                        1 => row[j],
                                        _ => c0[r * ldc + j],
                                    };
                                    for kk in 0..k {
                                        want =
                                            a[r * sa.0 + kk * sa.1].mul_add(b[kk * cols + j], want);
                                    }
                                    assert_eq!(
                                        got.to_bits(),
                                        want.to_bits(),
                                        "rows {rows} cols {cols} k {k} T {transposed} mode {mode}"
                                    );
                                    checked += 1;
                                }
                            }
                        }
                    }
                }
            }
        }
        assert!(checked > 0);
    }

    /// The register-tiled path (AVX-512 or AVX2 here) against the portable path on whole GRU
    /// passes: forward outputs, hidden states and every parameter gradient agree to float
    /// rounding (FMA rounds once where `matrixmultiply` may round twice, and the sums run in
    /// other orders), and the fast path is deterministic (two runs, same bits).
    #[test]
    fn fast_path_matches_portable_path() {
        if !fast_gemm_available() {
            return;
        }
        for (f, h, b, t) in [(5, 64, 37, 50), (3, 16, 5, 9), (5, 24, 13, 20)] {
            let model = Gru::init(f, h, 7).unwrap();
            let x: Vec<f32> = (0..b * t * f).map(|s| val(s) * 1.5).collect();
            let dy: Vec<f32> = (0..b * t).map(|s| val(s + 3) * 0.01).collect();
            let pass = || {
                let mut y = vec![0.0; b * t];
                let mut hid = vec![0.0; b * t * h];
                model
                    .forward_with_hidden(&x, b, t, &mut y, &mut hid, &mut GruWorkspace::new())
                    .unwrap();
                let mut yt = vec![0.0; b * t];
                let mut tape = GruTape::new();
                model.forward_train(&x, b, t, &mut yt, &mut tape).unwrap();
                assert_eq!(y, yt, "training forward differs from inference forward");
                let mut grads = Gru::zeros(f, h).unwrap();
                model.backward(&x, &dy, &mut tape, &mut grads).unwrap();
                (y, hid, grads)
            };
            let (y, hid, grads) = pass();
            let (y2, hid2, grads2) = pass();
            assert!(
                y == y2 && hid == hid2 && grads == grads2,
                "fast path not deterministic"
            );
            let (py, phid, pgrads) = portable(pass);
            let close = |what: &str, got: &[f32], want: &[f32], tol: f32| {
                let scale = want.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-3);
                for (i, (g, w)) in got.iter().zip(want).enumerate() {
                    assert!(
                        (g - w).abs() <= tol * scale,
                        "{what}[{i}] (H {h}): fast {g} vs portable {w}"
                    );
                }
            };
            close("y", &y, &py, 1e-5);
            close("hidden", &hid, &phid, 1e-5);
            for (name, (g, w)) in super::TENSOR_NAMES
                .iter()
                .zip(grads.tensors().into_iter().zip(pgrads.tensors()))
            {
                close(name, g, w, 1e-4);
            }
        }
    }

    /// `rows_gemm` against an f64 reference on shapes that exercise every tile path: row counts
    /// around the 6-row tile, column counts that are not multiples of 16 or 64 (masked vectors),
    /// k = 0, and all three ways of starting the sum.
    #[test]
    fn rows_gemm_matches_f64_reference() {
        let val = |s: usize| ((s as f32) * 0.618_034).sin();
        let mut checked = 0;
        for rows in [1, 5, 6, 7, 13] {
            for cols in [1, 15, 16, 17, 48, 63, 64, 65, 96, 130] {
                for k in [0, 1, 5, 16, 67] {
                    let lda = k + 3;
                    let ldc = cols + 2;
                    let a: Vec<f32> = (0..rows * lda).map(val).collect();
                    let b: Vec<f32> = (0..k * cols).map(|s| val(s + 7)).collect();
                    let row: Vec<f32> = (0..cols).map(|s| val(s + 11)).collect();
                    let c0: Vec<f32> = (0..rows * ldc).map(|s| val(s + 13)).collect();
                    for mode in 0..3 {
                        let init = match mode {
                            0 => Init::Zero,
                            1 => Init::Row(&row),
                            _ => Init::Accumulate,
                        };
                        let mut c = c0.clone();
                        if !rows_gemm(rows, k, cols, &a, lda, &b, init, &mut c, ldc) {
                            return; // no AVX-512 here: the sgemm path is used instead
                        }
                        for r in 0..rows {
                            for j in 0..ldc {
                                let got = c[r * ldc + j];
                                if j >= cols {
                                    assert_eq!(got, c0[r * ldc + j], "wrote outside the row");
                                    continue;
                                }
                                let mut want = match mode {
                                    0 => 0.0,
                                    1 => f64::from(row[j]),
                                    _ => f64::from(c0[r * ldc + j]),
                                };
                                for kk in 0..k {
                                    want +=
                                        f64::from(a[r * lda + kk]) * f64::from(b[kk * cols + j]);
                                }
                                let tol = 1e-5 * (1.0 + k as f64);
                                assert!(
                                    (f64::from(got) - want).abs() < tol,
                                    "rows {rows} cols {cols} k {k} mode {mode}: {got} vs {want}"
                                );
                                checked += 1;
                            }
                        }
                    }
                }
            }
        }
        assert!(checked > 0);
    }
}
