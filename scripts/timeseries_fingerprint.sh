#!/usr/bin/env bash
# Fingerprints of the time series that a structural change must leave byte for byte the same:
# cases/bench/column_5k.toml to 0.2 s and the 1.1e5-particle dam break (l0 = 1/235 m) to 20
# steps, each on 1 and 2 threads. Prints one "sha256  run" line per run.
#   scripts/timeseries_fingerprint.sh [GRANMPS_EXE] > before.txt   (then again, and diff)
set -euo pipefail
cd "$(dirname "$0")/.."
exe="${1:-build/release/granmps}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
l0=$(python3 -c 'print(repr(1/235))')
end=$(python3 -c 'import math; print(f"{20*0.025*math.sqrt((1/235)/9.81):.6g}")')
for threads in 1 2; do
  "$exe" run cases/bench/column_5k.toml --out "$out/column_t$threads" --threads "$threads" \
    --quiet --set case.end_time=0.2 --set output.checkpoint_wall_interval=0 >/dev/null
  "$exe" run cases/bench/dambreak_21k.toml --out "$out/dambreak_t$threads" --threads "$threads" \
    --quiet --set numerics.spacing="$l0" --set case.end_time="$end" --set output.interval="$end" \
    --set output.vtu=false --set output.checkpoint_wall_interval=0 >/dev/null
done
for run in column_t1 column_t2 dambreak_t1 dambreak_t2; do
  echo "$(sha256sum < "$out/$run/timeseries.csv" | cut -c1-16)  $run ($(wc -l < "$out/$run/timeseries.csv") rows)"
done
