#!/usr/bin/env bash
# The soak benchmark of `make bench` (issue 13, docs/reliability.md "Soak"): learns the five demo
# categories from a synthetic training tour, then plays a test tour of another seed in a loop through
# everything `detect` does per frame (build/bench/soak) for SOAK_FRAMES frames, sampling the RSS.
# Exit status 3 when the RSS after the warm-up grows by more than SOAK_LIMIT_MB.
# Usage: scripts/soak.sh [BUILD]   (SOAK_FRAMES=100000, SOAK_WIDTH=320, SOAK_HEIGHT=240,
#                                   SOAK_LIMIT_MB=2, SOAK_DIR=out/soak)
set -euo pipefail
build=${1:-build}
segcat="$build/bin/segcat"
frames=${SOAK_FRAMES:-100000}
warmup=$(( frames < 10000 ? frames / 5 : 2000 ))  # frames before the reference RSS
width=${SOAK_WIDTH:-320} height=${SOAK_HEIGHT:-240}
dir=${SOAK_DIR:-out/soak}
mkdir -p "$dir"
for seed in 1 2; do
  "$segcat" synth --scene office-tour --frames 300 --seed "$seed" --width "$width" \
    --height "$height" --overwrite --quiet -o "$dir/tour-$seed"
done
rm -f "$dir/templates.json"
"$segcat" learn "$dir/tour-1" --from-labels "$dir/tour-1" -t "$dir/templates.json" --quiet \
  --category door --category file_cabinet --category chair --category refrigerator \
  --category paper > "$dir/learn.txt" 2>&1 || { cat "$dir/learn.txt"; exit 1; }
echo "== soak: $frames frames of $dir/tour-2 (${width}x${height}, looped) through detect's per-frame work"
"$build/bench/soak" --input "$dir/tour-2" --templates "$dir/templates.json" --frames "$frames" \
  --warmup "$warmup" --limit-mb "${SOAK_LIMIT_MB:-2}" | tee "$dir/soak.txt"
