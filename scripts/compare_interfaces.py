#!/usr/bin/env python3
"""The static-flowing interface of two runs of one case at two spacings, compared frame by frame.

  compare_interfaces.py COARSE_RUN FINE_RUN

For each frame time present in both (interface/interface_*.csv, written by `granmps run` for a
mu(I) material), the fine run's y_i(x) is averaged onto the coarse run's bins (one coarse spacing
wide) and the difference printed in coarse spacings l0 (summary.json's spacing_m): its mean,
mean absolute value, RMS and largest absolute value over the bins where either run has a static
layer. Needs only the Python standard library.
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


def main():
    if len(sys.argv) != 3:
        fail("usage: compare_interfaces.py COARSE_RUN FINE_RUN")
    coarse, fine = Path(sys.argv[1]), Path(sys.argv[2])
    l0 = spacing(coarse)
    a, b = frames(coarse), frames(fine)
    print(f"interface y_i(x): {fine} against {coarse}, in coarse spacings l0 = {l0:g} m")
    print(f"{'t_s':>8} {'bins':>5} {'mean':>7} {'mean|d|':>8} {'rms':>7} {'max|d|':>7}")
    for t in sorted(set(a) & set(b)):
        fine_bins = {}
        for x, y in b[t]:
            fine_bins.setdefault(math.floor(x / l0), []).append(y)
        d = []
        for x, y in a[t]:
            ys = fine_bins.get(math.floor(x / l0))
            if ys:
                yf = sum(ys) / len(ys)
                if y > 0.0 or yf > 0.0:
                    d.append((yf - y) / l0)
        if not d:
            continue
        mean = sum(d) / len(d)
        rms = math.sqrt(sum(v * v for v in d) / len(d))
        print(f"{t:8.4f} {len(d):5d} {mean:7.2f} {sum(abs(v) for v in d) / len(d):8.2f} "
              f"{rms:7.2f} {max(abs(v) for v in d):7.2f}")


if __name__ == "__main__":
    main()
