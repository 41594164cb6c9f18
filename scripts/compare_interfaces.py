#!/usr/bin/env python3
"""The static-flowing interface of one case at two spacings, compared frame by frame.

  compare_interfaces.py COARSE FINE

COARSE and FINE are each a run directory or an ensemble: a sweep directory whose run
directories are realisations of one flow (`granmps sweep CASE --set numerics.position_jitter=1e-5
--vary numerics.jitter_seed=1,2,...`, docs/method.md, Regimes). For each frame time present in
both (interface/interface_*.csv, written by `granmps run` for a mu(I) material), each run's
y_i(x) is averaged onto the coarse run's bins (one coarse spacing wide), the realisations of a
side are averaged bin by bin, and the difference FINE - COARSE is printed in coarse spacings l0
(summary.json's spacing_m): its mean, mean absolute value, RMS and largest absolute value over
the bins where either side has a static layer, and, for ensembles, the RMS over those bins of
the standard error of the difference (from the realisations' spread on each side). Needs only
the Python standard library.
"""

import csv
import json
import math
import sys
from pathlib import Path


def fail(message):
    sys.exit(f"compare_interfaces.py: {message}")


def frames(run):
    out = {}
    for path in sorted((run / "interface").glob("interface_*.csv")):
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        if rows:
            out[round(float(rows[0]["t_s"]), 9)] = [
                (float(r["x_m"]), float(r["y_interface_m"])) for r in rows]
    if not out:
        fail(f"{run}: no interface/interface_*.csv with rows")
    return out


def spacing(run):
    try:
        return float(json.loads((run / "summary.json").read_text())["spacing_m"])
    except (OSError, KeyError, ValueError) as e:
        fail(f"{run / 'summary.json'}: {e}")


def runs_of(path):
    """The run directory itself, or the run directories of a sweep directory."""
    if (path / "summary.json").is_file():
        return [path]
    runs = sorted(p for p in path.iterdir() if (p / "summary.json").is_file())
    if not runs:
        fail(f"{path}: neither a run directory nor a sweep of them (no summary.json)")
    return runs


def binned(rows, l0):
    """A run's y_i averaged over the bins one coarse spacing wide: {bin: y}."""
    bins = {}
    for x, y in rows:
        bins.setdefault(math.floor(x / l0), []).append(y)
    return {k: sum(v) / len(v) for k, v in bins.items()}


def ensemble(runs, l0):
    """{t: {bin: (mean y over the realisations with the bin, its standard error)}}."""
    per_run = [frames(r) for r in runs]
    times = set.intersection(*(set(f) for f in per_run))
    out = {}
    for t in times:
        values = {}
        for f in per_run:
            for k, y in binned(f[t], l0).items():
                values.setdefault(k, []).append(y)
        out[t] = {}
        for k, ys in values.items():
            n = len(ys)
            mean = sum(ys) / n
            var = sum((y - mean) ** 2 for y in ys) / (n - 1) if n > 1 else 0.0
            out[t][k] = (mean, math.sqrt(var / n))
    return out


def main():
    if len(sys.argv) != 3:
        fail("usage: compare_interfaces.py COARSE FINE (each a run or a sweep of realisations)")
    coarse_runs, fine_runs = runs_of(Path(sys.argv[1])), runs_of(Path(sys.argv[2]))
    l0 = spacing(coarse_runs[0])
    a, b = ensemble(coarse_runs, l0), ensemble(fine_runs, l0)
    print(f"interface y_i(x): {sys.argv[2]} ({len(fine_runs)} runs) against {sys.argv[1]} "
          f"({len(coarse_runs)} runs), in coarse spacings l0 = {l0:g} m")
    print(f"{'t_s':>8} {'bins':>5} {'mean':>7} {'mean|d|':>8} {'rms':>7} {'max|d|':>7} "
          f"{'se':>6}")
    for t in sorted(set(a) & set(b)):
        d, se = [], []
        for k, (y, se_a) in a[t].items():
            if k in b[t]:
                yf, se_b = b[t][k]
                if y > 0.0 or yf > 0.0:
                    d.append((yf - y) / l0)
                    se.append(math.hypot(se_a, se_b) / l0)
        if not d:
            continue
        mean = sum(d) / len(d)
        rms = math.sqrt(sum(v * v for v in d) / len(d))
        se_rms = math.sqrt(sum(v * v for v in se) / len(se))
        print(f"{t:8.4f} {len(d):5d} {mean:7.2f} {sum(abs(v) for v in d) / len(d):8.2f} "
              f"{rms:7.2f} {max(abs(v) for v in d):7.2f} {se_rms:6.2f}")


if __name__ == "__main__":
    main()
