"""FTFOF end to end from Python: profile → virtual platform → models → pymoo NSGA-II → RHS →
the pick on the platform against the polynomial baseline → a plot of the paths.

    python examples/end_to_end.py [OUT_DIR] [--quick]

A reduced study (the paper's is 1000 trajectories, H = 64, NSGA-II 200 × 2000): it shows the
API, not the paper's numbers. Needs pymoo; matplotlib is optional (the plot is skipped
without it).
"""

import sys
import tempfile
from pathlib import Path

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.optimize import minimize

import ftfof
import ftfof.pymoo

args = [a for a in sys.argv[1:] if not a.startswith("--")]
quick = "--quick" in sys.argv
out = Path(args[0]) if args else Path(tempfile.mkdtemp(prefix="ftfof-example-"))
out.mkdir(parents=True, exist_ok=True)

# 1. The robot and its climbable set.
profile = ftfof.Profile.builtin("mst-m3f")
climbable = profile.sample_climbable(60 if quick else 200, seed=1)
print(f"{profile.name}: {len(climbable['unit'])} climbable trajectories "
      f"in {climbable['draws']} draws")

# 2. Force recordings from the virtual platform, in the recording format, imported back.
trajectories = [profile.trajectory(d) for d in climbable["decision"]]
ftfof.write_dataset(out / "data", trajectories, profile, surface="painted", seed=1, force=True)
data = ftfof.import_recordings(out / "data", profile)
print(f"imported {len(data['ids'])} trials, {len(data['excluded_flagged'])} left out by their flags")

# 3. The two surrogates (F_d, F_p), trained with DILATE by ftfof's trainer.
for name, target, y in (("fd", "detachment", data["fd"]), ("fp", "prepressure", data["fp"])):
    _, s = ftfof.train(data["inputs"], y, out / "models", name=name, target=target,
                       hidden=16, epochs=8 if quick else 40, patience=5, seed=1)
    print(f"{name}: {s['epochs']} epochs, validation loss {s['best_val_loss']:.4f}")
models = ftfof.Models.load(out / "models", profile)

# 4. NSGA-II from pymoo on the FTFOF problem (each generation is one batched call into Rust).
problem = ftfof.Problem(profile, models, threads=2)
res = minimize(ftfof.pymoo.FtfofProblem(problem), NSGA2(pop_size=40), ("n_gen", 40), seed=1)
X = np.ascontiguousarray(np.atleast_2d(res.X))
F, G, H = problem.evaluate(X)
feasible = [profile.check(problem.trajectory(x).decision)["feasible"] for x in X]
print(f"front: {len(X)} trajectories, all feasible under ftfof's check: {all(feasible)}")

# 5. The redundancy hierarchical strategy picks one, which runs on the platform.
pick = problem.select(X, F)
chosen = pick["trajectory"]
print(f"RHS pick: row {pick['row']}, objectives "
      + ", ".join(f"{n} = {v:.4g}" for n, v in zip(problem.objective_names, pick["objectives"])))
chosen.save(out / "selected.trajectory.json", profile="mst-m3f")
rows = {"optimal": chosen, "polynomial": profile.baselines()["polynomial"]}
for name, tr in rows.items():
    s = ftfof.simulate(tr, profile, surface="painted", seed=0)
    f = s["summary"]
    figures = (f"max F_d {f['max_fd_n']:.2f} N, max F_p {f['max_fp_n']:.2f} N"
               if f else f"no valid measurement ({s['summary_error']})")
    print(f"{name:>10}: {figures}; flags {s['flag_names']}")

# 6. The paths (x–z), if matplotlib is there.
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no plot")
else:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for x in X:
        _, pos, _, _ = problem.trajectory(x).sample(100)
        ax.plot(pos[:, 0] * 1e3, pos[:, 2] * 1e3, color="0.8", lw=0.7)
    for name, tr in rows.items():
        _, pos, _, _ = tr.sample(200)
        ax.plot(pos[:, 0] * 1e3, pos[:, 2] * 1e3, label=name, lw=2)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(f"{profile.name}: Pareto front (grey), RHS pick and the polynomial")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "paths.png", dpi=120)
    print(f"wrote {out / 'paths.png'}")
print(f"outputs in {out}")
