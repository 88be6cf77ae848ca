#!/usr/bin/env bash
# `make bench`: every Google Benchmark program under BUILD/bench, detect end to end, the peer
# comparisons, then the soak run (scripts/soak.sh; SOAK_FRAMES=2000 shortens it).
set -euo pipefail
build=${1:-build}
shopt -s nullglob
for b in "$build"/bench/bench_*; do
  echo "== $(basename "$b")"
  "$b" --benchmark_counters_tabular=true
done
bash "$(dirname "$0")/bench_end_to_end.sh" "$build"
bash "$(dirname "$0")/eval_tracking.sh" "$build"
bash "$(dirname "$0")/eval_detection.sh" "$build"
bash "$(dirname "$0")/soak.sh" "$build"
