"""Hypervolume of several final fronts under one normalisation and one reference point.

usage: hypervolume.py MODELS NAME=PARETO.csv [NAME=PARETO.csv ...]
Each CSV holds unit-cube decision vectors (our pareto.csv: columns u_P3x..u_P12z; pymoo's:
u0..u11). Every front is re-evaluated with the same code (ftfof_problem.py) so that both are
scored identically; only feasible points count (CV = sum max(0, g) + max(0, |h| - 1e-4) = 0).
Objectives are normalised by the ideal and nadir of the union of all fronts, the reference point
is 1.1 in every normalised objective, and the hypervolume is pymoo's exact indicator.
"""

import json
import sys

import numpy as np
from pymoo.indicators.hv import HV

from ftfof_problem import EQ_TOL, FtfofEvaluator

ev = FtfofEvaluator(sys.argv[1])
fronts = {}
for arg in sys.argv[2:]:
    name, path = arg.split("=", 1)
    header = open(path).readline().strip().split(",")
    cols = [i for i, h in enumerate(header) if h.startswith("u")][:12]
    X = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)[:, cols]
    F, G, H = ev(X)
    cv = np.maximum(G, 0).sum(1) + np.maximum(np.abs(H) - EQ_TOL, 0).sum(1)
    fronts[name] = (F[cv <= 0], len(X))
allF = np.vstack([f for f, _ in fronts.values()])
lo, hi = allF.min(0), allF.max(0)
span = np.where(hi > lo, hi - lo, 1.0)
ind = HV(ref_point=np.full(allF.shape[1], 1.1))
for name, (F, n) in fronts.items():
    hv = float(ind((F - lo) / span)) if len(F) else 0.0
    print(json.dumps({"front": name, "points": n, "feasible": len(F), "hypervolume": hv}))
