"""The FTFOF problem as a pymoo problem (needs the optional ``pymoo`` extra).

>>> import ftfof, ftfof.pymoo
>>> from pymoo.algorithms.moo.nsga2 import NSGA2
>>> from pymoo.optimize import minimize
>>> problem = ftfof.pymoo.FtfofProblem(ftfof.Problem(profile, models))  # doctest: +SKIP
>>> res = minimize(problem, NSGA2(pop_size=40), ("n_gen", 40), seed=1)  # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np

try:
    from pymoo.core.problem import Problem as _PymooProblem
except ImportError as e:  # pragma: no cover - exercised only without pymoo
    raise ImportError(
        "ftfof.pymoo needs pymoo: pip install 'ftfof[pymoo]' (or pip install pymoo)"
    ) from e

from ._ftfof import Problem

__all__ = ["FtfofProblem"]


class FtfofProblem(_PymooProblem):
    """A vectorised ``pymoo.core.problem.Problem`` over an :class:`ftfof.Problem`.

    Variables are the unit-cube coordinates of the profile's free variables (bounds [0, 1]);
    objectives are the profile's in priority order; ``G`` holds the curve constraints
    (``g <= 0`` feasible) and the guards, ``H`` the equality constraints (pymoo's tolerance
    1e-4, the same as ftfof's). Each generation is one batched call into Rust.
    """

    def __init__(self, problem: Problem, **kwargs):
        if not isinstance(problem, Problem):
            raise TypeError(
                f"problem must be an ftfof.Problem, got {type(problem).__name__}"
            )
        self.ftfof_problem = problem
        super().__init__(
            n_var=problem.n_var,
            n_obj=problem.n_obj,
            n_ieq_constr=problem.n_ieq_constr,
            n_eq_constr=problem.n_eq_constr,
            xl=problem.xl,
            xu=problem.xu,
            vtype=float,
            **kwargs,
        )

    def _evaluate(self, x, out, *args, **kwargs):
        # pymoo hands float64 arrays, sometimes as views: one contiguous copy at most.
        F, G, H = self.ftfof_problem.evaluate(np.ascontiguousarray(x, dtype=np.float64))
        out["F"] = F
        if self.n_ieq_constr > 0:
            out["G"] = G
        if self.n_eq_constr > 0:
            out["H"] = H
