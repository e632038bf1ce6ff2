"""Trains one surrogate (GRU + Linear read-out) with PyTorch the way the paper's authors would:
torch.nn.GRU, Adam, mini-batches, and DILATE written in the style of its reference
implementation (Le Guen & Thome 2019, as described in /work/shared/dilate.md section 3.1):

* numba-compiled per-sample loops in float64, called from torch.autograd.Function objects that
  store R, Q and E as float32 tensors and loop over the batch in Python;
* two separate recursions: soft-DTW (R, 1e8 borders) for the shape term and the
  "differentiable DP" recursion (V/Q, 1e10 borders) for the expected path and its Hessian-vector
  product;
* cost D[i, j] = (target_i - output_j)^2 through a matrix product, clamped at 0;
* the reference's batch-size factor in the gradient (both backwards return B x the gradient of
  the batch mean; Adam is almost insensitive to it).

usage: train_torch.py DATA_NPY TARGET OUT [--hidden 64] [--epochs 500] [--patience 30]
                      [--batch 32] [--lr 1e-3] [--loss dilate|mse] [--alpha 0.5] [--gamma 0.01]
                      [--threads 2] [--seed 1]

DATA_NPY comes from `cargo run --release -p ftfof-cli --example export_training_set DATA OUT`
(same arrays and train/validation split as `ftfof train`). Writes OUT/TARGET.safetensors +
.json (our model format, so both trainers' models are scored by the same code) and
OUT/TARGET.loss.csv with the wall time of each epoch.
"""

import argparse
import json
import os
import time

import numpy as np
import safetensors.torch as st
import torch
from numba import njit

# ---------------------------------------------------------------------------------------------
# DILATE, reference style
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def softdtw_forward(D, gamma):
    """Soft-DTW table R [(N+2) x (N+2)] with 1e8 borders; the value is R[N, N]."""
    n, m = D.shape
    R = np.full((n + 2, m + 2), 1e8)
    R[0, 0] = 0.0
    for j in range(1, m + 1):
        for i in range(1, n + 1):
            r0 = -R[i - 1, j - 1] / gamma
            r1 = -R[i - 1, j] / gamma
            r2 = -R[i, j - 1] / gamma
            rmax = max(max(r0, r1), r2)
            s = np.exp(r0 - rmax) + np.exp(r1 - rmax) + np.exp(r2 - rmax)
            R[i, j] = D[i - 1, j - 1] - gamma * (np.log(s) + rmax)
    return R


@njit(cache=True)
def softdtw_backward(D_, R, gamma):
    """Expected alignment E = d sdtw / dD (Cuturi & Blondel)."""
    n, m = D_.shape
    D = np.zeros((n + 2, m + 2))
    E = np.zeros((n + 2, m + 2))
    D[1 : n + 1, 1 : m + 1] = D_
    E[-1, -1] = 1.0
    R[:, -1] = -1e8
    R[-1, :] = -1e8
    R[-1, -1] = R[-2, -2]
    for j in range(m, 0, -1):
        for i in range(n, 0, -1):
            a = np.exp((R[i + 1, j] - R[i, j] - D[i + 1, j]) / gamma)
            b = np.exp((R[i, j + 1] - R[i, j] - D[i, j + 1]) / gamma)
            c = np.exp((R[i + 1, j + 1] - R[i, j] - D[i + 1, j + 1]) / gamma)
            E[i, j] = E[i + 1, j] * a + E[i, j + 1] * b + E[i + 1, j + 1] * c
    return E[1 : n + 1, 1 : m + 1]


@njit(cache=True)
def softmin3(a, gamma):
    """Soft minimum of three values and its weights (max-shifted log-sum-exp)."""
    u = -a / gamma
    mx = np.max(u)
    e = np.exp(u - mx)
    z = np.sum(e)
    return -(gamma * np.log(z) + gamma * mx), e / z


@njit(cache=True)
def path_forward(D, gamma):
    """Differentiable-DP recursion: soft-min weights Q and the expected path E."""
    n, m = D.shape
    V = np.zeros((n + 1, m + 1))
    V[:, 0] = 1e10
    V[0, :] = 1e10
    V[0, 0] = 0.0
    Q = np.zeros((n + 2, m + 2, 3))
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            v, q = softmin3(np.array([V[i, j - 1], V[i - 1, j - 1], V[i - 1, j]]), gamma)
            Q[i, j] = q
            V[i, j] = D[i - 1, j - 1] + v
    E = np.zeros((n + 2, m + 2))
    E[n + 1, m + 1] = 1.0
    Q[n + 1, m + 1] = 1.0
    for i in range(n, 0, -1):
        for j in range(m, 0, -1):
            E[i, j] = Q[i, j + 1, 0] * E[i, j + 1] + Q[i + 1, j + 1, 1] * E[i + 1, j + 1] + Q[i + 1, j, 2] * E[i + 1, j]
    return Q, E


@njit(cache=True)
def path_hessian_product(Z, Q, E, gamma):
    """Hessian-vector product d<E(D), Z>/dD: a tangent pass, then a reverse pass."""
    n, m = Z.shape
    Vd = np.zeros((n + 1, m + 1))
    Qd = np.zeros((n + 2, m + 2, 3))
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            Vd[i, j] = Z[i - 1, j - 1] + Q[i, j, 0] * Vd[i, j - 1] + Q[i, j, 1] * Vd[i - 1, j - 1] + Q[i, j, 2] * Vd[i - 1, j]
            v = np.array([Vd[i, j - 1], Vd[i - 1, j - 1], Vd[i - 1, j]])
            p = Q[i, j]
            Qd[i, j] = -(p * v - p * np.sum(p * v)) / gamma
    Ed = np.zeros((n + 2, m + 2))
    for j in range(m, 0, -1):
        for i in range(n, 0, -1):
            Ed[i, j] = (
                Qd[i, j + 1, 0] * E[i, j + 1]
                + Q[i, j + 1, 0] * Ed[i, j + 1]
                + Qd[i + 1, j + 1, 1] * E[i + 1, j + 1]
                + Q[i + 1, j + 1, 1] * Ed[i + 1, j + 1]
                + Qd[i + 1, j, 2] * E[i + 1, j]
                + Q[i + 1, j, 2] * Ed[i + 1, j]
            )
    return Ed[1 : n + 1, 1 : m + 1]


class SoftDTW(torch.autograd.Function):
    """Batch mean of soft-DTW; the backward returns grad_output * E per sample (B x the
    gradient of the mean, as the reference does)."""

    @staticmethod
    def forward(ctx, D, gamma):
        Dn = D.detach().numpy()
        B, N, _ = Dn.shape
        R = torch.zeros((B, N + 2, N + 2))
        total = 0.0
        for k in range(B):
            Rk = torch.FloatTensor(softdtw_forward(Dn[k], gamma))
            R[k] = Rk
            total = total + Rk[-2, -2]
        ctx.save_for_backward(D, R)
        ctx.gamma = gamma
        return total / B

    @staticmethod
    def backward(ctx, grad_output):
        D, R = ctx.saved_tensors
        Dn, Rn = D.detach().numpy(), R.detach().numpy()
        E = torch.zeros(D.shape)
        for k in range(D.shape[0]):
            E[k] = torch.FloatTensor(softdtw_backward(Dn[k], Rn[k].copy(), ctx.gamma))
        return grad_output * E, None


class PathDTW(torch.autograd.Function):
    """Batch mean of the expected alignment paths; backward = Hessian-vector products."""

    @staticmethod
    def forward(ctx, D, gamma):
        Dn = D.detach().numpy()
        B, N, _ = Dn.shape
        Qs = torch.zeros((B, N + 2, N + 2, 3))
        Es = torch.zeros((B, N + 2, N + 2))
        for k in range(B):
            Q, E = path_forward(Dn[k], gamma)
            Qs[k] = torch.FloatTensor(Q)
            Es[k] = torch.FloatTensor(E)
        ctx.save_for_backward(Qs, Es)
        ctx.gamma = gamma
        return Es[:, 1 : N + 1, 1 : N + 1].mean(0)

    @staticmethod
    def backward(ctx, grad_output):
        Qs, Es = ctx.saved_tensors
        Z = grad_output.detach().numpy().astype(np.float64)
        Qn, En = Qs.detach().numpy().astype(np.float64), Es.detach().numpy().astype(np.float64)
        B = Qs.shape[0]
        H = torch.zeros((B,) + tuple(grad_output.shape))
        for k in range(B):
            H[k] = torch.FloatTensor(path_hessian_product(Z, Qn[k], En[k], ctx.gamma))
        return H, None


def pairwise_sq(x, y):
    """D[i, j] = (x_i - y_j)^2 via |x|^2 + |y|^2 - 2 x y^T, clamped at 0 (column vectors)."""
    d = (x**2).sum(1).view(-1, 1) + (y**2).sum(1).view(1, -1) - 2.0 * torch.mm(x, y.t())
    return torch.clamp(d, 0.0, float("inf"))


def dilate_loss(outputs, targets, alpha, gamma):
    """outputs, targets: [B, N]. Returns alpha * soft-DTW + (1 - alpha) * TDI (batch means)."""
    B, N = outputs.shape
    D = torch.zeros((B, N, N))
    for k in range(B):
        D[k : k + 1] = pairwise_sq(targets[k].view(-1, 1), outputs[k].view(-1, 1))
    shape = SoftDTW.apply(D, gamma)
    path = PathDTW.apply(D, gamma)
    idx = torch.arange(1, N + 1, dtype=torch.float32).view(N, 1)
    omega = pairwise_sq(idx, idx)
    temporal = torch.sum(path * omega) / (N * N)
    return alpha * shape + (1 - alpha) * temporal


# ---------------------------------------------------------------------------------------------
# The model and the training loop
# ---------------------------------------------------------------------------------------------


class Surrogate(torch.nn.Module):
    def __init__(self, n_in, hidden):
        super().__init__()
        self.gru = torch.nn.GRU(n_in, hidden, batch_first=True)
        self.head = torch.nn.Linear(hidden, 1)

    def forward(self, x):
        return self.head(self.gru(x)[0])[..., 0]


def fit_normalisation(x, y):
    """Per-feature mean/std over the training rows (population std, a near-zero std replaced by
    1), as ftfof_model::train::Normalisation::fit does."""

    def stat(v):
        v = v.astype(np.float64)
        m, s = v.mean(0), v.std(0)
        return m, np.where(s > 1e-12 * np.maximum(np.abs(m), 1.0), s, 1.0)

    im, istd = stat(x.reshape(-1, x.shape[-1]))
    om, ostd = stat(y.reshape(-1))
    return im.astype(np.float32), istd.astype(np.float32), np.float32(om), np.float32(ostd)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data")
    ap.add_argument("target", choices=["fd", "fp"])
    ap.add_argument("out")
    ap.add_argument("--hidden", type=int, default=64)
    ap.add_argument("--epochs", type=int, default=500)
    ap.add_argument("--patience", type=int, default=30)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--loss", choices=["dilate", "mse"], default="dilate")
    ap.add_argument("--alpha", type=float, default=0.5)
    ap.add_argument("--gamma", type=float, default=0.01)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)

    x = np.load(os.path.join(a.data, "x.npy"))
    y = np.load(os.path.join(a.data, f"{a.target}.npy"))
    tr, va = np.load(os.path.join(a.data, "train_idx.npy")), np.load(os.path.join(a.data, "val_idx.npy"))
    im, istd, om, ostd = fit_normalisation(x[tr], y[tr])
    xn = torch.from_numpy((x - im) / istd)
    yn = torch.from_numpy((y - om) / ostd)

    model = Surrogate(x.shape[-1], a.hidden)
    opt = torch.optim.Adam(model.parameters(), lr=a.lr)

    def loss_fn(pred, target):
        if a.loss == "mse":
            return torch.mean((pred - target) ** 2)
        return dilate_loss(pred, target, a.alpha, a.gamma)

    # Compile the numba kernels before timing (the reference pays this once per process).
    warm = torch.zeros(1, 4, requires_grad=True)
    dilate_loss(warm, torch.ones(1, 4), 0.5, 0.01).backward()
    os.makedirs(a.out, exist_ok=True)
    rows, best, best_state, since = [], float("inf"), None, 0
    for epoch in range(1, a.epochs + 1):
        t0 = time.perf_counter()
        model.train()
        perm = rng.permutation(tr)
        total = 0.0
        for s in range(0, len(perm), a.batch):
            b = perm[s : s + a.batch]
            opt.zero_grad()
            loss = loss_fn(model(xn[b]), yn[b])
            loss.backward()
            opt.step()
            total += loss.item() * len(b)
        model.eval()
        with torch.no_grad():
            val = loss_fn(model(xn[va]), yn[va]).item()
        wall = time.perf_counter() - t0
        rows.append((epoch, total / len(tr), val, wall))
        if val < best:
            best, since = val, 0
            best_state = {k: v.clone() for k, v in model.state_dict().items()}
        else:
            since += 1
            if since >= a.patience:
                break
    model.load_state_dict(best_state)

    stem = os.path.join(a.out, a.target)
    st.save_file({k: v.contiguous() for k, v in model.state_dict().items()}, stem + ".safetensors")
    meta = {
        "format": "ftfof-model/1",
        "target": "detachment" if a.target == "fd" else "prepressure",
        "input_size": int(x.shape[-1]),
        "hidden_size": a.hidden,
        "input_features": ["x", "z", "vx", "vz", "phase"],
        "n_steps": int(x.shape[1]),
        "normalisation": {
            "input_mean": im.tolist(),
            "input_std": istd.tolist(),
            "output_mean": float(om),
            "output_std": float(ostd),
        },
        "loss": {"kind": a.loss, "alpha": a.alpha, "gamma": a.gamma} if a.loss == "dilate" else {"kind": "mse"},
        "trained_by": f"bench/compare/train_torch.py (torch {torch.__version__})",
    }
    json.dump(meta, open(stem + ".json", "w"), indent=1)
    with open(stem + ".loss.csv", "w") as f:
        f.write("epoch,train_loss,val_loss,wall_time_s\n")
        for r in rows:
            f.write(",".join(str(v) for v in r) + "\n")
    walls = [r[3] for r in rows]
    print(json.dumps({"epochs": len(rows), "best_val_loss": best, "median_epoch_s": float(np.median(walls)), "total_s": float(sum(walls))}))


if __name__ == "__main__":
    main()
