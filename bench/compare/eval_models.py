"""Validation metrics of trained model folders, all scored by the same code on the same split.

usage: eval_models.py DATA_NPY NAME=DIR [NAME=DIR ...]
For each folder and each of fd / fp present there: the de-normalised predictions of the model
(torch.nn.GRU loaded from the safetensors + JSON sidecar) on the validation rows, against the
targets: MSE (N^2, mean over steps then samples), hard DTW (squared cost, mean over samples) and
the peak error |max pred - max target| (N). Prints one JSON line per model.
"""

import json
import os
import sys

import numpy as np
import torch
from numba import njit

from ftfof_problem import TorchSurrogate


@njit(cache=True)
def dtw(p, t):
    n = len(p)
    r = np.full((n + 1, n + 1), np.inf)
    r[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, n + 1):
            d = t[i - 1] - p[j - 1]
            r[i, j] = d * d + min(r[i, j - 1], r[i - 1, j - 1], r[i - 1, j])
    return r[n, n]


data = sys.argv[1]
x = np.load(os.path.join(data, "x.npy"))
va = np.load(os.path.join(data, "val_idx.npy"))
xv = torch.from_numpy(x[va])
for arg in sys.argv[2:]:
    name, d = arg.split("=", 1)
    for target in ["fd", "fp"]:
        path = os.path.join(d, f"{target}.safetensors")
        if not os.path.exists(path):
            continue
        y = np.load(os.path.join(data, f"{target}.npy"))[va].astype(np.float64)
        p = TorchSurrogate(path)(xv)
        m = {
            "model": name, "target": target, "val_samples": len(va),
            "mse": float(((p - y) ** 2).mean()),
            "dtw": float(np.mean([dtw(p[k], y[k]) for k in range(len(va))])),
            "peak_error": float(np.abs(p.max(1) - y.max(1)).mean()),
        }
        print(json.dumps(m))
