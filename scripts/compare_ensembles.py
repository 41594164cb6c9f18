#!/usr/bin/env python3
"""Two ensembles of realisations of one flow, compared: each the runs of a sweep over a seed.

  compare_ensembles.py SWEEP_A SWEEP_B [--times T1,T2,...]

A sweep directory holds one run directory per realisation (`granmps sweep CASE --set
numerics.position_jitter=1e-5 --vary numerics.jitter_seed=1,2,...`, docs/method.md, Distributed
runs), for example one sweep on one process and one with `--processes 2`. For each ensemble the
script prints the mean, the standard deviation over realisations and the standard error of the
mean of the final front x_f/L0 and height/L0 (L0: a column's length, a tank case's column width),
the runout (L_inf - L0)/L0 and the stop time t* where the summary gives them, and the front
x_f/L0 at the times t* given (default 1, 2, 3, 5, 10; t* as timeseries.csv's t_star), then the relative
difference of the two means and its standard error, and the time mean over the front histories
of |mean x_f,B - mean x_f,A| / mean x_f,A. Needs only the Python standard library.
"""

import csv
import json
import math
import sys
from pathlib import Path


def fail(message):
    sys.exit(f"compare_ensembles.py: {message}")


def realisations(sweep):
    runs = []
    for run in sorted(p for p in sweep.iterdir() if (p / "summary.json").is_file()):
        summary = json.loads((run / "summary.json").read_text())
        if summary.get("status") != "completed":
            fail(f"{run}: status {summary.get('status')!r}, not completed")
        with open(run / "timeseries.csv", newline="") as f:
            rows = [(float(r["t_star"]), float(r["front_m"])) for r in csv.DictReader(f)]
        runs.append((summary, rows))
    if len(runs) < 2:
        fail(f"{sweep}: {len(runs)} completed run directories; an ensemble needs at least 2")
    return runs


def front_at(rows, t):
    for (t0, x0), (t1, x1) in zip(rows, rows[1:]):
        if t1 >= t:
            return x0 + (x1 - x0) * (t - t0) / (t1 - t0) if t1 > t0 else x1
    return float("nan")


def stats(values):
    """Mean, standard deviation and standard error; NaN where fewer than 2 values (a run that
    did not stop has no stop time)."""
    values = [v for v in values if v is not None and not math.isnan(v)]
    n = len(values)
    if n < 2:
        return (float("nan"),) * 3
    mean = sum(values) / n
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    return mean, std, std / math.sqrt(n)


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    times = [1.0, 2.0, 3.0, 5.0, 10.0]
    if "--times" in argv:
        i = argv.index("--times")
        if i + 1 >= len(argv):
            fail("--times needs a list: --times 1,2,3")
        times = [float(t) for t in argv[i + 1].split(",")]
        args = [a for a in args if a != argv[i + 1]]
    if len(args) != 2:
        fail("usage: compare_ensembles.py SWEEP_A SWEEP_B [--times T1,T2,...]")
    ensembles = [realisations(Path(a)) for a in args]
    first = ensembles[0][0][0]
    length = first.get("L0_m", first.get("column_width_m"))  # a column's L0, a tank's width

    def figures(runs):
        out = {"final front x_f / L0": [s["front_m"] / length for s, _ in runs],
               "final height / L0": [s["height_m"] / length for s, _ in runs]}
        for name in ("runout", "stop_time_star"):
            if name in first:
                out[name] = [s.get(name) for s, _ in runs]
        for t in times:
            out[f"front at t* = {t:g} (L0)"] = [front_at(rows, t) / length for _, rows in runs]
        return out

    a, b = (figures(e) for e in ensembles)
    print(f"A: {args[0]} ({len(ensembles[0])} realisations); B: {args[1]} "
          f"({len(ensembles[1])} realisations)")
    print(f"{'figure':>28} {'mean A':>9} {'std A':>8} {'s.e. A':>8} {'mean B':>9} {'std B':>8} "
          f"{'s.e. B':>8} {'B/A - 1':>9} {'s.e.':>8}")
    for name in a:
        ma, sa, ea = stats(a[name])
        mb, sb, eb = stats(b[name])
        diff = mb / ma - 1.0
        err = math.hypot(ea, eb) / abs(ma)
        print(f"{name:>28} {ma:9.4f} {sa:8.4f} {ea:8.4f} {mb:9.4f} {sb:8.4f} {eb:8.4f} "
              f"{100 * diff:+8.2f}% {100 * err:7.2f}%")

    # The front histories: the mean over each ensemble at every row time of A's first run.
    grid = [t for t, _ in ensembles[0][0][1]]
    end = min(min(rows[-1][0] for _, rows in e) for e in ensembles)
    grid = [t for t in grid if 0.0 < t <= end]
    mean_a = [sum(front_at(r, t) for _, r in ensembles[0]) / len(ensembles[0]) for t in grid]
    mean_b = [sum(front_at(r, t) for _, r in ensembles[1]) / len(ensembles[1]) for t in grid]
    l1 = sum(abs(y - x) / x for x, y in zip(mean_a, mean_b)) / len(grid)
    worst = max(abs(y - x) / x for x, y in zip(mean_a, mean_b))
    print(f"front history, t* in (0, {end:.3g}]: time mean of |mean B - mean A| / mean A = "
          f"{100 * l1:.2f}%, largest {100 * worst:.2f}%")
    print("runout = (L_inf - L0)/L0; lengths in L0; t* as timeseries.csv's t_star; std over the "
          "realisations; s.e. = std / sqrt(n), of the mean; the last s.e. is that of B/A - 1.")


if __name__ == "__main__":
    main(sys.argv[1:])
