"""Trajectories and baselines sampled into numpy arrays."""

import numpy as np
import pytest

import ftfof


def test_sample_shapes_and_end_points(m3f):
    t = m3f.paper_optimum()
    ts, pos, vel, acc = t.sample(101)
    assert ts.shape == (101,) and pos.shape == vel.shape == acc.shape == (101, 3)
    assert ts[0] == 0.0 and ts[-1] == t.duration == 1.0
    cps = t.control_points
    assert np.array_equal(pos[0], cps[0]) and np.array_equal(pos[-1], cps[15])
    # Rest points have exactly zero velocity (the analytic sampler's guarantee).
    assert np.all(vel[0] == 0.0) and np.all(vel[-1] == 0.0)
    # Velocity is the derivative of position: compare with a central difference.
    ts2, p2, v2, _ = t.sample(20001)
    fd = np.gradient(p2[:, 0], ts2)
    assert np.max(np.abs(fd[1:-1] - v2[1:-1, 0])) < 1e-3


def test_control_points_round_trip_and_file(m3f, tmp_path):
    t = m3f.paper_optimum()
    u = ftfof.Trajectory.from_control_points(t.control_points, t.durations)
    assert np.array_equal(u.sample(50)[1], t.sample(50)[1])
    f = tmp_path / "x.trajectory.json"
    t.save(f, profile="mst-m3f")
    back = ftfof.Trajectory.load(f)
    assert np.array_equal(back.control_points, t.control_points)
    assert np.array_equal(back.decision, t.decision)


def test_baselines_start_and_land_where_the_profile_says(m3f):
    b = m3f.baselines(lift=0.064)
    assert set(b) == {"polynomial", "cycloid", "low-impact-cycloid", "mit-cheetah"}
    for name, tr in b.items():
        _, pos, _, _ = tr.sample(200)
        assert tr.kind == name
        assert np.allclose(pos[0], m3f.start) and np.allclose(pos[-1], m3f.landing)
        assert abs(pos[:, 2].max() - 0.064) < 1e-3, name
    assert m3f.vertical_lift().kind == "vertical-lift"
    assert m3f.random_bezier(seed=2).kind == "random-bezier"


def test_bad_trajectory_input(m3f):
    t = m3f.paper_optimum()
    with pytest.raises(ValueError, match=r"control_points must have shape \(16, 3\)"):
        ftfof.Trajectory.from_control_points(np.zeros((15, 3)), (0.3, 0.4, 0.3))
    with pytest.raises(ValueError, match="durations"):
        ftfof.Trajectory.from_control_points(t.control_points, (0.3, -0.4, 0.3))
    with pytest.raises(ValueError, match="n:"):
        t.sample(1)
