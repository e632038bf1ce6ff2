"""ftfof.Study: the whole `ftfof run` from Python, with the same run folder and manifest, events
to a callback and Ctrl-C ending the run after its checkpoint."""

import json
import pathlib
import signal

import pytest

import ftfof

TINY = """[sample]
n = 24
[train]
epochs = 2
hidden = 8
mse_comparison = false
[optimize]
population = 8
generations = 6
"""


def manifest(run):
    return json.loads((run / "manifest.json").read_text())


def statuses(run):
    return {s["name"]: s["status"] for s in manifest(run)["stages"]}


def test_a_study_runs_stops_on_ctrl_c_and_continues(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY)
    run = tmp_path / "run"
    study = ftfof.Study(study_file=tmp_path / "tiny.toml", quick=True, out=run)
    assert study.profile_name == "MST-M3F"
    assert study.config["sample_n"] == 24 and study.config["population"] == 8
    assert study.out == str(run)

    # A Ctrl-C when training starts: KeyboardInterrupt once the stage has stopped, the stage
    # left "running" in the manifest for the next run to continue.
    def interrupt_at_train(e):
        if e["event"] == "stage" and e["stage"] == "train" and e["status"] == "started":
            signal.raise_signal(signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        study.run(on_event=interrupt_at_train)
    s = statuses(run)
    assert s["sample"] == "done" and s["acquire"] == "done" and s["train"] == "running"
    assert "optimize" not in s

    events = []
    outcome = study.run(on_event=events.append)
    assert outcome in ("done", "pick-invalid")
    stages = [(e["stage"], e["status"]) for e in events if e["event"] == "stage"]
    assert ("sample", "skipped") in stages and ("acquire", "skipped") in stages
    assert ("train", "done") in stages and ("report", "done") in stages
    assert all(v == "done" for v in statuses(run).values())
    done = [e for e in events if e["event"] == "done"]
    assert len(done) == 1 and done[0]["failed_stage"] is None
    assert isinstance(done[0]["table"]["rows"], list)
    assert any(e["event"] == "message" and "run folder:" in e["text"] for e in events)
    assert any(e["event"] == "progress" and e["task"] == "NSGA-II" for e in events)
    assert (run / "report.html").is_file()
    # The same manifest as `ftfof run` writes.
    m = manifest(run)
    assert m["tool"] == "ftfof" and m["config"] == study.config


def test_a_refused_setting_names_its_key_and_line(tmp_path):
    (tmp_path / "bad.toml").write_text("[optimize]\npopulation = 2\n")
    with pytest.raises(ftfof.FtfofError, match=r"\[optimize\] population.*NSGA-II needs at least 4.*line 2"):
        ftfof.Study(study_file=tmp_path / "bad.toml")
    with pytest.raises(ftfof.FtfofError, match="no built-in profile `nope`"):
        ftfof.Study("nope")


def test_an_exception_in_the_callback_stops_the_run_and_is_raised(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY)
    study = ftfof.Study(study_file=tmp_path / "tiny.toml", quick=True, out=tmp_path / "run")

    def boom(e):
        if e["event"] == "stage" and e["stage"] == "acquire":
            raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        study.run(on_event=boom)
    assert statuses(tmp_path / "run").get("optimize") is None


def test_a_run_folder_in_use_by_another_process_is_refused(tmp_path):
    import subprocess
    import sys
    import time

    (tmp_path / "tiny.toml").write_text(TINY)
    run = tmp_path / "run"
    run.mkdir()
    # Another live ftfof process holds the folder's lock (its command line names ftfof).
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)", "ftfof"])
    try:
        host = pathlib.Path("/proc/sys/kernel/hostname").read_text().strip()
        (run / "run.lock").write_text(json.dumps(
            {"pid": holder.pid, "host": host, "started_unix_s": int(time.time()), "command": "run"}))
        study = ftfof.Study(study_file=tmp_path / "tiny.toml", quick=True, out=run)
        with pytest.raises(ftfof.FtfofError, match=f"in use by `ftfof run` \\(PID {holder.pid}"):
            study.run()
        assert not (run / "manifest.json").exists()
    finally:
        holder.kill()
        holder.wait()
