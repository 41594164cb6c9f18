"""`mpirun -np 2 granmps run` against the run on one process (issue #26), as a user starts both.

Each case runs coarse, once on one process (one thread) and once on two processes (one thread
each), and the two must agree:

* row by row through the early flow, to what the solves' tolerances leave: the step is the same
  computation, only summed in another order;
* at the end (runout, final height, stop time), within the spread of realisations of these
  flows. The collapse amplifies a roundoff difference a hundredfold every 0.3 t* (measured:
  3e-9 in the kinetic energy at t* = 0.3, 1e-5 at t* = 1, 1e-2 at t* = 1.3), so two runs that
  sum in different orders end as two realisations of the deposit. At 20 across, with the solves
  to 1e-10, one process gave H_inf/L0 = 0.7155-0.7222 and runouts 2.077-2.098 over thread
  counts, wall-site modes and solvers, two processes 0.697-0.718 and 2.063-2.127: the bars
  (6%) are that spread with a margin (docs/scaling.md, "Distributed runs against one
  process"). The dam break's thin front at t = 0.15-0.25 s moves by 1.2-2.8% between 1 and 2
  threads on one process; its bar is 4%.

Then a checkpoint written on two processes restarts on one and the other way round, and a
process killed with SIGKILL stops the launch, whose checkpoint then continues the run.
"""
import json
import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

EXE = os.environ["GRANMPS_EXE"]
SOURCE = Path(os.environ["GRANMPS_SOURCE_DIR"])
MPIEXEC = os.environ.get("MPIEXEC", "mpiexec")
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMP_NUM_THREADS="1")

# The a = 1.25 column at 20 across L0 (l0 = 2.5 mm), with solves to 1e-10 so that their errors
# do not hide a difference in the step; and the dam break at 20 across its width.
COLUMN = [str(SOURCE / "cases/column_a1.25.toml"), "--set", "numerics.spacing=2.5e-3",
          "--set", "numerics.ppe_tolerance=1e-10", "--set", "numerics.viscosity_tolerance=1e-10"]
DAMBREAK = [str(SOURCE / "cases/dambreak.toml"), "--set", "numerics.spacing=0.005"]
SPREAD = 0.06  # of the deposit's figures between realisations (the docstring)


def granmps(args, processes=1, check=True):
    command = [EXE] + args + ["--threads", "1"] + (["--quiet"] if args[0] == "run" else [])
    if processes > 1:
        command = [MPIEXEC, "--oversubscribe", "-np", str(processes)] + command
    result = subprocess.run(command, env=ENV, capture_output=True, text=True, timeout=600)
    if check and result.returncode != 0:
        raise AssertionError(f"{command} exited {result.returncode}:\n{result.stderr}")
    return result


def series(run_dir):
    lines = (Path(run_dir) / "timeseries.csv").read_text().splitlines()
    names = lines[0].split(",")
    return [dict(zip(names, map(float, line.split(",")))) for line in lines[1:]]


def summary(run_dir):
    return json.loads((Path(run_dir) / "summary.json").read_text())


def relative(a, b):
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


@pytest.fixture(scope="module")
def column_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("column")
    granmps(["run"] + COLUMN + ["--out", str(base / "one")])
    granmps(["run"] + COLUMN + ["--out", str(base / "two")], processes=2)
    return base


def test_column_steps_as_on_one_process(column_runs):
    one, two = series(column_runs / "one"), series(column_runs / "two")
    assert len(one) == len(two)
    # Through t* = 0.8, before the roundoff grows: front, height and kinetic energy per row.
    # Measured: 3e-7 at most (the solves' 1e-10 and the order of the sums).
    for a, b in zip(one, two):
        if a["t_star"] > 0.8:
            break
        assert a["t_s"] == pytest.approx(b["t_s"], rel=1e-12)
        for name in ("front_m", "height_m", "kinetic_energy"):
            assert relative(a[name], b[name]) < 1e-5, (a["t_star"], name, a[name], b[name])
    # The surface particles are counted once, not once more as another process's ghosts.
    assert all(abs(a["surface_particles"] - b["surface_particles"]) <= 3 for a, b in
               zip(one[:50], two[:50]))


def test_column_deposit_as_on_one_process(column_runs):
    a, b = summary(column_runs / "one"), summary(column_runs / "two")
    assert b["processes"] == 2 and b["fluid_particles"] == a["fluid_particles"]
    # Final height, runout and stop time: within the realisations' spread (the docstring).
    for name in ("final_height_over_L0", "runout", "stop_time_star"):
        assert relative(a[name], b[name]) < SPREAD, (name, a[name], b[name])
    # The balance through the collapse (issue #26: the largest within 15% of the mean).
    assert b["balance"]["material_largest_over_mean_max"] < 1.15


def test_frames_are_a_piece_from_each_process(column_runs):
    # Distributed, each frame is a .pvtu of one .vtu piece per process (issue #26), which the
    # readers join: granmps render draws every frame, and the pieces hold every particle once.
    two = column_runs / "two"
    pvd = (two / "frames.pvd").read_text()
    frames = re.findall(r'file="([^"]+)"', pvd)
    assert frames and all(f.endswith(".pvtu") for f in frames), frames[:3]
    last = (two / frames[-1]).read_text()
    pieces = re.findall(r'<Piece Source="([^"]+)"', last)
    assert len(pieces) == 2, last
    points = sum(int(re.search(r'NumberOfPoints="(\d+)"',
                               (two / "frames" / p).read_text(errors="replace")).group(1))
                 for p in pieces)
    assert points == summary(two)["particles"]
    shutil.rmtree(two / "pictures", ignore_errors=True)
    subprocess.run([EXE, "render", str(two), "--quiet"], env=ENV, check=True, timeout=600)
    assert len(list((two / "pictures").glob("*.png"))) >= len(frames)


def test_sweep_and_converge_launch_each_run_on_two_processes(tmp_path):
    # sweep --processes 2 starts each run as `mpiexec -n 2 granmps run` ($GRANMPS_MPIEXEC).
    env = dict(ENV, GRANMPS_MPIEXEC=f"{MPIEXEC} --oversubscribe")
    case = [str(SOURCE / "cases/column_a1.25.toml"), "--set", "numerics.spacing=5e-3"]
    command = [EXE, "sweep"] + case + ["--vary", "case.end_time=0.05,0.1", "--processes", "2",
                                      "--threads", "2", "--out", str(tmp_path / "sweep")]
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "2 MPI processes of 1 thread each" in result.stderr
    for value in ("0.05", "0.1"):
        s = summary(tmp_path / "sweep" / f"case.end_time_{value}")
        assert s["processes"] == 2 and s["status"] == "completed"
    table = (tmp_path / "sweep" / "sweep.csv").read_text().splitlines()
    assert len(table) == 3 and all(",completed," in row for row in table[1:])
    command = [EXE, "converge"] + case + ["--set", "case.end_time=0.05", "--levels", "2",
                                         "--processes", "2", "--threads", "1",
                                         "--out", str(tmp_path / "converge")]
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    for level in (0, 1):
        assert summary(tmp_path / "converge" / f"level_{level}")["processes"] == 2


def test_sweep_and_converge_under_mpirun_run_each_run_on_its_processes(tmp_path):
    # `mpirun -np 2 granmps sweep` (and converge): process 0 drives the command and every run
    # takes both processes of the launch, one after another (src/commands/launch_runs.hpp).
    # Each run is the computation of `mpiexec -n 2 granmps run`, so its time series is the same
    # byte for byte as that of the sweep that starts its runs so (--processes 2).
    env = dict(ENV, GRANMPS_MPIEXEC=f"{MPIEXEC} --oversubscribe")
    case = [str(SOURCE / "cases/column_a1.25.toml"), "--set", "numerics.spacing=5e-3"]
    vary = ["--vary", "case.end_time=0.05,0.1"]
    launched = [MPIEXEC, "--oversubscribe", "-np", "2", EXE, "sweep"] + case + vary + [
        "--threads", "2", "--out", str(tmp_path / "launched")]
    result = subprocess.run(launched, env=ENV, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "2 MPI processes of 1 thread each" in result.stderr
    spawned = [EXE, "sweep"] + case + vary + ["--processes", "2", "--threads", "2", "--out",
                                              str(tmp_path / "spawned")]
    result = subprocess.run(spawned, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    for value in ("0.05", "0.1"):
        run = f"case.end_time_{value}"
        s = summary(tmp_path / "launched" / run)
        assert s["processes"] == 2 and s["status"] == "completed"
        assert ((tmp_path / "launched" / run / "timeseries.csv").read_bytes() ==
                (tmp_path / "spawned" / run / "timeseries.csv").read_bytes())
    table = (tmp_path / "launched" / "sweep.csv").read_text().splitlines()
    assert len(table) == 3 and all(",completed," in row for row in table[1:])
    result = granmps(["converge"] + case + ["--set", "case.end_time=0.05", "--levels", "2",
                                            "--out", str(tmp_path / "converge")], processes=2)
    for level in (0, 1):
        assert summary(tmp_path / "converge" / f"level_{level}")["processes"] == 2
    assert (tmp_path / "converge" / "converge.csv").exists()
    # A command that would write the same files in every process is refused, and a failure of
    # process 0's command (an existing directory) ends the launch with its exit status.
    refused = subprocess.run([MPIEXEC, "--oversubscribe", "-np", "2", EXE, "render",
                              str(tmp_path / "converge" / "level_0")], env=ENV,
                             capture_output=True, text=True, timeout=600)
    assert refused.returncode == 1 and "run this command without mpirun" in refused.stderr
    again = granmps(["sweep"] + case + vary + ["--out", str(tmp_path / "launched")], processes=2,
                    check=False)
    assert again.returncode == 4 and "pass --force" in again.stderr


def test_bench_under_mpirun_runs_each_record_on_its_processes(tmp_path):
    # `mpirun -np 2 granmps bench`: every record's run takes both processes; the memory is the
    # sum of their peaks.
    out = tmp_path / "bench.json"
    result = granmps(["bench", "--quick", "--only", "channel3d", "--repeat", "1", "--json",
                      str(out)], processes=2)
    assert "every run on the 2 MPI processes of this launch" in result.stdout
    records = json.loads(out.read_text())["records"]
    assert [r["case"] for r in records] == ["channel3d_N1e4"]
    r = records[0]
    assert r["processes"] == 2 and r["threads"] == 1
    assert r["material_particle_steps_per_second"] > 0.0
    # Two processes each hold the case, the libraries and their share: more than 20 MB, less
    # than the 2 GB that a leak or a runaway would take.
    assert 2e7 < r["peak_memory_bytes"] < 2e9, r["peak_memory_bytes"]


def test_validate_under_mpirun_runs_each_case_on_its_processes(tmp_path):
    # `mpirun -np 2 granmps validate`: scripts/validate.py asks granmps for each run over a
    # socket, and the run takes both processes. The whole table takes tens of minutes (measured
    # in docs/scaling.md); here its first case, the hydrostatic tank, must complete on two
    # processes, then the launch is stopped.
    env = dict(ENV, GRANMPS_VALIDATION_DIR=str(tmp_path))
    command = [MPIEXEC, "--oversubscribe", "-np", "2", EXE, "validate", "--quick"]
    launch = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    first = tmp_path / "validation_quick_2_processes" / "hydrostatic" / "summary.json"
    deadline = time.time() + 300
    while not first.exists() and time.time() < deadline and launch.poll() is None:
        time.sleep(0.2)
    launch.terminate()
    _, err = launch.communicate(timeout=120)
    assert first.exists(), err
    s = json.loads(first.read_text())
    assert s["processes"] == 2 and s["status"] == "completed"
    assert "running hydrostatic.toml (quick: twice the spacing) on 2 processes" in err


def test_dambreak_front_as_on_one_process(tmp_path):
    granmps(["run"] + DAMBREAK + ["--out", str(tmp_path / "one")])
    granmps(["run"] + DAMBREAK + ["--out", str(tmp_path / "two")], processes=2)
    one, two = series(tmp_path / "one"), series(tmp_path / "two")
    for t, bar in ((0.05, 1e-4), (0.1, 0.01), (0.2, 0.04), (0.25, 0.04)):
        a = min(one, key=lambda r: abs(r["t_s"] - t))
        b = min(two, key=lambda r: abs(r["t_s"] - t))
        assert relative(a["front_m"], b["front_m"]) < bar, (t, a["front_m"], b["front_m"])


def test_channel3d_as_on_one_process(tmp_path):
    # The 3D channel between Coulomb side walls, coarse (5 across L0, 300 grains): measured 0.06%
    # apart in the runout and 4e-6 in the final height; the bars are the realisations' spread.
    case = [str(SOURCE / "cases/channel3d_a1.25.toml"), "--set", "numerics.spacing=1e-2"]
    granmps(["run"] + case + ["--out", str(tmp_path / "one")])
    granmps(["run"] + case + ["--out", str(tmp_path / "two")], processes=2)
    a, b = summary(tmp_path / "one"), summary(tmp_path / "two")
    for name in ("final_height_over_L0", "runout", "height_mid_m", "front_wall_m"):
        assert relative(a[name], b[name]) < SPREAD, (name, a[name], b[name])


def test_the_split_follows_the_spreading_column(tmp_path):
    # Through the a = 5 collapse (10 across) the particles spread fivefold along x: the moves to
    # the boxes and the new splits keep the largest process's material within 15% of the mean
    # at every time-series row (issue #26; measured 4.4%, 4.7% at 20 across).
    case = [str(SOURCE / "cases/column_a5.toml"), "--set", "numerics.spacing=5e-3"]
    granmps(["run"] + case + ["--out", str(tmp_path / "a5")], processes=2)
    lines = (tmp_path / "a5" / "balance.csv").read_text().splitlines()
    names = lines[0].split(",")
    rows = [dict(zip(names, map(float, line.split(",")))) for line in lines[1:]]
    assert rows[-1]["t_s"] == pytest.approx(summary(tmp_path / "a5")["simulated_seconds"])
    assert max(r["material_largest_over_mean"] for r in rows) < 1.15
    assert rows[-1]["splits"] > 1  # split again as it spread


def test_bench_measures_the_scaling_from_one_process(tmp_path):
    # `granmps bench --case` under mpirun: the step on 1 and on 2 processes, one record each,
    # every material particle on some process.
    out = tmp_path / "scaling.json"
    result = granmps(["bench", "--case", str(SOURCE / "cases/column_a1.25.toml"), "--set",
                      "numerics.spacing=5e-3", "--steps", "2", "--warmup", "1", "--json",
                      str(out)], processes=2)
    assert "2 processes x 1 thread" in result.stdout
    records = json.loads(out.read_text())["scaling"]
    assert [r["processes"] for r in records] == [1, 2]
    for r in records:
        assert r["material_particle_steps_per_second"] > 0.0
        assert len(r["per_process"]) == r["processes"]
        assert sum(q["material_particles"] for q in r["per_process"]) == r["material_particles"]
    assert records[0]["speed_up"] == 1.0


def test_checkpoint_restarts_on_another_number_of_processes(tmp_path, column_runs):
    whole = summary(column_runs / "one")
    half = ["--set", "case.end_time=0.4"]
    for first, then in ((2, 1), (1, 2)):
        run_dir = tmp_path / f"from{first}"
        granmps(["run"] + COLUMN + half + ["--out", str(run_dir)], processes=first)
        assert summary(run_dir)["simulated_seconds"] == pytest.approx(0.4)
        granmps(["run", "--restart", str(run_dir), "--set", "case.end_time=0.8"], processes=then)
        s = summary(run_dir)
        assert s["simulated_seconds"] == pytest.approx(0.8)
        assert s["frames"] == whole["frames"]
        # The time series continues the first part's rows: one row per step, none twice.
        rows = series(run_dir)
        assert all(b["t_s"] > a["t_s"] for a, b in zip(rows, rows[1:]))
        # Issue #26: within 0.5% of the uninterrupted run on the first part's processes. The
        # restart is exact; what follows sums in another order, at t* = 5, as the deposit
        # stops, so the roundoff has little flow left to grow in (measured at 40 across, the
        # shipped spacing: 0.01% in the runout, 0.00% in H_inf and the stop time).
        uninterrupted = summary(column_runs / ("two" if first == 2 else "one"))
        for name in ("final_height_over_L0", "runout", "stop_time_star"):
            assert relative(s[name], uninterrupted[name]) < 0.005, (name, s[name],
                                                                      uninterrupted[name])


def test_a_killed_process_stops_the_launch_and_the_checkpoint_continues(tmp_path):
    run_dir = tmp_path / "killed"
    command = [MPIEXEC, "--oversubscribe", "-np", "2", EXE, "run"] + COLUMN + [
        "--set", "output.checkpoint_every=100", "--out", str(run_dir), "--threads", "1",
        "--quiet"]
    launch = subprocess.Popen(command, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    checkpoint = run_dir / "checkpoint.bin"
    deadline = time.time() + 120
    while not checkpoint.exists() and time.time() < deadline:
        time.sleep(0.2)
    assert checkpoint.exists()
    # One of the two granmps processes, killed as an out-of-memory killer or a node loss would.
    pids = subprocess.run(["pgrep", "-P", str(launch.pid), "-f", EXE], capture_output=True,
                          text=True).stdout.split()
    assert pids, "no granmps process under mpiexec"
    os.kill(int(pids[-1]), signal.SIGKILL)
    _, err = launch.communicate(timeout=120)
    assert launch.returncode != 0
    assert "signal 9" in err or "Killed" in err, err
    assert not (run_dir / "summary.json").exists()
    stopped_at = last_row_time(run_dir)
    assert 0.0 < stopped_at < 0.8
    granmps(["run", "--restart", str(run_dir)], processes=2)
    s = summary(run_dir)
    assert s["status"] == "completed" and s["simulated_seconds"] == pytest.approx(0.8)


def last_row_time(run_dir):
    # Where the killed run had come to: its time series' last row (rows flush per step).
    rows = series(run_dir)
    return rows[-1]["t_s"] if rows else 0.0
