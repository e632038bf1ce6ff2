"""The virtual platform, the recording format and the importer, against the figures the Rust
tests of ftfof-platform check (crates/ftfof-platform/tests/physics.rs)."""

import json
import shutil

import numpy as np
import pytest

import ftfof


def on_v0(profile):
    """The profile on physics-model.md's foot (`mst-m3f-v0`), the preset the Rust tests' reference
    figures are for (the default MST-M3F foot is the Table 2 calibration of issue 16)."""
    return ftfof.Profile.from_toml(
        profile.source_text + '\n[platform]\nfoot_preset = "mst-m3f-v0"\n', "v0.toml"
    )


def test_reference_figures_of_the_paper_optimum(m3f):
    # reference_figures_within_15_percent_and_ranked, row "optimum": painted, T = 1 s, seed 0
    m3f = on_v0(m3f)
    s = ftfof.simulate(m3f.paper_optimum(), m3f, surface="painted", seed=0)
    f = s["summary"]
    for got, ref in ((f["max_fd_n"], 6.90), (f["max_fp_n"], 5.02),
                     (f["max_abs_accel_mps2"], 99.0),
                     (s["diagnostics"]["release_tension_n"], 3.81)):
        assert abs(got - ref) <= 0.15 * ref, (got, ref)
    # ... and it beats the polynomial at 64 mm, which beats the vertical lift (the ranking).
    poly = ftfof.simulate(m3f.baselines(lift=0.064)["polynomial"], m3f, surface="painted", seed=0)
    lift = ftfof.simulate(m3f.vertical_lift(), m3f, surface="painted", seed=0)
    assert f["max_fd_n"] < poly["summary"]["max_fd_n"] < lift["summary"]["max_fd_n"]


def test_static_prepressure_equals_a(m3f):
    # static_prepressure_equals_a
    a = m3f.optimal_prepressure_n
    for surface in ("glass", "painted", "rough"):
        s = ftfof.simulate(m3f.paper_optimum(), m3f, surface=surface, seed=0)
        assert abs(s["fz_true"][0] + a) < 1e-12
        tail = -s["fz_true"][-50:]
        assert abs(tail.mean() - a) < 1e-3 * a, surface


def test_flags_come_from_the_trajectory(m3f):
    # flags_are_computed_from_the_trajectory (its film figures are physics-model.md's foot's)
    m3f = on_v0(m3f)
    fast = ftfof.Profile.from_toml(
        m3f.source_text.replace("duration_s = 1.0", "duration_s = 0.6"), "fast.toml"
    )
    s = ftfof.simulate(fast.vertical_lift(), fast, surface="painted", seed=0)
    assert s["flags"]["velocity_limit_exceeded"]
    s = ftfof.simulate(m3f.paper_optimum(), m3f, surface="painted", seed=0)
    assert not s["flags"]["velocity_limit_exceeded"]
    r = s["diagnostics"]["min_film_bend_radius_m"]
    assert s["flags"]["pet_overbend"] and 0.003 < r < 0.006
    assert s["flag_names"] == ["pet_overbend"] and s["valid"]
    rough = ftfof.simulate(m3f.paper_optimum(), m3f, surface="rough", seed=0)
    assert not rough["flags"]["pet_overbend"] and rough["diagnostics"]["min_film_bend_radius_m"] > 0.006


def test_same_seed_same_trial_other_seed_other_noise(m3f):
    a = ftfof.simulate(m3f.paper_optimum(), m3f, seed=3)
    b = ftfof.simulate(m3f.paper_optimum(), m3f, seed=3)
    c = ftfof.simulate(m3f.paper_optimum(), m3f, seed=4)
    assert np.array_equal(a["fz"], b["fz"]) and a["events"] == b["events"]
    assert not np.array_equal(a["fz"], c["fz"])
    n = a["t"].shape[0]
    for k in ("fx", "fy", "fz", "fz_true", "photo_switch", "module_pos", "peel_front"):
        assert a[k].shape == (n,), k
    assert a["accel"].shape == (n, 3)
    assert a["surface"] == "painted"


def test_mstq_defaults_to_glass_and_detaches(mstq):
    # mst_q_vertical_detachment_needs_the_mst_q_foot
    s = ftfof.simulate(mstq.paper_optimum(), mstq, seed=0)
    assert s["surface"] == "glass"
    assert not s["flags"]["no_complete_detachment"] and s["events"]["t_switch"] is not None


def test_platform_file_overrides_and_unknown_keys_are_named(m3f, tmp_path):
    f = tmp_path / "platform.toml"
    # profile_platform_table_overrides_and_rejects_unknown_keys
    f.write_text("[platform.foot]\nk_leg_npm = 2500\n[platform.surface.custom]\ng0_npm = 40.0\n")
    a = ftfof.simulate(m3f.paper_optimum(), m3f, surface="custom", seed=0, platform=f)
    b = ftfof.simulate(m3f.paper_optimum(), m3f, seed=0)
    assert a["surface"] == "custom"
    assert a["summary"]["max_fd_n"] != b["summary"]["max_fd_n"]
    f.write_text("[platform.foot]\na0 = 0.003\n")
    with pytest.raises(ftfof.PlatformError) as e:
        ftfof.simulate(m3f.paper_optimum(), m3f, seed=0, platform=f)
    assert "platform.foot.a0" in str(e.value) and "a0_m" in str(e.value)
    assert "platform.toml" in str(e.value)
    with pytest.raises(ftfof.PlatformError, match="marble"):
        ftfof.simulate(m3f.paper_optimum(), m3f, surface="marble")


def test_written_data_set_imports_into_arrays(dataset, m3f):
    d, n = dataset["data"], 24
    assert dataset["summary"]["trials"] == n
    got = len(d["ids"]) + len(d["excluded_flagged"])
    assert got == n
    k = len(d["ids"])
    assert d["inputs"].shape == (k, 100, 5) and d["inputs"].dtype == np.float32
    assert d["fd"].shape == d["fp"].shape == d["t"].shape == (k, 100)
    assert d["feature_names"] == ["x", "z", "vx", "vz", "phase"]
    # The inputs are the commanded trajectory on the profile's grid.
    i = int(d["ids"][0].split("-")[1])
    _, pos, vel, _ = dataset["trajectories"][i].sample(100)
    assert np.allclose(d["inputs"][0, :, 0], pos[:, 0], atol=1e-6)
    assert np.allclose(d["inputs"][0, :, 3], vel[:, 2], atol=1e-6)
    # The importer's F_d peak is the simulate summary of the same trial (trial seed, same run).
    assert d["features"][0]["max_fd_n"] == pytest.approx(np.max(d["fd"][0]), rel=0.05)


def test_a_corrupt_recording_names_file_and_line(dataset, tmp_path, m3f):
    bad = tmp_path / "bad"
    shutil.copytree(dataset["path"], bad)
    (bad / "manifest.json").unlink()  # otherwise the hash check reports the change first
    trial = sorted(p for p in bad.iterdir() if p.is_dir())[1]
    lines = (trial / "force.csv").read_text().splitlines()
    lines[4] = "0.004,not-a-number,0,0,0,0"
    (trial / "force.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ftfof.PlatformError) as e:
        ftfof.import_recordings(bad, m3f)
    assert f"{trial.name}/force.csv:5" in str(e.value)
    r = ftfof.import_recordings(bad, m3f, skip_bad=True)
    assert [s[0].name for s in r["skipped"]] == [trial.name]
    assert any("force.csv:5" in p for p in r["skipped"][0][1])
