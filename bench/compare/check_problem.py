"""Checks that ftfof_problem.py is the same problem as the Rust FtfofProblem.

usage: check_problem.py write X.csv            (seeded random unit-cube rows plus two corners)
       check_problem.py compare MODELS X.csv RUST.csv
RUST.csv comes from `cargo run --release -p ftfof-optimize --example evaluate_rows MODELS X.csv RUST.csv`.
Prints the largest absolute and relative difference per column (relative to max(|rust|, 1));
exits 1 when any objective or constraint differs by more than 1e-3. The geometry agrees to
rounding (1e-11); the force objectives differ by float32 rounding of the two GRU
implementations (1e-6), which f_s7 amplifies through second differences (up to ~1e-4).
"""

import sys

import numpy as np

if sys.argv[1] == "write":
    rng = np.random.default_rng(7)
    # The all-ones corner is left out: its swing segment collapses to one point, so the turn
    # angles of the bending penalty are rounding noise in any implementation.
    x = np.vstack([rng.random((500, 12)), np.zeros((1, 12)), np.full((1, 12), 0.999)])
    np.savetxt(sys.argv[2], x, delimiter=",", fmt="%.17g")
    sys.exit(0)

from ftfof_problem import FtfofEvaluator  # noqa: E402  (torch import only when comparing)

models, xs, rust = sys.argv[2:5]
x = np.loadtxt(xs, delimiter=",", ndmin=2)
names = open(rust).readline().strip().split(",")
r = np.loadtxt(rust, delimiter=",", skiprows=1, ndmin=2)
F, G, H = FtfofEvaluator(models)(x)
p = np.hstack([F, G, H])
worst = 0.0
for j, name in enumerate(names):
    a = np.abs(p[:, j] - r[:, j])
    rel = a / np.maximum(np.abs(r[:, j]), 1.0)
    worst = max(worst, rel.max())
    print(f"{name:28s} max |py - rust| = {a.max():.3e}   max rel = {rel.max():.3e}")
print(f"{len(x)} rows; worst relative difference {worst:.3e}")
sys.exit(0 if worst < 1e-3 else 1)
