#!/usr/bin/env bash
# The measures of issue 14 (deliverable 4) in one table: do segments and track IDs persist on real
# video, do large objects stay whole (docs/segmentation.md, "Persistence measures").
# Usage: scripts/eval_persistence.sh BUILD [CONFIG_JSON]
#   SEGCAT_SHARED_DATA overrides <repo>/../shared/data; the table is printed, the same numbers go
#   as JSON to $SEGCAT_PERSISTENCE_JSON (default BUILD/eval_persistence.json). ~2–3 min.
set -euo pipefail
build=${1:?usage: scripts/eval_persistence.sh BUILD [CONFIG_JSON]}
config=${2:-}
segcat="$build/bin/segcat"
repo=$(cd "$(dirname "$0")/.." && pwd)
data=${SEGCAT_SHARED_DATA:-$repo/../shared/data}
out_json=${SEGCAT_PERSISTENCE_JSON:-$build/eval_persistence.json}
cfg=()
if [ -n "$config" ]; then cfg=(--config "$config"); fi
for need in 7scenes-redkitchen-tsdf tum-fr3-cabinet-cubeslam pcl-mosd-labeled; do
  if [ ! -d "$data/$need" ]; then
    echo "eval_persistence: $data/$need: missing (set SEGCAT_SHARED_DATA)" >&2
    exit 1
  fi
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
kitchen=("$data/7scenes-redkitchen-tsdf" --count 120)
tum=("$data/tum-fr3-cabinet-cubeslam" --color 'raw_imgs/%04d_rgb_raw.jpg'
  --depth 'depth_imgs/%04d_depth_raw.png' --depth-scale 5000 --poses truth_cam_poses.txt
  --intrinsics 535.4,539.2,320.1,247.6)
step() { echo "eval_persistence: $*" >&2; }

step "7-Scenes redkitchen, 120 frames: eval tracking"
"$segcat" eval tracking "${kitchen[@]}" --offsets 1,10,30 --json --quiet "${cfg[@]}" \
  >"$tmp/kitchen_tracking.json"
step "7-Scenes redkitchen, 120 frames: eval repeatability"
"$segcat" eval repeatability "${kitchen[@]}" --offsets 1,10,30 --json --quiet "${cfg[@]}" \
  >"$tmp/kitchen_repeatability.json"
step "TUM fr3/cabinet keyframes: eval tracking, eval repeatability"
"$segcat" eval tracking "${tum[@]}" --offsets 1 --json --quiet "${cfg[@]}" >"$tmp/tum_tracking.json"
"$segcat" eval repeatability "${tum[@]}" --offsets 1 --json --quiet "${cfg[@]}" \
  >"$tmp/tum_repeatability.json"
step "7-Scenes frames 0, 30, ..., 270 with depth holes every 4 px"
"$segcat" eval repeatability "$data/7scenes-redkitchen-tsdf" --step 30 --offsets 1 --holes 4 \
  --json --quiet "${cfg[@]}" >"$tmp/holes.json"
step "synthetic office-tour seed 2 (60 frames), mOSD test*: eval segmentation"
"$segcat" synth --scene office-tour --frames 60 --seed 2 --quiet -o "$tmp/office-tour"
"$segcat" eval segmentation --no-peers --synth "$tmp/office-tour" --synth-step 6 --json \
  "${cfg[@]}" >"$tmp/segmentation.json"

jq -n --slurpfile kt "$tmp/kitchen_tracking.json" --slurpfile kr "$tmp/kitchen_repeatability.json" \
  --slurpfile tt "$tmp/tum_tracking.json" --slurpfile tr "$tmp/tum_repeatability.json" \
  --slurpfile h "$tmp/holes.json" --slurpfile s "$tmp/segmentation.json" \
  --arg config "${config:-defaults}" '
  def share(w; k): w.warp["+" + k].id_unchanged_share;
  def row(set): $s[0][] | select(.set == set);
  {
    config: $config,
    kitchen_tracking_warp: {t1: share($kt[0]; "1"), t10: share($kt[0]; "10"), t30: share($kt[0]; "30")},
    kitchen_ideal_association: {t1: share($kr[0]; "1"), t10: share($kr[0]; "10"), t30: share($kr[0]; "30")},
    kitchen_segments_per_frame: $kr[0].segments_per_frame,
    tum_tracking_warp_t1: share($tt[0]; "1"),
    tum_ideal_association_t1: share($tr[0]; "1"),
    tum_segments_per_frame: $tr[0].segments_per_frame,
    holes: {frames: $h[0].frames, every: $h[0].holes.every,
            segments_per_frame: $h[0].segments_per_frame,
            segments_per_frame_with_holes: $h[0].holes.segments_per_frame,
            ratio: $h[0].holes.segments_ratio},
    office_tour_large: (row("synth office-tour") | {objects: .large_objects.objects,
            mean_best_iou: .large_objects.mean_best_iou, mean_coverage: .large_objects.mean_coverage}),
    office_tour_all: (row("synth office-tour") | {objects: .objects.objects,
            mean_best_iou: .objects.mean_best_iou, mean_coverage: .mean_coverage}),
    mosd_test: (row("mOSD test*") | {objects: .objects.objects,
            mean_best_iou: .objects.mean_best_iou, mean_coverage: .mean_coverage})
  }' >"$out_json"

jq -r '
  def f: if . == null then "–" else (. * 1000 | round / 1000 | tostring) end;
  "| measure (config: \(.config)) | value |",
  "|---|---|",
  "| 7-Scenes redkitchen 120 frames, eval tracking warp agreement t+1 / t+10 / t+30 | \(.kitchen_tracking_warp.t1 | f) / \(.kitchen_tracking_warp.t10 | f) / \(.kitchen_tracking_warp.t30 | f) |",
  "| same, ideal association (eval repeatability) t+1 / t+10 / t+30 | \(.kitchen_ideal_association.t1 | f) / \(.kitchen_ideal_association.t10 | f) / \(.kitchen_ideal_association.t30 | f) |",
  "| 7-Scenes segments per frame | \(.kitchen_segments_per_frame | f) |",
  "| TUM fr3/cabinet keyframes, eval tracking warp agreement t+1 | \(.tum_tracking_warp_t1 | f) |",
  "| same, ideal association t+1 | \(.tum_ideal_association_t1 | f) |",
  "| TUM segments per frame | \(.tum_segments_per_frame | f) |",
  "| 7-Scenes \(.holes.frames) frames, segments per frame without / with depth holes every \(.holes.every) px (ratio) | \(.holes.segments_per_frame | f) / \(.holes.segments_per_frame_with_holes | f) (\(.holes.ratio | f)×) |",
  "| synthetic office-tour seed 2, large objects (\(.office_tour_large.objects) views): mean best IoU / coverage | \(.office_tour_large.mean_best_iou | f) / \(.office_tour_large.mean_coverage | f) |",
  "| synthetic office-tour, all objects (\(.office_tour_all.objects)): mean best IoU / coverage | \(.office_tour_all.mean_best_iou | f) / \(.office_tour_all.mean_coverage | f) |",
  "| mOSD test* (\(.mosd_test.objects) objects): mean best IoU / coverage | \(.mosd_test.mean_best_iou | f) / \(.mosd_test.mean_coverage | f) |"
' "$out_json"
echo "eval_persistence: JSON in $out_json" >&2
