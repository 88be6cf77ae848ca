#!/usr/bin/env bash
# Runs every fuzz target of BUILD for SECONDS each (`make fuzz`): seeds made by make_seeds from
# the shared data, a corpus per target kept in BUILD/corpus/ (it grows from run to run), and any
# crash, hang, leak or sanitizer report saved under BUILD/findings/. Exit status 1 when a target
# found something. Usage: fuzz/run.sh BUILD SECONDS DATA [TARGET...]; no TARGET: every target
# BUILD has (a build with SEGCAT_FUZZ_PIPELINE=OFF has no config and frames_jsonl).
# FUZZ_DEADLINE=EPOCH_SECONDS (CI's time box, .ci/run): a target starts only if its SECONDS and
# 5 s to spare fit before the deadline; the ones that do not are listed, and are not a failure.
set -euo pipefail
build=$1 seconds=$2 data=$3
shift 3
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for t in pcd tum trajectory seven_scenes pattern intrinsics config template_store frames_jsonl \
           sfv_stream; do
    if [ -x "$build/fuzz_$t" ]; then targets+=("$t"); fi
  done
fi
for t in "${targets[@]}"; do
  if [ ! -x "$build/fuzz_$t" ]; then
    echo "fuzz: $build/fuzz_$t is not built" >&2
    exit 1
  fi
done
if [ ! -d "$data" ]; then
  echo "fuzz: $data is missing; the seed corpora come from it" >&2
  exit 1
fi
rm -rf "$build/seeds"
"$build/make_seeds" "$data" "$build/seeds"
mkdir -p "$build/findings"
failed=() skipped=()
for t in "${targets[@]}"; do
  if [ -n "${FUZZ_DEADLINE:-}" ] && [ $(($(date +%s) + seconds + 5)) -gt "$FUZZ_DEADLINE" ]; then
    skipped+=("$t")
    continue
  fi
  mkdir -p "$build/corpus/$t"
  echo "fuzz: $t for ${seconds}s"
  # -close_fd_mask=3: the parsers' warnings would flood the log (libFuzzer's and the sanitizers'
  # reports still print). -rss_limit_mb: a parser that allocates far beyond its input is a finding.
  if ! "$build/fuzz_$t" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=1024 \
      -close_fd_mask=3 -print_final_stats=1 -artifact_prefix="$build/findings/$t-" \
      "$build/corpus/$t" "$build/seeds/$t" >"$build/fuzz-$t.log" 2>&1; then
    failed+=("$t")
    tail -n 40 "$build/fuzz-$t.log" >&2
  fi
  grep -E '^stat::number_of_executed_units|^#[0-9]+ +DONE' "$build/fuzz-$t.log" | tail -n 2 || true
done
if [ ${#skipped[@]} -gt 0 ]; then
  echo "fuzz: not run, too little time before the deadline: ${skipped[*]}"
fi
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: findings in ${failed[*]} (inputs in $build/findings/)" >&2
  exit 1
fi
