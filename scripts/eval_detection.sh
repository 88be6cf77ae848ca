#!/usr/bin/env bash
# Thesis Table 6.3 (FP/FN per category, docs/detection.md), run by `make bench`: synthetic
# office-tour (learn on seeds 1, 2, 5-12; detect on seeds 3, 4) and the real TUM fr3/cabinet
# keyframes. SEGCAT_EVAL_TUNE=1 also reruns the per-category σ tuning on the training seeds.
# Usage: scripts/eval_detection.sh [BUILD]   (SEGCAT_SHARED_DATA overrides ../shared/data)
set -euo pipefail
build=${1:-build}
segcat="$build/bin/segcat"
train=1,2,5,6,7,8,9,10,11,12
echo "== Table 6.3, synthetic office-tour: train seeds $train, test seeds 3,4 (300 frames each)"
tune=()
[ "${SEGCAT_EVAL_TUNE:-0}" = 1 ] && tune=(--tune)
"$segcat" eval detection --train-seeds "$train" --test-seeds 3,4 --frames 300 --quiet "${tune[@]}"
data=${SEGCAT_SHARED_DATA:-$(cd "$(dirname "$0")/.." && pwd)/../shared/data}
if [ ! -d "$data/tum-fr3-cabinet-cubeslam" ]; then
  echo "eval_detection: shared data absent ($data), real cabinet skipped"
  exit 0
fi
echo "== Table 6.3, real: tum-fr3-cabinet-cubeslam (58 keyframes, YOLO 2-D boxes; learn 0-19, test 20-57)"
"$segcat" eval detection --cabinet "$data/tum-fr3-cabinet-cubeslam" --quiet
"$segcat" eval detection --cabinet "$data/tum-fr3-cabinet-cubeslam" --quiet --no-poses
