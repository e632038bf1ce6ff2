"""Shared fixtures: the built-in profiles and one small models folder, made end to end by the
package itself (climbable set → virtual platform → recordings → import → train)."""

import numpy as np
import pytest

import ftfof


@pytest.fixture(scope="session")
def m3f():
    return ftfof.Profile.builtin("mst-m3f")


@pytest.fixture(scope="session")
def mstq():
    return ftfof.Profile.builtin("mst-q")


@pytest.fixture(scope="session")
def dataset(tmp_path_factory, m3f):
    """24 climbable MST-M3F trajectories run on the painted surface and imported."""
    out = tmp_path_factory.mktemp("data") / "data"
    s = m3f.sample_climbable(24, seed=3)
    trajs = [m3f.trajectory(d) for d in s["decision"]]
    summary = ftfof.write_dataset(out, trajs, m3f, surface="painted", seed=5, threads=2)
    data = ftfof.import_recordings(out, m3f)
    return {"path": out, "set": s, "trajectories": trajs, "summary": summary, "data": data}


@pytest.fixture(scope="session")
def models_dir(tmp_path_factory, dataset):
    """F_d and F_p models (H = 8, a few epochs) trained by ftfof.train into one folder."""
    out = tmp_path_factory.mktemp("models")
    d = dataset["data"]
    for name, target, y in (("fd", "detachment", d["fd"]), ("fp", "prepressure", d["fp"])):
        ftfof.train(
            d["inputs"], y.astype(np.float32), out, name=name, target=target, loss="mse",
            hidden=8, epochs=4, patience=4, batch=8, seed=1,
        )
    return out


@pytest.fixture(scope="session")
def models(models_dir, m3f):
    return ftfof.Models.load(models_dir, m3f)


@pytest.fixture(scope="session")
def problem(m3f, models):
    return ftfof.Problem(m3f, models, threads=2)
