"""The FTFOF problem of the MST-M3F profile, written the way a researcher following the paper
would write it: numpy for the trajectory, torch.nn.GRU for the two surrogates, one batched call
per generation (pymoo's `elementwise=False`).

It reproduces `ftfof_optimize::FtfofProblem` for the built-in profile
`crates/ftfof-profile/profiles/mst-m3f.toml`:

* decision variables: 12 unit-cube coordinates in the paper's order
  [P3x, P4x, P5x, P10x, P11x, P12x, P3z, P4z, P5z, P10z, P11z, P12z]; each decodes to
  lower + u (upper - lower) with the profile's [variables] bounds (which depend on variables
  decoded before it), exactly as `crates/ftfof-profile/src/policy.rs` does;
* trajectory: three quintic Bezier segments, P0 = P1 = P2, P13 = P14 = P15, P6..P9 from C2
  continuity (equal durations, T = 1 s), sampled at n = 100 uniform instants;
* constraints: position box and velocity limits (g <= 0), bending penalty f_s6 = 0 (h);
* objectives (priority order): f_s1 max F_d, f_s3 |max F_p - a|, f_s7 jitter of F_d,
  f_s2 mean F_d, f_s5 adhesion-segment path length.

`check_problem.py` compares this against the Rust implementation row by row.
"""

import json
import os

import numpy as np
import safetensors.torch as st
import torch

# --- profile constants (mst-m3f.toml) --------------------------------------------------------
P0 = np.array([0.0, 0.0])  # start of detachment (x, z), m
P15 = np.array([0.12, 0.0])  # landing point
P_PL = (0.160, 0.064)  # position limits after the safety factor
V_PL = (0.80, 0.77)  # velocity limits after the safety factor
L_F, H_S, L_D, H_D = 0.050, 0.010, 0.0045, 0.009  # pad length, droop, detachment length/height
T_TOTAL, N_SAMPLES = 1.0, 100
A_PREPRESSURE = 5.0  # optimal pre-pressure a, N
JITTER_M = 3.0  # threshold m of f_s7, in standard deviations
EQ_TOL = 1e-4  # pymoo's tolerance on equality constraints

# 8-point Gauss-Legendre rule (as ftfof_core::objectives::path_length, 16 panels).
GL_X, GL_W = np.polynomial.legendre.leggauss(8)


def decode(u):
    """Unit-cube rows [B, 12] -> decision variables [B, 12] in metres (paper order)."""

    def lerp(ui, lo, hi):
        # u = 1 lands exactly on the upper bound, as in policy.rs.
        return np.where(ui == 1.0, hi, lo + ui * (hi - lo))

    (u3x, u4x, u5x, u10x, u11x, u12x, u3z, u4z, u5z, u10z, u11z, u12z) = u.T
    p5x = lerp(u5x, L_D, P_PL[0])
    p5z = lerp(u5z, H_D, P_PL[1])
    p3x = lerp(u3x, P0[0], p5x)
    p3z = lerp(u3z, p5z / p5x * p3x, p5z)
    p4x = lerp(u4x, p3x, p5x)
    p4z = lerp(u4z, p5z / p5x * p4x, p5z)
    p10x = lerp(u10x, np.maximum(p5x, L_F), P_PL[0])
    p10z = lerp(u10z, np.maximum(H_S, np.sqrt(np.maximum(0.0, L_F**2 - (p10x - L_F) ** 2))), P_PL[1])
    p11x = lerp(u11x, P15[0], P_PL[0])
    p11z = lerp(u11z, P15[1], P_PL[1])
    p12x = lerp(u12x, P15[0], P_PL[0])
    p12z = lerp(u12z, P15[1], P_PL[1])
    return np.stack([p3x, p4x, p5x, p10x, p11x, p12x, p3z, p4z, p5z, p10z, p11z, p12z], axis=1)


def control_points(dv):
    """Decision variables [B, 12] -> the 16 control points [B, 16, 2] (x, z)."""
    B = dv.shape[0]
    pt = lambda i: np.stack([dv[:, i], dv[:, i + 6]], axis=1)  # noqa: E731
    p3, p4, p5, p10, p11, p12 = (pt(i) for i in range(6))
    # C2 continuity in time with equal durations (r1 = r3 = 1).
    p6 = p5 + (p5 - p4)
    p7 = 2 * p6 - p5 + (p5 - 2 * p4 + p3)
    p9 = p10 - (p11 - p10)
    p8 = 2 * p9 - p10 + (p10 - 2 * p11 + p12)
    start = np.broadcast_to(P0, (B, 2))
    land = np.broadcast_to(P15, (B, 2))
    return np.stack([start, start, start, p3, p4, p5, p6, p7, p8, p9, p10, p11, p12, land, land, land], axis=1)


BINOM5 = np.array([1, 5, 10, 10, 5, 1], dtype=float)
BINOM4 = np.array([1, 4, 6, 4, 1], dtype=float)


def bernstein(u, binom):
    """Bernstein basis of degree len(binom)-1 at parameters u [m] -> [m, deg+1]."""
    k = np.arange(len(binom))
    deg = len(binom) - 1
    return binom * u[:, None] ** k * (1 - u[:, None]) ** (deg - k)


# The sampling grid (same instants and segment assignment as BezierTrajectory::sample_into).
D = T_TOTAL / 3.0
END_TIMES = np.array([D, D + D, D + D + D])
T_GRID = np.arange(N_SAMPLES) * (END_TIMES[2] / (N_SAMPLES - 1))
T_GRID[-1] = END_TIMES[2]
SEG = np.where(T_GRID <= END_TIMES[0], 0, np.where(T_GRID <= END_TIMES[1], 1, 2))
SEG_START = np.array([0.0, END_TIMES[0], END_TIMES[1]])[SEG]
U_GRID = np.clip((T_GRID - SEG_START) / D, 0.0, 1.0)
B5 = bernstein(U_GRID, BINOM5)  # [n, 6]
B4 = bernstein(U_GRID, BINOM4)  # [n, 5]


def sample(cp):
    """Control points [B, 16, 2] -> positions and velocities [B, n, 2]."""
    seg_cp = np.stack([cp[:, 5 * k : 5 * k + 6] for k in range(3)], axis=1)  # [B, 3, 6, 2]
    q = seg_cp[:, SEG]  # [B, n, 6, 2]
    pos = np.einsum("nk,bnkd->bnd", B5, q)
    dq = 5.0 * (q[:, :, 1:] - q[:, :, :-1])  # hodograph control points
    vel = np.einsum("nk,bnkd->bnd", B4, dq) / D
    return pos, vel


def adhesion_path_length(cp):
    """f_s5: length of the adhesion segment (P10..P15), 16 panels of 8-point Gauss-Legendre."""
    panels = 16
    a = np.arange(panels) / panels
    u = (a[:, None] + (GL_X[None, :] + 1) / (2 * panels)).ravel()
    w = np.tile(GL_W, panels) / (2 * panels)
    dq = 5.0 * (cp[:, 11:16] - cp[:, 10:15])  # [B, 5, 2]
    speed = np.linalg.norm(np.einsum("mk,bkd->bmd", bernstein(u, BINOM4), dq), axis=2)
    return speed @ w


def bending(pos):
    """f_s6: sum over sample triples of max(0, turn angle - 90 deg)."""
    d0 = pos[:, 1:-1] - pos[:, :-2]
    d1 = pos[:, 2:] - pos[:, 1:-1]
    cross = np.abs(d0[..., 0] * d1[..., 1] - d0[..., 1] * d1[..., 0])
    dot = (d0 * d1).sum(-1)
    theta = np.arctan2(cross, dot)
    ok = (dot < 0) & (np.linalg.norm(d0, axis=-1) > 0) & (np.linalg.norm(d1, axis=-1) > 0)
    return np.where(ok, np.maximum(theta - np.pi / 2, 0.0), 0.0).sum(1)


def jitter(fd, m=JITTER_M):
    """f_s7: excess z-score of the second difference of F_d over the threshold m."""
    d2 = fd[:, 2:] - 2 * fd[:, 1:-1] + fd[:, :-2]
    mu = d2.mean(1, keepdims=True)
    sigma = np.sqrt(((d2 - mu) ** 2).mean(1, keepdims=True))
    scale = np.abs(d2).max(1, keepdims=True)
    flat = (sigma <= 1e-12 * np.maximum(scale, np.finfo(float).tiny)) | (sigma == 0)
    z = np.abs(d2 - mu) / np.where(flat, 1.0, sigma)
    return np.where(flat[:, 0], 0.0, np.maximum(z - m, 0.0).sum(1))


class TorchSurrogate:
    """One of our exported models (safetensors + JSON sidecar) as torch.nn.GRU + Linear."""

    def __init__(self, path):
        meta = json.load(open(os.path.splitext(path)[0] + ".json"))
        sd = st.load_file(path)
        h = meta["hidden_size"]
        self.gru = torch.nn.GRU(meta["input_size"], h, batch_first=True)
        self.head = torch.nn.Linear(h, 1)
        self.gru.load_state_dict({k[4:]: v for k, v in sd.items() if k.startswith("gru.")})
        self.head.load_state_dict({k[5:]: v for k, v in sd.items() if k.startswith("head.")})
        n = meta["normalisation"]
        self.in_mean = torch.tensor(n["input_mean"], dtype=torch.float32)
        self.in_std = torch.tensor(n["input_std"], dtype=torch.float32)
        self.out_mean, self.out_std = n["output_mean"], n["output_std"]
        self.gru.eval()

    @torch.inference_mode()
    def __call__(self, features):
        """features: float32 tensor [B, T, 5] (physical units) -> numpy float64 [B, T], N."""
        x = (features - self.in_mean) / self.in_std
        y = self.head(self.gru(x)[0])[..., 0]
        return (y * self.out_std + self.out_mean).double().numpy()


def features(pos, vel):
    """The five GRU inputs x, z, vx, vz, phase (ftfof_model::features)."""
    B, n, _ = pos.shape
    phase = np.broadcast_to(np.arange(n) / (n - 1), (B, n))
    f = np.concatenate([pos, vel, phase[..., None]], axis=2).astype(np.float32)
    return torch.from_numpy(f)


class FtfofEvaluator:
    """Batched objectives F [B, 5], inequality constraints G [B, 6], equality H [B, 1]."""

    def __init__(self, models_dir):
        self.fd = TorchSurrogate(os.path.join(models_dir, "fd.safetensors"))
        self.fp = TorchSurrogate(os.path.join(models_dir, "fp.safetensors"))

    def __call__(self, u):
        cp = control_points(decode(u))
        pos, vel = sample(cp)
        x = features(pos, vel)
        fd, fp = self.fd(x), self.fp(x)
        F = np.stack(
            [
                fd.max(1),
                np.abs(fp.max(1) - A_PREPRESSURE),
                jitter(fd),
                fd.mean(1),
                adhesion_path_length(cp),
            ],
            axis=1,
        )
        G = np.stack(
            [
                P0[0] - pos[..., 0].min(1),
                pos[..., 0].max(1) - P_PL[0],
                P0[1] - pos[..., 1].min(1),
                pos[..., 1].max(1) - P_PL[1],
                np.abs(vel[..., 0]).max(1) - V_PL[0],
                np.abs(vel[..., 1]).max(1) - V_PL[1],
            ],
            axis=1,
        )
        H = bending(pos)[:, None]
        return F, G, H
