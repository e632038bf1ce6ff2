"""Profiles, decode/encode/bounds/check and the climbable set, against the values the Rust
tests of ftfof-profile check (crates/ftfof-profile/src/tests.rs)."""

import numpy as np
import pytest

import ftfof


def test_builtin_profiles_have_the_papers_numbers(m3f, mstq):
    # builtin_profiles_load_with_the_papers_numbers
    assert m3f.name == "MST-M3F"
    assert m3f.position_limit == (0.160, 0.064)
    assert m3f.velocity_limit == (0.80, 0.77)
    assert m3f.objectives == ["f_s1", "f_s3", "f_s7", "f_s2", "f_s5"]
    assert m3f.rhs == (0.9, 0.9)
    assert len(m3f.free_variables) == 12
    assert mstq.objectives == ["f_s1", "f_s3", "f_s7", "f_s2", "f_s4"]
    assert mstq.free_variables == [6, 7, 8, 9, 10, 11]
    assert m3f.settings()["optimizer"]["population"] == 200
    with pytest.raises(ftfof.ProfileError, match="mst-m3f, mst-q"):
        ftfof.Profile.builtin("mst-x")


def test_unit_cube_corners_hit_the_bounds(m3f):
    # unit_cube_corners_hit_the_bounds
    lo = m3f.decode(np.zeros((1, 12)))[0]
    hi = m3f.decode(np.ones((1, 12)))[0]
    assert lo[2] == 0.0045  # P5x = l_d
    assert hi[2] == 0.160  # P5x = P_pl,x
    assert hi[9] == 0.064  # P10z = P_pl,z
    with pytest.raises(ftfof.RuleError, match=r"row 0: unit-cube coordinate 2 \(P5x\) = 1.5 is not in \[0, 1\]"):
        m3f.decode(np.full((1, 12), 1.5))


def test_decode_accepts_free_rows_and_bounds_contain_the_point(mstq):
    u = np.random.default_rng(0).random((5, 6))
    d = mstq.decode(u)
    full = np.zeros((5, 12))
    full[:, mstq.free_variables] = u
    assert np.array_equal(d, mstq.decode(full))
    lo, hi = mstq.bounds(u)
    assert np.all(lo <= d) and np.all(d <= hi)
    assert d[0, 3] == 0.065  # P10x = P15x, fixed (mstq_optimises_only_its_free_variables)


def test_paper_optima_round_trip_and_are_feasible(m3f, mstq):
    # paper_optima_meet_every_rule_of_their_profiles
    for p in (m3f, mstq):
        dv = p.paper_optimum().decision
        u = p.encode(dv[None, :], tolerance=1e-12)
        back = p.decode(u)[0]
        assert np.max(np.abs(back - dv)) < 1e-12, p.name
        c = p.check(dv, tolerance=1e-12)
        assert c["feasible"] and c["violated"] == [], (p.name, c)


def test_encode_names_the_broken_rule(m3f):
    # encode_names_the_broken_rule: P3z below the chord
    dv = m3f.paper_optimum().decision.copy()
    dv[6] = 1.0e-3
    with pytest.raises(ftfof.RuleError) as e:
        m3f.encode(dv[None, :], tolerance=1e-12)
    assert "P3z" in str(e.value) and "chord" in str(e.value)
    c = m3f.check(dv, tolerance=1e-12)
    assert not c["feasible"] and "P3z" in c["rule_error"]


def test_mstq_optimum_presses_in_and_meets_no_bending(mstq):
    # mstq_optimum_presses_in_to_the_bound_and_reverses: h = [0.0]
    c = mstq.check(mstq.paper_optimum().decision)
    assert list(c["h"]) == [0.0]


def _line_of(text, needle):
    return next(i for i, l in enumerate(text.splitlines(), 1) if needle in l)


def test_profile_errors_name_file_line_and_key(tmp_path):
    text = ftfof.Profile.builtin_text("mst-m3f")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("duration_s = 1.0", "duration_s = = 1.0"))
    with pytest.raises(ftfof.ProfileError) as e:
        ftfof.Profile.load(bad)
    line = _line_of(bad.read_text(), "duration_s = =")
    assert f"bad.toml:{line}:" in str(e.value)
    # unknown_key_is_named
    bad.write_text(text.replace("samples = 100", "samples = 100\nsampels = 3"))
    with pytest.raises(ftfof.ProfileError) as e:
        ftfof.Profile.load(bad)
    line = _line_of(bad.read_text(), "sampels = 3")
    assert "sampels" in str(e.value) and f"bad.toml:{line}:" in str(e.value)
    # infeasible_profile_names_the_rule_and_the_numbers
    with pytest.raises(ftfof.ProfileError) as e:
        ftfof.Profile.from_toml(
            text.replace("detachment_height_m = 0.009", "detachment_height_m = 0.07"), "x.toml"
        )
    m = str(e.value)
    assert "P5z" in m and "h_d" in m and "0.07" in m and "0.064" in m
    with pytest.raises(ftfof.ProfileError, match="no such file"):
        ftfof.Profile.load(tmp_path / "missing.toml")


def test_climbable_set_is_seeded_and_feasible(m3f):
    a = m3f.sample_climbable(20, seed=7)
    b = m3f.sample_climbable(20, seed=7)
    assert np.array_equal(a["unit"], b["unit"])
    assert a["decision"].shape == (20, 12) and a["control_points"].shape == (20, 16, 3)
    assert a["draws"] == 20 + a["rejected"]
    assert np.array_equal(m3f.decode(a["unit"]), a["decision"])
    for d in a["decision"][:5]:
        assert m3f.check(d)["feasible"]
    assert set(a["rejections_by_rule"]) >= set(m3f.inequality_names)
