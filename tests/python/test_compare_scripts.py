"""scripts/compare_interfaces.py on hand-made run directories: a single run against a single run,
and two ensembles (sweep directories), whose figures are worked out here by hand."""

import json
import math
import subprocess
import sys

from conftest import SOURCE

SCRIPT = SOURCE / "scripts" / "compare_interfaces.py"
L0 = 0.01  # m, the coarse spacing of the made-up runs


def make_run(path, spacing, frames):
    """A run directory with summary.json and interface/interface_K.csv for {t: [(x, y_i)]}."""
    (path / "interface").mkdir(parents=True)
    (path / "summary.json").write_text(json.dumps({"spacing_m": spacing, "status": "completed"}))
    for k, (t, rows) in enumerate(sorted(frames.items())):
        lines = ["t_s,t_star,x_m,x_over_L0,h_m,y_interface_m,flowing_thickness_m"]
        lines += [f"{t},0,{x},0,0.1,{y},0" for x, y in rows]
        (path / "interface" / f"interface_{k:05d}.csv").write_text("\n".join(lines) + "\n")


def table(coarse, fine):
    p = subprocess.run([sys.executable, str(SCRIPT), str(coarse), str(fine)], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    rows = {}
    for line in p.stdout.splitlines()[2:]:
        t, bins, mean, mean_abs, rms, largest, se = line.split()
        rows[float(t)] = (int(bins), float(mean), float(mean_abs), float(rms), float(largest),
                          float(se))
    return rows


def test_single_runs_difference_in_coarse_spacings(tmp_path):
    # Coarse bins at x = 0.005 and 0.015 m; the fine run (spacing L0/2) has two points in each,
    # whose means are 0.025 and 0.04 m: differences +0.5 and -1.0 l0.
    make_run(tmp_path / "c", L0, {0.1: [(0.005, 0.02), (0.015, 0.05)]})
    make_run(tmp_path / "f", L0 / 2, {0.1: [(0.0025, 0.02), (0.0075, 0.03), (0.0125, 0.04),
                                            (0.0175, 0.04)]})
    bins, mean, mean_abs, rms, largest, se = table(tmp_path / "c", tmp_path / "f")[0.1]
    assert bins == 2
    assert math.isclose(mean, -0.25) and math.isclose(mean_abs, 0.75)
    assert math.isclose(rms, round(math.sqrt((0.25 + 1.0) / 2), 2)) and largest == 1.0
    assert se == 0.0  # one run a side: no spread


def test_ensembles_are_averaged_bin_by_bin_with_their_standard_error(tmp_path):
    # Two realisations a side in one bin: coarse y = 0.02, 0.04 (mean 0.03, s.e. 0.01), fine
    # y = 0.05, 0.05 (mean 0.05, s.e. 0): difference +2 l0, its s.e. 1 l0.
    for k, y in enumerate((0.02, 0.04)):
        make_run(tmp_path / "coarse" / f"seed_{k}", L0, {0.2: [(0.005, y)]})
    for k in range(2):
        make_run(tmp_path / "fine" / f"seed_{k}", L0 / 2, {0.2: [(0.0025, 0.05), (0.0075, 0.05)]})
    bins, mean, mean_abs, rms, largest, se = table(tmp_path / "coarse", tmp_path / "fine")[0.2]
    assert (bins, mean, mean_abs, rms, largest, se) == (1, 2.0, 2.0, 2.0, 2.0, 1.0)
