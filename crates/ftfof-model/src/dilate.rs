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
//!
//! Speed (this is a third of a DILATE training epoch's CPU time): the matrices are stored by
//! anti-diagonal so that both recursions vectorise across cells ([`DilateWorkspace`]); the
//! soft-DTW forward and the HVP's forward tangent share one sweep, `E`, `Ė`, TDI and the gradient
//! one backward sweep; the soft-min's `exp` and `ln` are branch-free polynomials on their
//! bounded ranges, within 2 and 1 ulp of libm (tested), instead of libm calls.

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

/// Reusable buffers for one series length `N` (nine `(N+2)²` f64 matrices, 0.75 MB at N = 100,
/// 2.9 MB at N = 200, plus a few `N`-long rows).
///
/// One workspace serves one thread; give [`dilate_loss`] several to spread the batch over threads.
///
/// The padded `(N+2) × (N+2)` matrices are stored **by anti-diagonal**: cell `(i, j)` lives at
/// `off[i + j] + i`. Every cell of an anti-diagonal depends only on the two previous ones (forward)
/// or the two next ones (backward), and its three neighbours sit at the same or the previous `i`
/// of those diagonals, so each recursion becomes a sweep over contiguous, independent cells that
/// the compiler vectorises (Maghoumi's CUDA soft-DTW uses the same order for its threads).
#[derive(Debug, Clone, Default)]
pub struct DilateWorkspace {
    n: usize,
    /// `off[d] + i` is the storage index of padded cell `(i, d − i)`.
    off: Vec<usize>,
    /// Soft-DTW table `R` (borders +∞, `R[0,0] = 0`).
    r: Vec<f64>,
    /// Soft-min weights towards the left, diagonal and upper neighbour.
    pl: Vec<f64>,
    pd: Vec<f64>,
    pu: Vec<f64>,
    /// Expected alignment `E = ∂sdtw/∂Δ`.
    e: Vec<f64>,
    /// Forward tangent `V̇` of the Hessian-vector product along `Ω`.
    vdot: Vec<f64>,
    /// `Σ P·V̇` of the predecessors of each cell (kept so that the backward sweep rebuilds `Ṗ`
    /// with exactly the forward's rounding instead of storing three more matrices).
    sv: Vec<f64>,
    /// Backward tangent `Ė = ∂⟨E, Ω⟩/∂Δ`.
    edot: Vec<f64>,
    /// `Ω[i,j] = (i−j)²/N²` (0 on the padding).
    omega: Vec<f64>,
    /// The prediction reversed: along an anti-diagonal `i` rises while `j` falls.
    prev: Vec<f64>,
    /// The gradient with respect to the reversed prediction.
    grev: Vec<f64>,
    /// Per-row partial sums of `tdi = ⟨E, Ω⟩` (one accumulator per `i` keeps the sweep free of a
    /// loop-carried sum).
    tdi_row: Vec<f64>,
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
        let w = n + 2;
        let m = w * w;
        self.off.clear();
        let mut base = 0;
        for d in 0..2 * w - 1 {
            let lo = d.saturating_sub(w - 1);
            let hi = d.min(w - 1);
            self.off.push(base - lo);
            base += hi - lo + 1;
        }
        debug_assert_eq!(base, m);
        for v in [
            &mut self.r,
            &mut self.pl,
            &mut self.pd,
            &mut self.pu,
            &mut self.e,
            &mut self.vdot,
            &mut self.sv,
            &mut self.edot,
            &mut self.omega,
        ] {
            v.clear();
            v.resize(m, 0.0);
        }
        // Padding: R borders +∞ (except R[0,0] = 0); P[N+1,N+1,·] = 1 and E[N+1,N+1] = 1. Every
        // other padding value stays 0 and is never written.
        for i in 0..w {
            let (col0, row0) = (self.idx(i, 0), self.idx(0, i));
            self.r[col0] = f64::INFINITY;
            self.r[row0] = f64::INFINITY;
        }
        self.r[0] = 0.0;
        let last = self.idx(n + 1, n + 1);
        self.pl[last] = 1.0;
        self.pd[last] = 1.0;
        self.pu[last] = 1.0;
        self.e[last] = 1.0;
        let nn = (n * n) as f64;
        for i in 1..=n {
            for j in 1..=n {
                let k = self.idx(i, j);
                let (fi, fj) = (i as f64, j as f64);
                self.omega[k] = (fi - fj) * (fi - fj) / nn;
            }
        }
        for v in [&mut self.prev, &mut self.grev, &mut self.tdi_row] {
            v.clear();
            v.resize(w, 0.0);
        }
    }

    /// Storage index of padded cell `(i, j)`.
    #[inline(always)]
    fn idx(&self, i: usize, j: usize) -> usize {
        self.off[i + j] + i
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
        (i < self.n && j < self.n).then(|| self.e[self.idx(i + 1, j + 1)])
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
        for (r, p) in self.prev.iter_mut().zip(pred.iter().rev()) {
            *r = *p;
        }
        let out = match (&grad, weights.1 != 0.0) {
            (None, _) => sweeps::<false, false>(self, target, gamma, weights),
            (Some(_), false) => sweeps::<false, true>(self, target, gamma, weights),
            (Some(_), true) => sweeps::<true, true>(self, target, gamma, weights),
        };
        if let Some(g) = grad {
            for (g, r) in g.iter_mut().zip(self.grev[..n].iter().rev()) {
                *g = *r;
            }
        }
        out
    }
}

/// Runs both sweeps of one sample with the widest vector instructions the CPU has (runtime
/// detection). Every build performs the same IEEE operations in the same order (Rust never
/// contracts `a * b + c` into an FMA), so the results are bit-identical whatever the CPU.
fn sweeps<const HVP: bool, const GRAD: bool>(
    ws: &mut DilateWorkspace,
    target: &[f64],
    gamma: f64,
    weights: (f64, f64),
) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx512f")]
        fn avx512<const HVP: bool, const GRAD: bool>(
            ws: &mut DilateWorkspace,
            target: &[f64],
            gamma: f64,
            weights: (f64, f64),
        ) -> (f64, f64) {
            sweeps_kernel::<HVP, GRAD>(ws, target, gamma, weights)
        }
        #[target_feature(enable = "avx2,fma")]
        fn avx2<const HVP: bool, const GRAD: bool>(
            ws: &mut DilateWorkspace,
            target: &[f64],
            gamma: f64,
            weights: (f64, f64),
        ) -> (f64, f64) {
            sweeps_kernel::<HVP, GRAD>(ws, target, gamma, weights)
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F was detected at run time.
            return unsafe { avx512::<HVP, GRAD>(ws, target, gamma, weights) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: AVX2 and FMA were detected at run time.
            return unsafe { avx2::<HVP, GRAD>(ws, target, gamma, weights) };
        }
    }
    sweeps_kernel::<HVP, GRAD>(ws, target, gamma, weights)
}

/// Interior cells `(i, d − i)` of anti-diagonal `d`: `i ∈ lo..=hi` with `1 ≤ i, d − i ≤ n`.
#[inline(always)]
fn interior(d: usize, n: usize) -> (usize, usize) {
    (d.saturating_sub(n).max(1), n.min(d - 1))
}

/// Width of the chunks the sweeps are cut into: 8 f64 lanes, one AVX-512 vector.
const LANES: usize = 8;

/// Calls `$run($a, $b)` on `0..L` with `L = $len` rounded down to a multiple of `LANES`, then on
/// the last `LANES` cells, overlapping the first range, so that every cell of a diagonal of at
/// least `LANES` cells goes through the vectorised loop body (a scalar remainder loop was ≈ 30 %
/// of the sweep time at N = 100). Recomputing a cell from the same inputs writes the same
/// values, so the overlap changes nothing. Shorter diagonals run as one short range.
///
/// The bounds go through `black_box`: with a constant length of 8 LLVM unrolls the loop into
/// scalar code instead of vectorising it (measured 2.2× slower).
macro_rules! chunked {
    ($len:expr, |$a:ident, $b:ident| $run:expr) => {{
        let len = $len;
        if len < LANES {
            let ($a, $b) = (0, len);
            $run;
        } else {
            let body = len - len % LANES;
            let ($a, $b) = (0, body);
            $run;
            if body < len {
                let ($a, $b) = std::hint::black_box((len - LANES, len));
                $run;
            }
        }
    }};
}

/// One anti-diagonal's cells for the forward sweep: the neighbours' `R` and `V̇`, the series
/// values, `Ω`, and the outputs (every slice has the same length).
struct FwdCells<'a> {
    rl: &'a [f64],
    rd: &'a [f64],
    ru: &'a [f64],
    vl: &'a [f64],
    vd: &'a [f64],
    vu: &'a [f64],
    tg: &'a [f64],
    pr: &'a [f64],
    om: &'a [f64],
    ro: &'a mut [f64],
    pl: &'a mut [f64],
    pd: &'a mut [f64],
    pu: &'a mut [f64],
    vo: &'a mut [f64],
    sv: &'a mut [f64],
}

impl FwdCells<'_> {
    #[inline(always)]
    fn sub(&mut self, a: usize, b: usize) -> FwdCells<'_> {
        FwdCells {
            rl: &self.rl[a..b],
            rd: &self.rd[a..b],
            ru: &self.ru[a..b],
            vl: &self.vl[a..b],
            vd: &self.vd[a..b],
            vu: &self.vu[a..b],
            tg: &self.tg[a..b],
            pr: &self.pr[a..b],
            om: &self.om[a..b],
            ro: &mut self.ro[a..b],
            pl: &mut self.pl[a..b],
            pd: &mut self.pd[a..b],
            pu: &mut self.pu[a..b],
            vo: &mut self.vo[a..b],
            sv: &mut self.sv[a..b],
        }
    }
}

/// Forward cells: `R = Δ + softmin_γ(left, diag, up)`, the weights `P`, and with `HVP`
/// `V̇ = Ω + ΣP·V̇(pred)`.
#[inline(always)]
fn forward_cells<const HVP: bool>(c: FwdCells<'_>, gamma: f64, inv_g: f64) {
    let len = c.ro.len();
    let (rl, rd, ru) = (&c.rl[..len], &c.rd[..len], &c.ru[..len]);
    let (vl, vd, vu) = (&c.vl[..len], &c.vd[..len], &c.vu[..len]);
    let (tg, pr, om) = (&c.tg[..len], &c.pr[..len], &c.om[..len]);
    let (pl, pd, pu) = (&mut c.pl[..len], &mut c.pd[..len], &mut c.pu[..len]);
    let (vo, sv) = (&mut c.vo[..len], &mut c.sv[..len]);
    for q in 0..len {
        let (u0, u1, u2) = (-rl[q] * inv_g, -rd[q] * inv_g, -ru[q] * inv_g);
        let m = u0.max(u1).max(u2);
        // The maximum's weight is exactly e⁰ = 1, so only the other two need an exponential:
        // (ua, ub) are the two non-maximal arguments, in index order.
        let top0 = u0 >= u1 && u0 >= u2;
        let top2 = !top0 && u2 > u1;
        let ua = if top0 { u1 } else { u0 };
        let ub = if top2 { u1 } else { u2 };
        // A +∞ neighbour gives u = −∞ and a weight of exactly 0.
        let (ea, eb) = (exp_nonpos(ua - m), exp_nonpos(ub - m));
        let e0 = if top0 { 1.0 } else { ea };
        let e1 = if top0 {
            ea
        } else if top2 {
            eb
        } else {
            1.0
        };
        let e2 = if top2 { 1.0 } else { eb };
        let s = e0 + e1 + e2;
        let softmin = -gamma * (m + ln_1_to_3(s));
        let dlt = tg[q] - pr[q];
        c.ro[q] = dlt * dlt + softmin;
        let inv_s = 1.0 / s;
        let (p0, p1, p2) = (e0 * inv_s, e1 * inv_s, e2 * inv_s);
        pl[q] = p0;
        pd[q] = p1;
        pu[q] = p2;
        if HVP {
            let s = p0 * vl[q] + p1 * vd[q] + p2 * vu[q];
            vo[q] = om[q] + s;
            sv[q] = s;
        }
    }
}

/// One anti-diagonal's cells for the backward sweep: the successors' `P` (towards this cell),
/// `E`, `Ė` and `ΣPV̇`, this cell's `V̇`, and the outputs `E`, `Ė`.
struct BwdCells<'a> {
    pl: &'a [f64],
    pd: &'a [f64],
    pu: &'a [f64],
    el: &'a [f64],
    ed: &'a [f64],
    eu: &'a [f64],
    edl: &'a [f64],
    edd: &'a [f64],
    edu: &'a [f64],
    svl: &'a [f64],
    svd: &'a [f64],
    svu: &'a [f64],
    vk: &'a [f64],
    eo: &'a mut [f64],
    edo: &'a mut [f64],
}

impl BwdCells<'_> {
    #[inline(always)]
    fn sub(&mut self, a: usize, b: usize) -> BwdCells<'_> {
        BwdCells {
            pl: &self.pl[a..b],
            pd: &self.pd[a..b],
            pu: &self.pu[a..b],
            el: &self.el[a..b],
            ed: &self.ed[a..b],
            eu: &self.eu[a..b],
            edl: &self.edl[a..b],
            edd: &self.edd[a..b],
            edu: &self.edu[a..b],
            svl: &self.svl[a..b],
            svd: &self.svd[a..b],
            svu: &self.svu[a..b],
            vk: &self.vk[a..b],
            eo: &mut self.eo[a..b],
            edo: &mut self.edo[a..b],
        }
    }
}

/// Backward cells: `E = ΣP·E(succ)` and with `HVP` `Ė = Σ(Ṗ·E + P·Ė)(succ)`, where
/// `Ṗ = −P·(V̇ − ΣPV̇)/γ` (the `V̇` of a successor's predecessor here is this cell's).
#[inline(always)]
fn backward_cells<const HVP: bool>(c: BwdCells<'_>, inv_g: f64) {
    let len = c.eo.len();
    let (pl, pd, pu) = (&c.pl[..len], &c.pd[..len], &c.pu[..len]);
    let (el, ed, eu) = (&c.el[..len], &c.ed[..len], &c.eu[..len]);
    let (edl, edd, edu) = (&c.edl[..len], &c.edd[..len], &c.edu[..len]);
    let (svl, svd, svu) = (&c.svl[..len], &c.svd[..len], &c.svu[..len]);
    let (vk, edo) = (&c.vk[..len], &mut c.edo[..len]);
    for q in 0..len {
        let (p0, p1, p2) = (pl[q], pd[q], pu[q]);
        let (e0, e1, e2) = (el[q], ed[q], eu[q]);
        c.eo[q] = p0 * e0 + p1 * e1 + p2 * e2;
        if HVP {
            let v = vk[q];
            let (d0, d1, d2) = (
                -p0 * (v - svl[q]) * inv_g,
                -p1 * (v - svd[q]) * inv_g,
                -p2 * (v - svu[q]) * inv_g,
            );
            edo[q] = d0 * e0 + p0 * edl[q] + d1 * e1 + p1 * edd[q] + d2 * e2 + p2 * edu[q];
        }
    }
}

/// The two sweeps of `dilate.md` §3.3, fused:
///
/// * forward (anti-diagonals `2..=2N`): `R`, the soft-min weights `P`, and with `HVP` the tangent
///   `V̇ = Ω + Σ P·V̇(pred)` of the Hessian-vector product;
/// * backward (`2N..=2`): `E`, `tdi = ⟨E, Ω⟩`, with `HVP` the tangent
///   `Ė = Σ (Ṗ·E + P·Ė)(succ)` where `Ṗ = −P·(V̇ − ΣPV̇)/γ` is rebuilt from `V̇` and `sv`, and with
///   `GRAD` the gradient `Σ_i (wa·E + wt·Ė)·2(ŷ_j − y_i)` accumulated per column.
///
/// The soft-min uses [`exp_nonpos`] and [`ln_1_to_3`] instead of libm: their arguments are bounded
/// (`u − max u ≤ 0`, and the sum of three weights of which the largest is 1 lies in [1, 3]).
#[inline(always)]
fn sweeps_kernel<const HVP: bool, const GRAD: bool>(
    ws: &mut DilateWorkspace,
    target: &[f64],
    gamma: f64,
    (wa, wt): (f64, f64),
) -> (f64, f64) {
    let n = ws.n;
    let inv_g = 1.0 / gamma;
    let DilateWorkspace {
        off,
        r,
        pl,
        pd,
        pu,
        e,
        vdot,
        sv,
        edot,
        omega,
        prev,
        grev,
        tdi_row,
        ..
    } = ws;
    let off = &off[..];
    for d in 2..=2 * n {
        let (lo, hi) = interior(d, n);
        let len = hi + 1 - lo;
        let c = off[d] + lo;
        // Left (i, j−1) and up (i−1, j) are on diagonal d−1, the diagonal (i−1, j−1) on d−2:
        // all stored before `c`.
        let (left, up, diag) = (off[d - 1] + lo, off[d - 1] + lo - 1, off[d - 2] + lo - 1);
        let (rpast, rcur) = r.split_at_mut(c);
        let (vpast, vcur) = vdot.split_at_mut(c);
        let mut cells = FwdCells {
            rl: &rpast[left..][..len],
            rd: &rpast[diag..][..len],
            ru: &rpast[up..][..len],
            vl: &vpast[left..][..len],
            vd: &vpast[diag..][..len],
            vu: &vpast[up..][..len],
            tg: &target[lo - 1..][..len],
            pr: &prev[n + lo - d..][..len],
            om: &omega[c..][..len],
            ro: &mut rcur[..len],
            pl: &mut pl[c..][..len],
            pd: &mut pd[c..][..len],
            pu: &mut pu[c..][..len],
            vo: &mut vcur[..len],
            sv: &mut sv[c..][..len],
        };
        chunked!(len, |a, b| forward_cells::<HVP>(
            cells.sub(a, b),
            gamma,
            inv_g
        ));
    }
    let last = off[2 * n + 2] + n + 1;
    let sdtw = r[off[2 * n] + n];
    if HVP {
        // The final padding cell's P = 1 is a constant, so its Ṗ must vanish: with ΣPV̇ equal to
        // the V̇ of its one predecessor, −P·(V̇ − ΣPV̇)/γ is exactly 0.
        sv[last] = vdot[off[2 * n] + n];
    }
    tdi_row.fill(0.0);
    grev.fill(0.0);
    for d in (2..=2 * n).rev() {
        let (lo, hi) = interior(d, n);
        let len = hi + 1 - lo;
        let c = off[d] + lo;
        let split = c + len;
        // Successors (i, j+1) and (i+1, j) are on diagonal d+1, (i+1, j+1) on d+2: all stored
        // after this diagonal's interior.
        let (sl, su, sd) = (
            off[d + 1] + lo - split,
            off[d + 1] + lo + 1 - split,
            off[d + 2] + lo + 1 - split,
        );
        let (ecur, efut) = e.split_at_mut(split);
        let (dcur, dfut) = edot.split_at_mut(split);
        let mut cells = BwdCells {
            pl: &pl[split + sl..][..len],
            pd: &pd[split + sd..][..len],
            pu: &pu[split + su..][..len],
            el: &efut[sl..][..len],
            ed: &efut[sd..][..len],
            eu: &efut[su..][..len],
            edl: &dfut[sl..][..len],
            edd: &dfut[sd..][..len],
            edu: &dfut[su..][..len],
            svl: &sv[split + sl..][..len],
            svd: &sv[split + sd..][..len],
            svu: &sv[split + su..][..len],
            vk: &vdot[c..][..len],
            eo: &mut ecur[c..],
            edo: &mut dcur[c..],
        };
        chunked!(len, |a, b| backward_cells::<HVP>(cells.sub(a, b), inv_g));
        // The sums over cells, in a separate loop: the chunks above may visit a cell twice.
        let (eo, edo) = (&ecur[c..], &dcur[c..]);
        let (om, tr) = (&omega[c..][..len], &mut tdi_row[lo..][..len]);
        let (tg, pr) = (&target[lo - 1..][..len], &prev[n + lo - d..][..len]);
        let gr = &mut grev[n + lo - d..][..len];
        for q in 0..len {
            tr[q] += eo[q] * om[q];
            if GRAD {
                let mut gij = wa * eo[q];
                if HVP {
                    gij += wt * edo[q];
                }
                gr[q] += gij * 2.0 * (pr[q] - tg[q]);
            }
        }
    }
    let tdi = tdi_row[1..=n].iter().sum();
    (sdtw, tdi)
}

/// fdlibm's two-part ln 2: `LN2_HI` has 32 trailing zero bits, so `k·LN2_HI` is exact for the
/// |k| ≤ 1022 used here, and `LN2_HI + LN2_LO` is ln 2 to about 2⁻⁸⁵.
const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);

/// `e^x` for `x ≤ 0` (including −∞), branch-free so that the soft-min loop vectorises.
///
/// Cody–Waite reduction `x = k·ln 2 + t`, |t| ≤ ln 2 / 2, with fdlibm's two-part ln 2 (k·LN2_HI is
/// exact), `k` rounded with the 1.5·2⁵² trick, then the Taylor polynomial of degree 13 (its
/// truncation error, t¹⁴/14! < 5e-18, is far below an ulp) and `2^k` through the exponent bits.
/// Results below e^−708 (subnormal; the soft-min adds them to a sum ≥ 1) are returned as 0.
/// Worst relative error against libm over [−708, 0]: ≈ 2 ulp (tested).
#[inline(always)]
fn exp_nonpos(x: f64) -> f64 {
    const ROUND: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52
    const C: [f64; 12] = [
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let xc = x.max(-708.0);
    let big = xc * std::f64::consts::LOG2_E + ROUND;
    let k = big - ROUND;
    let ki = (big.to_bits() as i64).wrapping_sub(ROUND.to_bits() as i64);
    let t = (xc - k * LN2_HI) - k * LN2_LO;
    let mut p = C[11];
    for &c in C[..11].iter().rev() {
        p = p * t + c;
    }
    let y = 1.0 + t + t * t * p;
    let scale = f64::from_bits(((ki + 1023) as u64) << 52);
    if x < -708.0 { 0.0 } else { y * scale }
}

/// `ln s` for `s ∈ [1, 3]` (the soft-min's sum of weights), branch-free: fdlibm's `e_log.c`
/// kernel (`s = 2^k·(1+f)`, `1+f ∈ [√2/2, √2)`, `ln(1+f)` from the degree-14 minimax polynomial
/// in `f/(2+f)`) with `k ∈ {0, 1, 2}`. Worst absolute error against libm over [1, 3]: ≈ 1 ulp
/// (tested).
#[inline(always)]
fn ln_1_to_3(s: f64) -> f64 {
    // fdlibm's Lg1..Lg7, by their bit patterns.
    const LG: [f64; 7] = [
        f64::from_bits(0x3FE5_5555_5555_5593),
        f64::from_bits(0x3FD9_9999_9997_FA04),
        f64::from_bits(0x3FD2_4924_9422_9359),
        f64::from_bits(0x3FCC_71C5_1D8E_78AF),
        f64::from_bits(0x3FC7_4664_96CB_03DE),
        f64::from_bits(0x3FC3_9A09_D078_C69F),
        f64::from_bits(0x3FC2_F112_DF3E_5244),
    ];
    // k = 0, 1 or 2 so that s / 2^k ∈ [√2/2, √2] (where the polynomial is minimax).
    let (k, m) = if s > 2.0 * std::f64::consts::SQRT_2 {
        (2.0, s * 0.25)
    } else if s > std::f64::consts::SQRT_2 {
        (1.0, s * 0.5)
    } else {
        (0.0, s)
    };
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let r = f / (2.0 + f);
    let z = r * r;
    let w = z * z;
    let t1 = w * (LG[1] + w * (LG[3] + w * LG[5]));
    let t2 = z * (LG[0] + w * (LG[2] + w * (LG[4] + w * LG[6])));
    let q = t2 + t1;
    k * LN2_HI - ((hfsq - (r * (hfsq + q) + k * LN2_LO)) - f)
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

#[cfg(test)]
mod tests {
    use super::{exp_nonpos, ln_1_to_3};

    fn ulps(got: f64, want: f64) -> f64 {
        ((got - want) / (want.abs() * f64::EPSILON)).abs()
    }

    #[test]
    fn exp_nonpos_is_within_two_ulp_of_libm() {
        let mut worst = 0.0f64;
        let mut x = -708.0;
        while x <= 0.0 {
            worst = worst.max(ulps(exp_nonpos(x), x.exp()));
            x += 0.000_713;
        }
        // Near 0, where most soft-min weights are.
        for k in 0..200_000 {
            let x = -(k as f64) * 1.7e-5;
            worst = worst.max(ulps(exp_nonpos(x), x.exp()));
        }
        assert!(worst <= 2.0, "worst error {worst} ulp");
        assert_eq!(exp_nonpos(0.0), 1.0);
        assert_eq!(exp_nonpos(-0.0), 1.0);
        assert_eq!(exp_nonpos(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp_nonpos(-708.5), 0.0);
    }

    #[test]
    fn ln_1_to_3_is_within_one_ulp_of_libm() {
        let mut worst = 0.0f64;
        for k in 1..=2_000_000u32 {
            let s = 1.0 + f64::from(k) * 1e-6;
            worst = worst.max(ulps(ln_1_to_3(s), s.ln()));
        }
        assert!(worst <= 1.0, "worst error {worst} ulp");
        assert_eq!(ln_1_to_3(1.0), 0.0);
        assert_eq!(ln_1_to_3(2.0), std::f64::consts::LN_2);
    }
}
