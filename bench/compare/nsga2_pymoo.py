"""The paper's optimisation done with pymoo: NSGA-II (SBX eta 15 p 0.9, PM eta 20, duplicate
elimination) over the FTFOF problem of ftfof_problem.py, the two surrogates being torch.nn.GRU
loaded from our exported weights.

usage: nsga2_pymoo.py MODELS OUT_DIR [--pop 200] [--gen 2000] [--seed 1] [--threads 2]

Writes OUT_DIR/pareto.csv (unit-cube X then F of the final front, pymoo's res.X/res.F) and
OUT_DIR/timing.json (wall time, time inside the problem's _evaluate, pymoo's own overhead).
"""

import argparse
import json
import os
import time

import numpy as np
import torch
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.optimize import minimize

from ftfof_problem import FtfofEvaluator


class FtfofPymoo(Problem):
    """12 unit-cube variables, 5 objectives, 6 inequality and 1 equality constraint."""

    def __init__(self, models):
        super().__init__(n_var=12, n_obj=5, n_ieq_constr=6, n_eq_constr=1, xl=0.0, xu=1.0)
        self.evaluator = FtfofEvaluator(models)
        self.eval_s = 0.0
        self.rows = 0

    def _evaluate(self, x, out, *args, **kwargs):
        t0 = time.perf_counter()
        F, G, H = self.evaluator(x)
        out["F"], out["G"], out["H"] = F, G, H
        self.eval_s += time.perf_counter() - t0
        self.rows += len(x)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("models")
    ap.add_argument("out")
    ap.add_argument("--pop", type=int, default=200)
    ap.add_argument("--gen", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    os.makedirs(a.out, exist_ok=True)
    problem = FtfofPymoo(a.models)
    algorithm = NSGA2(
        pop_size=a.pop,
        crossover=SBX(eta=15, prob=0.9),
        mutation=PM(eta=20),
        eliminate_duplicates=True,
    )
    t0 = time.perf_counter()
    res = minimize(problem, algorithm, ("n_gen", a.gen), seed=a.seed, verbose=False)
    wall = time.perf_counter() - t0
    X = np.atleast_2d(res.X) if res.X is not None else np.zeros((0, 12))
    F = np.atleast_2d(res.F) if res.F is not None else np.zeros((0, 5))
    np.savetxt(
        os.path.join(a.out, "pareto.csv"),
        np.hstack([X, F]),
        delimiter=",",
        header=",".join([f"u{i}" for i in range(12)] + ["f_s1", "f_s3", "f_s7", "f_s2", "f_s5"]),
        comments="",
    )
    timing = {
        "wall_s": wall,
        "eval_s": problem.eval_s,
        "optimizer_s": wall - problem.eval_s,
        "rows_evaluated": problem.rows,
        "generations": a.gen,
        "population": a.pop,
        "front_size": len(F),
        "torch_threads": torch.get_num_threads(),
    }
    json.dump(timing, open(os.path.join(a.out, "timing.json"), "w"), indent=1)
    print(json.dumps(timing))


if __name__ == "__main__":
    main()
