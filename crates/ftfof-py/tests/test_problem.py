"""Problem.evaluate against an independent computation (the Rust test
objectives_and_constraints_match_independent_computation, with the binding's own pieces:
Profile.check for G/H, Model.predict for the force-based objectives), select, and pymoo."""

import json

import numpy as np
import pytest

import ftfof


def features(tr, n):
    t, pos, vel, _ = tr.sample(n)
    phase = np.arange(n) / (n - 1)
    return np.stack([pos[:, 0], pos[:, 2], vel[:, 0], vel[:, 2], phase], axis=1).astype(np.float32)


def path_length(tr, t0, t1, n=200001):
    """Trapezoid rule on a fine grid, plus the partial step before the first grid point."""
    t, _, vel, _ = tr.sample(n)
    m = (t >= t0) & (t <= t1)
    speed = np.linalg.norm(vel[m], axis=1)
    tm = t[m]
    inner = np.sum((speed[1:] + speed[:-1]) * np.diff(tm)) / 2
    return inner + speed[0] * (tm[0] - t0) + speed[-1] * (t1 - tm[-1])


def test_evaluate_matches_an_independent_computation(problem, m3f, models_dir, dataset):
    assert (problem.n_var, problem.n_obj, problem.n_ieq_constr, problem.n_eq_constr) == (12, 5, 8, 1)
    assert problem.objective_names == m3f.objectives
    assert problem.inequality_names == m3f.inequality_names
    X = dataset["set"]["unit"][:6]
    F, G, H = problem.evaluate(X)
    assert F.shape == (6, 5) and G.shape == (6, 8) and H.shape == (6, 1)
    fd = ftfof.Model.load(models_dir / "fd.safetensors")
    fp = ftfof.Model.load(models_dir / "fp.safetensors")
    a = m3f.optimal_prepressure_n
    for r in range(6):
        tr = problem.trajectory(X[r])
        c = m3f.check(tr.decision)
        assert np.array_equal(G[r], c["g"]) and np.array_equal(H[r], c["h"])
        x = features(tr, m3f.samples)[None]
        yd = fd.predict(x)[0].astype(np.float64)
        yp = fp.predict(x)[0].astype(np.float64)
        assert F[r, 0] == pytest.approx(yd.max(), rel=1e-5)  # f_s1 = max F_d
        assert F[r, 1] == pytest.approx(abs(yp.max() - a), rel=1e-5, abs=1e-5)  # f_s3
        assert F[r, 3] == pytest.approx(yd.mean(), rel=1e-5)  # f_s2 = mean F_d
        t1, t2, t3 = tr.end_times
        assert F[r, 4] == pytest.approx(path_length(tr, t2, t3), rel=1e-6)  # f_s5


def test_evaluate_is_deterministic_and_row_independent(problem, dataset):
    X = dataset["set"]["unit"][:10]
    F1, G1, _ = problem.evaluate(X)
    F2, _, _ = problem.evaluate(X[::-1].copy())
    assert np.array_equal(F1, F2[::-1])
    assert problem.first_error() is None


def test_an_unscorable_row_gets_nan_and_says_why(problem, dataset):
    X = dataset["set"]["unit"][:3].copy()
    X[1, 0] = 1.5
    F, G, H = problem.evaluate(X)
    assert np.all(np.isnan(F[1])) and np.all(np.isfinite(F[[0, 2]]))
    assert "not in [0, 1]" in problem.first_error()


def test_bad_input_names_the_argument_and_shape(problem, m3f):
    X = np.full((4, 12), 0.5)
    with pytest.raises(TypeError, match=r"x must have dtype float64.*\(n, 12\)"):
        problem.evaluate(X.astype(np.float32))
    with pytest.raises(TypeError, match=r"x must be a numpy.ndarray .*\(n, 12\), got a list"):
        problem.evaluate(X.tolist())
    with pytest.raises(ValueError, match=r"x must have shape \(n, 12\), got \[4, 11\]"):
        problem.evaluate(X[:, :11].copy())
    with pytest.raises(ValueError, match=r"x must have shape \(n, 12\), got \[12\]"):
        problem.evaluate(X[0])
    with pytest.raises(ValueError, match="C-contiguous"):
        problem.evaluate(np.full((4, 24), 0.5)[:, ::2])
    Y = X.copy()
    Y[2, 7] = np.nan
    with pytest.raises(ValueError, match=r"x\[2, 7\] = NaN is not finite"):
        problem.evaluate(Y)
    with pytest.raises(ValueError, match=r"u must have shape \(n, 12\)"):
        m3f.decode(np.zeros((3, 5)))
    with pytest.raises(TypeError, match="decision must have dtype float64"):
        m3f.check(np.zeros(12, dtype=np.int64))


def test_a_panic_becomes_internal_error_not_a_crash():
    with pytest.raises(ftfof.InternalError, match="deliberate panic for the guard test"):
        ftfof._ftfof._panic_for_test()
    # InternalError is an ordinary Exception (pyo3's PanicException is a BaseException).
    assert issubclass(ftfof.InternalError, ftfof.FtfofError)
    assert issubclass(ftfof.FtfofError, Exception)


def test_select_on_an_f_matrix():
    # Level 1 keeps rows within alpha of the best f1; level 2 picks the best f2 among them.
    F = np.array([[1.0, 5.0], [1.05, 1.0], [3.0, 0.0]])
    r = ftfof.select(F, alpha=0.9, beta=0.9)
    assert r["chosen"] in (0, 1)
    assert r["levels"]
    with pytest.raises(ftfof.OptimizeError, match="alpha"):
        ftfof.select(F, alpha=1.5)
    with pytest.raises(ValueError, match=r"f\[0, 1\] = inf"):
        ftfof.select(np.array([[1.0, np.inf]]))


def test_problem_select_decodes_the_pick(problem, dataset, m3f):
    X = dataset["set"]["unit"][:8]
    F, _, _ = problem.evaluate(X)
    s = problem.select(X, F)
    assert s["row"] == ftfof.select(F, *m3f.rhs)["chosen"]
    assert np.array_equal(np.asarray(s["decision"]), problem.trajectory(X[s["row"]]).decision)
    assert s["trajectory"].kind == "ftfof-bezier5x3"


def test_pymoo_nsga2_front_is_feasible_under_ftfofs_check(problem, m3f):
    pytest.importorskip("pymoo")
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.optimize import minimize

    import ftfof.pymoo

    res = minimize(ftfof.pymoo.FtfofProblem(problem), NSGA2(pop_size=40), ("n_gen", 40), seed=1)
    assert res.X is not None and len(res.X) > 0, "no feasible trajectory found"
    X = np.atleast_2d(res.X)
    F, G, H = problem.evaluate(np.ascontiguousarray(X))
    assert np.allclose(F, np.atleast_2d(res.F))
    for x in X:
        c = m3f.check(problem.trajectory(x).decision)
        assert c["feasible"], c["violated"]
    pick = problem.select(X, F)
    assert m3f.check(pick["trajectory"].decision)["feasible"]


def test_mstq_problem_optimises_its_six_free_variables(mstq, models_dir):
    # mstq_optimises_only_its_free_variables
    problem = ftfof.Problem(mstq, ftfof.Models.load(models_dir, mstq))
    assert problem.n_var == 6 and problem.free_variables == [6, 7, 8, 9, 10, 11]
    assert problem.objective_names == mstq.objectives
    tr = problem.trajectory(np.full(6, 0.5))
    assert list(tr.decision[:3]) == [0.0, 0.0, 0.0] and tr.decision[3] == 0.065
    F, G, H = problem.evaluate(np.full((3, 6), 0.5))
    assert F.shape == (3, 5) and G.shape[1] == len(mstq.inequality_names)
    with pytest.raises(ValueError, match=r"x must have shape \(6,\)"):
        problem.trajectory(np.full(5, 0.5))


def test_an_ensemble_folder_scores_mean_plus_kappa_spread(dataset, m3f, tmp_path):
    # ensemble_objectives_are_mean_plus_kappa_spread_of_the_members (kappa = 1 in mst-m3f)
    d = dataset["data"]
    kw = dict(loss="mse", hidden=6, epochs=2, patience=2, batch=8, curves=False)
    for k, stem in enumerate(("", ".m1")):
        ftfof.train(d["inputs"], d["fd"], tmp_path, name=f"fd{stem}", seed=1 + k, **kw)
        ftfof.train(d["inputs"], d["fp"], tmp_path, name=f"fp{stem}", target="prepressure",
                    seed=1 + k, **kw)
    for stem in ("fd", "fp"):
        (tmp_path / f"{stem}.ensemble.json").write_text(json.dumps(
            {"format": "ftfof-ensemble/1", "target": stem,
             "members": [f"{stem}.safetensors", f"{stem}.m1.safetensors"]}))
    models = ftfof.Models.load(tmp_path, m3f)
    assert models.members == 2
    problem = ftfof.Problem(m3f, models)
    X = dataset["set"]["unit"][:4]
    F, _, _ = problem.evaluate(X)
    fds = [ftfof.Model.load(tmp_path / f) for f in ("fd.safetensors", "fd.m1.safetensors")]
    for r in range(4):
        x = features(problem.trajectory(X[r]), m3f.samples)[None]
        v = np.array([m.predict(x)[0].astype(np.float64).max() for m in fds])
        assert F[r, 0] == pytest.approx(v.mean() + v.std(ddof=1), rel=1e-5)
    (tmp_path / "fp.ensemble.json").write_text(json.dumps(
        {"format": "ftfof-ensemble/1", "target": "fp", "members": ["fp.safetensors"]}))
    with pytest.raises(ftfof.ModelError, match="2 F_d member\\(s\\) but 1 F_p"):
        ftfof.Models.load(tmp_path, m3f)


def test_evaluate_releases_the_gil(m3f, models):
    import threading

    problem = ftfof.Problem(m3f, models, threads=1)
    X = np.random.default_rng(1).random((1000, problem.n_var))
    counter = [0]
    during = []
    stop = threading.Event()

    def work():
        # How far the main thread's loop got while this thread was inside one evaluate: holding
        # the GIL there, it could not run a single iteration during the call.
        for _ in range(3):
            c0 = counter[0]
            problem.evaluate(X)
            during.append(counter[0] - c0)
        stop.set()

    t = threading.Thread(target=work)
    t.start()
    while not stop.is_set():
        counter[0] += 1
    t.join()
    # Released, the loop runs thousands of iterations per call even with a small CPU share; a
    # few could slip in around the call's edges if it were held.
    assert min(during) > 1000, during
