"""examples/collapse_figures.py, run as a user runs it."""

import os
import subprocess
import sys
from pathlib import Path

import granmps

ROOT = Path(os.environ.get("GRANMPS_SOURCE_DIR") or Path(__file__).resolve().parents[2])
FIGURES = ["sections_u.png", "sections_v.png", "sections_tau.png", "lines_tau.png",
           "surface.png"]


# Guards the example against the module's API drifting under it: the example runs the column case
# itself (coarse, to t* = 1.25 so that the first profile time t* = 1 is written and t* = 2, 3 are
# not), then draws all five figures; a renamed field, column or key, or a missing profile time
# that is not skipped, fails it. Takes a few seconds on one thread.
def test_collapse_figures_runs_the_case_and_writes_every_figure(tmp_path):
    run_dir = tmp_path / "run"
    figures = tmp_path / "figures"
    cmd = [sys.executable, str(ROOT / "examples" / "collapse_figures.py"),
           "--case", str(ROOT / "cases" / "column_a1.25.toml"), "--out-run", str(run_dir),
           "--set", "numerics.spacing=0.004", "--set", "case.end_time=0.1",
           "--set", "grid.write=false", "--threads", "1", "--figures", str(figures)]
    p = subprocess.run(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, timeout=300)
    assert p.returncode == 0, f"exit {p.returncode}\nstdout:\n{p.stdout}\nstderr:\n{p.stderr}"
    assert granmps.Run(run_dir).summary["status"] == "completed"
    for name in FIGURES:
        png = figures / name
        assert png.is_file(), f"{png} not written\nstdout:\n{p.stdout}"
        assert png.stat().st_size > 5000, f"{png}: {png.stat().st_size} bytes"
        assert str(png) in p.stdout, f"{png} not printed"
    # t* = 2 and 3 lie past the end of this run: skipped with a note, not an error.
    assert "no profiles at t* = 2" in p.stdout and "no profiles at t* = 3" in p.stdout
