#!/usr/bin/env bash
# `make demo`: the main job on the embedded default. Renders a training office tour and a test tour of
# another seed (segcat synth), learns door, file cabinet, chair, refrigerator and paper from the
# training ground truth (segcat learn --from-labels), detects them on the test tour with the whole
# pipeline (segcat detect --map, and the overlay video detect.mp4), and scores the detections against
# the test ground truth (segcat eval detection): the per-category FP/FN table of thesis Table 6.3.
set -euo pipefail
segcat=${1:-build/bin/segcat}
out=${2:-out/demo}
frames=${DEMO_FRAMES:-300}
mkdir -p "$out"
"$segcat" config > "$out/config.json"
echo "demo: wrote every parameter to $out/config.json"

# The embedded default input: two synthetic office tours with ground truth (docs/synth.md).
"$segcat" synth --scene office-tour --frames "$frames" --seed 1 --overwrite --quiet -o "$out/train-tour" \
  --preview "$out/train-tour-sheet.png"
"$segcat" synth --scene office-tour --frames "$frames" --seed 2 --overwrite --quiet -o "$out/test-tour"
echo "demo: rendered $out/train-tour (seed 1) and $out/test-tour (seed 2)"

# Learning from the training ground truth into a fresh store (docs/objects.md, Learning).
store="$out/templates.json"
rm -f "$store"
"$segcat" learn "$out/train-tour" --from-labels "$out/train-tour" -t "$store" --quiet \
  --category door --category file_cabinet --category chair --category refrigerator --category paper
"$segcat" templates list -t "$store"

# The main job: segment, track, match every frame of the unseen tour; map the detections.
"$segcat" detect "$out/test-tour" -t "$store" -o "$out/detect" --map --overwrite \
  --video "$out/detect.mp4"
python3 - "$out/detect/summary.json" <<'PY' || cat "$out/detect/summary.json"
import json, sys
s = json.load(open(sys.argv[1]))
print("demo: detect ran on", s.get("frames"), "frames; median ms per stage:")
for stage, t in sorted(s.get("timing_ms", {}).items()):
    print(f"  {stage:10s} {t['median']:8.2f}")
v = s.get("video", {})
print(f"demo: watch the run: {v.get('file')} ({v.get('frames')} frames at {v.get('fps'):g} fps, {v.get('fourcc')})")
PY

# Thesis Table 6.3 on the test tour: FP and FN rate per category.
"$segcat" eval detection --detections "$out/detect" --truth "$out/test-tour" | tee "$out/detection-table.txt"

cat > "$out/README.md" <<MD
# segcat demo output
- train-tour/, test-tour/: the synthetic inputs, seeds 1 and 2 (TUM layout + instances/, categories/,
  parts/, scene.json); train-tour-sheet.png shows a few training frames with their ground truth
- templates.json: the template store learned from the training tour's ground truth (segcat templates list)
- detect/objects/NNNNNN.png: 16-bit object masks of the test tour (0 background, else the instance number)
- detect.mp4: the whole test tour as a video of the detect overlays (H.264, the tour's 30 fps) -
  watch this first (segcat detect --video)
- detect/overlay/NNNNNN.png: each detected object in its category's colour, with its name
- detect/labels/NNNNNN.png: 16-bit segment labels per frame (0 = no depth)
- detect/frames.jsonl: per frame, every segment (track id, consistent, SFV), the detections and timing_ms
- detect/summary.json: frame count, per-stage times, detections per category
- detect/map.json, detect/map.png: the detections fused into objects on a top-down map of the trajectory
- detection-table.txt: FP and FN rate per category against the test tour's ground truth (thesis Table 6.3)
- config.json: every parameter used (segcat config)
MD
echo "demo: outputs described in $out/README.md"
