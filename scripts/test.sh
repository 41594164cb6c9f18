#!/usr/bin/env bash
# The test command: installs the Debian 12 packages, builds the release preset and runs the whole
# suite; then the unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer, and the
# case parser under libFuzzer for a bounded time (FUZZ_SECONDS, default 60), and the commands of
# docs/tutorial.md as written.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
scripts/check_layers.sh
cmake --preset release
cmake --build --preset release -j2
scripts/install_python_path.sh build/release  # plain `python3 -c "import granmps"` (docs/python.md)
ctest --preset release --output-on-failure -j2

# Sanitizers: the unit tests, without the whole-simulation runs (10-20x slower under ASan; the
# release build above runs them). The solver tests that use hypre's AMG initialise Open MPI,
# whose plugins keep allocations until exit (unloaded, so unsymbolisable for suppressions): those
# run with leak detection off, everything else with it on.
cmake --preset asan
cmake --build --preset asan -j2
whole_runs='*Validation*:Reliability.*:Retry.Absurd*:Retry.StepThat*:Commands.Sweep*:Commands.ConvergeWrites*'
uses_mpi='*Ppe.Every*:*Ppe.WarmStart*:*Ppe.Prepared*'
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 OMP_NUM_THREADS=2
ASAN_OPTIONS=detect_leaks=1 build/asan/granmps_tests --gtest_brief=1 \
  --gtest_filter="-$whole_runs:$uses_mpi"
ASAN_OPTIONS=detect_leaks=0 build/asan/granmps_tests --gtest_brief=1 --gtest_filter="$uses_mpi"

scripts/fuzz.sh

# The tutorial, as written (docs/tutorial.md).
scripts/run_tutorial.sh
