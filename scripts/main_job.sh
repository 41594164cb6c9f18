#!/usr/bin/env bash
# The main job: installs what it needs, builds, runs the a = 1.25 granular column collapse and
# draws its pictures and plots into runs/column_a1.25.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh --with-movie
cmake --preset release >/dev/null
cmake --build --preset release -j2
scripts/install_python_path.sh build/release  # plain `python3 -c "import granmps"` (docs/python.md)
run=runs/column_a1.25
./build/release/granmps run cases/column_a1.25.toml --out "$run" --force
./build/release/granmps render "$run" --field speed
./build/release/granmps render "$run" --field pressure
./build/release/granmps render "$run" --field tau_xy
./build/release/granmps render "$run" --field regime
./build/release/granmps plot "$run"
./build/release/granmps regimes "$run" --t-star 1,2,3
echo "granmps: results in $run (summary.json, timeseries.csv, regimes.csv, frames.pvd, grid.pvd,"
echo "  pictures/, plots/)"
