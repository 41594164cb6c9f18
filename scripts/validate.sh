#!/usr/bin/env bash
# Full-resolution validation with a table of result against reference (tens of minutes).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j2
build/release/granmps validate "$@"
