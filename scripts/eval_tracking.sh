#!/usr/bin/env bash
# Thesis Tables 6.1 / 6.2 on the shared real data (docs/tracking.md), run by `make bench`.
# Usage: scripts/eval_tracking.sh [BUILD]   (SEGCAT_SHARED_DATA overrides ../shared/data)
set -euo pipefail
build=${1:-build}
segcat="$build/bin/segcat"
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
