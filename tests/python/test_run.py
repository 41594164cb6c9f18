"""granmps.run and granmps.restart: the command's run in this process, with its outputs bit for
bit, a progress hook that can stop it, and Ctrl-C that stops it with a checkpoint."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from pathlib import Path

import granmps
from conftest import CASE, COARSE, command, set_args


def without_timings(summary):
    # Wall-clock figures differ between any two runs; everything else is the physics and must
    # not (same input, same thread count: docs/method.md, Reproducibility).
    # (walls_time_share_estimate weighs the phases' measured wall times; grid.wall_seconds is
    # nested.)
    return {k: without_timings(v) if isinstance(v, dict) else v for k, v in summary.items()
            if "seconds" not in k and "per_second" not in k and "time_share" not in k}


def test_summary_is_the_commands(command_run, python_run):
    assert python_run.summary["status"] == "completed"
    assert without_timings(python_run.summary) == without_timings(command_run.summary)


def test_outputs_are_the_commands_bit_for_bit(command_run, python_run):
    for name in ["timeseries.csv", "frames.pvd", "case.toml"]:
        a = Path(os.path.join(command_run.dir, name)).read_bytes()
        b = Path(os.path.join(python_run.dir, name)).read_bytes()
        assert a == b, name
    frames = sorted(os.listdir(os.path.join(command_run.dir, "frames")))
    assert len(frames) == len(python_run.frames) > 1
    for name in frames:
        a = Path(os.path.join(command_run.dir, "frames", name)).read_bytes()
        b = Path(os.path.join(python_run.dir, "frames", name)).read_bytes()
        assert a == b, name


def test_a_dict_case_runs_as_its_file(tmp_path, python_run):
    import tomllib
    case = tomllib.loads(CASE.read_text())
    r = granmps.run(case, out=tmp_path / "dict", set=COARSE, threads=1, quiet=True)
    assert r.summary["case_file"] == "case dict"
    ignore = {"case_file", "case"}
    assert ({k: v for k, v in without_timings(r.summary).items() if k not in ignore} ==
            {k: v for k, v in without_timings(python_run.summary).items() if k not in ignore})


def test_a_dict_case_needs_a_run_directory():
    import tomllib
    case = tomllib.loads(CASE.read_text())
    with pytest.raises(granmps.CaseError, match="out="):
        granmps.run(case, set=COARSE)


def test_a_bad_key_raises_before_anything_is_written(tmp_path):
    with pytest.raises(granmps.CaseError) as e:
        granmps.run(CASE, out=tmp_path / "bad", set={"numerics.spacing": -0.004})
    expected = command("run", CASE, "--out", tmp_path / "bad2", "--set", "numerics.spacing=-0.004",
                       check=False).stderr.strip().removeprefix("granmps: error: ")
    assert str(e.value) == expected
    assert not (tmp_path / "bad").exists()


def test_an_existing_run_directory_needs_force(python_run):
    with pytest.raises(RuntimeError, match="--force"):
        granmps.run(CASE, out=python_run.dir, set=COARSE, quiet=True)


def test_progress_sees_every_step_and_can_stop_the_run(tmp_path, python_run):
    reports = []

    def progress(r):
        reports.append(r)
        return r["time"] < 0.05  # stop at the first step past 0.05 s

    out = tmp_path / "stopped"
    r = granmps.run(CASE, out=out, set=COARSE, threads=1, quiet=True, progress=progress)
    assert r.summary["status"] == "interrupted"
    assert (out / "checkpoint.bin").exists()
    times = [x["time"] for x in reports]
    assert times == sorted(times) and 0.05 <= times[-1] < 0.06
    assert [x["steps"] for x in reports] == list(range(1, len(reports) + 1))
    assert all(x["end_time"] == COARSE["case.end_time"] and x["dt"] > 0 for x in reports)
    # The restart ends where the uninterrupted run does, bit for bit (its time series too).
    done = granmps.restart(out, threads=1, quiet=True)
    assert done.summary["status"] == "completed"
    assert done.summary["runout"] == python_run.summary["runout"]
    assert (Path(out / "timeseries.csv").read_bytes() ==
            Path(os.path.join(python_run.dir, "timeseries.csv")).read_bytes())


def test_an_exception_in_progress_stops_the_run_and_propagates(tmp_path):
    def progress(r):
        if r["steps"] == 3:
            raise ValueError("enough")

    out = tmp_path / "raised"
    with pytest.raises(ValueError, match="enough"):
        granmps.run(CASE, out=out, set=COARSE, threads=1, quiet=True, progress=progress)
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert (out / "checkpoint.bin").exists()


def test_ctrl_c_stops_the_run_with_a_checkpoint(tmp_path):
    # A child Python runs a case long enough to be interrupted (2 s of simulated time) and
    # reports its first step; SIGINT then is Ctrl-C at a terminal.
    out, started = tmp_path / "sigint", tmp_path / "started"
    script = textwrap.dedent(f"""
        import granmps, pathlib
        def progress(r):
            pathlib.Path({str(started)!r}).touch()
        try:
            granmps.run({str(CASE)!r}, out={str(out)!r}, threads=1, quiet=True,
                        set={{"numerics.spacing": 0.004, "case.end_time": 2.0}},
                        progress=progress)
        except KeyboardInterrupt as e:
            print("KeyboardInterrupt:", e)
            raise SystemExit(5)
        raise SystemExit(0)
    """)
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not started.exists() and child.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert started.exists(), child.communicate()
    child.send_signal(signal.SIGINT)
    stdout, stderr = child.communicate(timeout=120)
    assert child.returncode == 5, (stdout, stderr)
    assert "granmps.restart" in stdout and str(out) in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["simulated_seconds"] < 2.0
    assert (out / "checkpoint.bin").exists()
    # The checkpoint continues (here only a few steps further, to keep the test short).
    r = granmps.restart(out, set={"case.end_time": summary["simulated_seconds"] + 0.005},
                        threads=1, quiet=True)
    assert r.summary["status"] == "completed"


def test_threads_apply_to_their_run_only(tmp_path):
    short = {**COARSE, "case.end_time": 0.004}
    default = granmps.run(CASE, out=tmp_path / "a", set=short, quiet=True).summary["threads"]
    assert granmps.run(CASE, out=tmp_path / "b", set=short, threads=default + 1,
                       quiet=True).summary["threads"] == default + 1
    assert granmps.run(CASE, out=tmp_path / "c", set=short, quiet=True).summary["threads"] == default


def test_command_line_sets_and_python_sets_agree():
    # The overrides reach the parser as the command's --set text.
    assert set_args({"a.b": 0.1, "c": True, "d": "x", "e": [1, 2.5]}) == [
        "--set", "a.b=0.1", "--set", "c=true", "--set", "d='x'", "--set", "e=[ 1, 2.5 ]"]
