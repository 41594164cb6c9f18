#!/usr/bin/env bash
# Fuzzes the case-file parser for a bounded time (default 60 s; FUZZ_SECONDS overrides), starting
# from the shipped cases and the malformed-case suite. Prints libFuzzer's totals (executions and
# executions per second); exits non-zero on a crash, leaving the input in build/fuzz/crash-*.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${FUZZ_SECONDS:-60}"
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
corpus=build/fuzz/corpus
rm -rf "$corpus" && mkdir -p "$corpus"
cp cases/*.toml cases/bench/*.toml tests/bad_cases/*.toml "$corpus"/
cd build/fuzz
# -rss_limit_mb: the parser must not balloon; -max_len: case files are small.
./fuzz_case_parser -max_total_time="$seconds" -max_len=8192 -rss_limit_mb=1024 -print_final_stats=1 \
  corpus 2>fuzz.log || { tail -40 fuzz.log >&2; echo "fuzz: the parser crashed (input in build/fuzz/crash-*)" >&2; exit 1; }
grep -E "^#[0-9]+.*DONE|stat::number_of_executed_units|stat::average_exec_per_sec|stat::peak_rss_mb" fuzz.log
