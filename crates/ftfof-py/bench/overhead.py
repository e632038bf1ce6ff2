"""Overhead of the binding: 200 rows through ``Problem.evaluate`` from Python against the same
batched evaluate timed in Rust (``ftfof._ftfof._rust_evaluate_seconds``: one problem, a Rust
loop, no Python in it), on two H = 64 GRU surrogates as in the paper.

    python bench/overhead.py [--reps 40] [--rows 200] [--threads 1]

The two timings are interleaved call by call so that load from other processes falls on both;
the figure is the ratio of the medians. Importable: ``measure()`` is used by the test suite.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import ftfof


def make_problem(tmp: Path, hidden: int = 64, threads: int = 1) -> ftfof.Problem:
    """Two H = `hidden` models trained for one epoch on 32 platform trials: what matters here
    is the cost of a forward pass, not the fit."""
    p = ftfof.Profile.builtin("mst-m3f")
    s = p.sample_climbable(32, seed=11)
    ftfof.write_dataset(tmp / "data", [p.trajectory(d) for d in s["decision"]], p, seed=2)
    d = ftfof.import_recordings(tmp / "data", p)
    for name, y in (("fd", d["fd"]), ("fp", d["fp"])):
        ftfof.train(d["inputs"], y, tmp / "models", name=name, loss="mse", hidden=hidden,
                    epochs=1, batch=16, curves=False)
    return ftfof.Problem(p, ftfof.Models.load(tmp / "models", p, threads=threads), threads=threads)


def measure(problem: ftfof.Problem, rows: int = 200, reps: int = 40, seed: int = 0):
    """(median seconds from Python, median seconds in Rust) for one evaluate of `rows` rows."""
    x = np.random.default_rng(seed).random((rows, problem.n_var))
    problem.evaluate(x)  # warm the workspaces
    py, rs = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        problem.evaluate(x)
        py.append(time.perf_counter() - t0)
        rs.extend(ftfof._ftfof._rust_evaluate_seconds(problem, x, 1))
    return statistics.median(py), statistics.median(rs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=40)
    ap.add_argument("--rows", type=int, default=200)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        problem = make_problem(Path(tmp), threads=a.threads)
        py, rs = measure(problem, a.rows, a.reps)
    print(
        f"Problem.evaluate, {a.rows} rows, H = 64, threads = {a.threads}: "
        f"Python {py * 1e3:.2f} ms, Rust {rs * 1e3:.2f} ms, overhead {100 * (py / rs - 1):+.1f} % "
        f"(medians of {a.reps} interleaved calls)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
