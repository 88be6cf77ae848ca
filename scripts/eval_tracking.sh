#!/usr/bin/env bash
# Thesis Tables 6.1 / 6.2 on synthetic sequences and the shared real data (docs/tracking.md), run by
# `make bench`. Usage: scripts/eval_tracking.sh [BUILD]   (SEGCAT_SHARED_DATA overrides
# ../shared/data; SEGCAT_EVAL_SYNTH=0 skips the synthetic part, ~10 CPU minutes)
set -euo pipefail
build=${1:-build}
segcat="$build/bin/segcat"
if [ "${SEGCAT_EVAL_SYNTH:-1}" != 0 ]; then
  synth=$(mktemp -d)
  trap 'rm -rf "$synth"' EXIT
  for seed in 1 2 3; do
    echo "== Table 6.1, synthetic tabletop-static seed $seed (100 frames)"
    "$segcat" synth --scene tabletop-static --frames 100 --seed "$seed" --quiet -o "$synth/tt$seed"
    "$segcat" eval consistency "$synth/tt$seed" --warmup 5 --gt-pattern 'instances/%06d.png' --quiet
    "$segcat" eval consistency "$synth/tt$seed" --warmup 5 --gt-pattern 'instances/%06d.png' \
      --all-segments --quiet
  done
  echo "== Table 6.2, synthetic office-tour seed 1 (900 frames, 30 s), per ground-truth part"
  "$segcat" synth --scene office-tour --frames 900 --seed 1 --quiet -o "$synth/office"
  "$segcat" eval tracking "$synth/office" --gt-pattern 'parts/%06d.png' --quiet
fi
data=${SEGCAT_SHARED_DATA:-$(cd "$(dirname "$0")/.." && pwd)/../shared/data}
if [ ! -d "$data" ]; then
  echo "eval_tracking: shared data absent ($data), skipped"
  exit 0
fi
echo "== Table 6.1, static real: PCL grabber sequence (3 frames, ~4 Hz; too short for consistency)"
"$segcat" eval consistency "$data/pcl-organized/grabber_sequences/pcd" --offsets 1,2 --warmup 0 \
  --all-segments --quiet
"$segcat" eval consistency "$data/pcl-organized/grabber_sequences/pcd" --offsets 1,2 --warmup 0 \
  --all-segments --min-pixels 1000 --quiet
echo "== Table 6.2, moving real: 7-Scenes redkitchen (300 frames, 30 Hz, KinectFusion poses)"
"$segcat" eval tracking "$data/7scenes-redkitchen-tsdf" --quiet
echo "== Table 6.2, moving real: TUM fr3/cabinet (58 keyframes, ground-truth poses)"
"$segcat" eval tracking "$data/tum-fr3-cabinet-cubeslam" --color 'raw_imgs/%04d_rgb_raw.jpg' \
  --depth 'depth_imgs/%04d_depth_raw.png' --depth-scale 5000 --poses truth_cam_poses.txt \
  --intrinsics 535.4,539.2,320.1,247.6 --quiet
