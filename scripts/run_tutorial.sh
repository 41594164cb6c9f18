#!/usr/bin/env bash
# Runs every command of the sh blocks of docs/tutorial.md, as written and in order, from the
# repository root; stops at the first that fails. Then checks that the files the tutorial
# promises exist.
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t commands < <(awk '/^```sh$/ {in_block = 1; next} /^```$/ {in_block = 0} in_block' docs/tutorial.md)
for c in "${commands[@]}"; do
  echo "+ $c" >&2
  bash -c "$c" >/tmp/granmps_tutorial_step.log 2>&1 || {
    cat /tmp/granmps_tutorial_step.log >&2
    echo "tutorial command failed: $c" >&2
    exit 1
  }
done
for f in runs/tutorial_a5/summary.json runs/tutorial_a5/frames.pvd runs/tutorial_a5/plots/front_height.png \
         runs/tutorial_sweep/sweep.csv runs/tutorial_sweep/sweep.png \
         runs/tutorial_mpi_sweep/sweep.csv; do
  [ -s "$f" ] || { echo "tutorial: $f is missing" >&2; exit 1; }
done
ls runs/tutorial_a5/pictures/speed_*.png runs/tutorial_a5/pictures/regime_*.png >/dev/null
for f in regimes_time.png interface.png; do
  [ -s "runs/tutorial_a5/plots/$f" ] || { echo "tutorial: runs/tutorial_a5/plots/$f is missing" >&2; exit 1; }
done
for f in sections_u.png sections_tau.png lines_tau.png surface.png; do
  [ -s "runs/tutorial_a5/python_figures/$f" ] || { echo "tutorial: runs/tutorial_a5/python_figures/$f is missing" >&2; exit 1; }
done
grep -q '"processes": 2' runs/tutorial_mpi_sweep/column.aspect_ratio_1/summary.json ||
  { echo "tutorial: the sweep under mpirun did not run on 2 processes" >&2; exit 1; }
[ -s runs/tutorial_py/summary.json ] || { echo "tutorial: runs/tutorial_py/summary.json is missing" >&2; exit 1; }
for d in tutorial_channel3d tutorial_cylinder; do
  [ -s "runs/$d/summary.json" ] || { echo "tutorial: runs/$d/summary.json is missing" >&2; exit 1; }
  ls "runs/$d"/pictures/height_top_*.png >/dev/null
done
ls runs/tutorial_mpi/frames/frame_00000.pvtu runs/tutorial_mpi/balance.csv >/dev/null
[ -s runs/tutorial_ensemble_fine/ensemble.csv ] || { echo "tutorial: runs/tutorial_ensemble_fine/ensemble.csv is missing" >&2; exit 1; }
[ -s runs/tutorial_ensemble/ensemble.csv ] || { echo "tutorial: runs/tutorial_ensemble/ensemble.csv is missing" >&2; exit 1; }
echo "tutorial: ${#commands[@]} commands ran as written" >&2
