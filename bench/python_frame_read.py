#!/usr/bin/env python3
"""Reading a frame from Python against the command's reader (issue #27: at most 2x).

    python3 bench/python_frame_read.py [--particles 1e6] [--repeat 5] [--dir /tmp/granmps_read]

Makes a frame of about --particles material particles (the a = 1.25 column at the spacing that
gives them, stopped after its first step), then reads it in alternating rounds: granmps's C++
reader alone (read_vtu, timed inside the extension, no Python object made) and
granmps.Run(dir).frame(0) with its numpy arrays. Prints the median wall seconds of each, their
ratio and the bytes of the file. The machine is shared and noisy: alternating rounds, medians."""

import argparse
import math
import os
import statistics
import time

import granmps

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--particles", type=float, default=1e6)
parser.add_argument("--repeat", type=int, default=5)
parser.add_argument("--dir", default="/tmp/granmps_read")
args = parser.parse_args()

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
case = os.path.join(root, "cases", "column_a1.25.toml")
checked = granmps.check(case)
spacing = checked.value("numerics.spacing") * math.sqrt(checked.material_particles /
                                                        args.particles)
run_dir = os.path.join(args.dir, "run")
summary = os.path.join(run_dir, "summary.json")
if not os.path.exists(summary) or granmps.Run(run_dir).summary["spacing_m"] != spacing:
    granmps.run(case, out=run_dir, force=True, quiet=True, progress=lambda r: False,
                set={"numerics.spacing": spacing, "grid.write": False})
run = granmps.Run(run_dir)
frame_file = os.path.join(run_dir, "frames", sorted(os.listdir(os.path.join(run_dir, "frames")))[0])
cpp, python = [], []
for _ in range(args.repeat):
    cpp.append(granmps._core.time_read_vtu(frame_file))
    t0 = time.perf_counter()
    f = granmps.Run(run_dir).frame(0)
    python.append(time.perf_counter() - t0)
    del f
c, p = statistics.median(cpp), statistics.median(python)
print(f"frame: {frame_file} ({os.path.getsize(frame_file) / 1e6:.1f} MB, "
      f"{run.summary['fluid_particles']} material particles, {run.summary['particles']} in all)")
print(f"C++ reader (read_vtu):        median {c:.3f} s over {args.repeat} (all: "
      f"{', '.join(f'{x:.3f}' for x in cpp)})")
print(f"granmps.Run(dir).frame(0):    median {p:.3f} s (all: "
      f"{', '.join(f'{x:.3f}' for x in python)})")
print(f"ratio Python / C++: {p / c:.2f} (bar: at most 2)")
