#!/usr/bin/env bash
# `make demo`: the most complete pipeline that exists, on the embedded default — a synthetic office
# tour (segcat synth), segmented and tracked (segcat track). Learning and detection (issue 6) are not
# in the command line yet; see docs/objects.md for the library parts that exist.
set -euo pipefail
segcat=${1:-build/bin/segcat}
out=${2:-out/demo}
frames=${DEMO_FRAMES:-300}
mkdir -p "$out"
"$segcat" config > "$out/config.json"
echo "demo: wrote every parameter to $out/config.json"

# The embedded default input: a synthetic office tour with ground truth (docs/synth.md).
"$segcat" synth --scene office-tour --frames "$frames" --seed 1 --overwrite -o "$out/office-tour" \
  --preview "$out/office-tour-sheet.png"
echo "demo: rendered $out/office-tour (contact sheet $out/office-tour-sheet.png)"
"$segcat" info "$out/office-tour"

# Segmentation, features and particle tracking on every frame (docs/segmentation.md, docs/tracking.md).
"$segcat" track "$out/office-tour" -o "$out/track" --overwrite
python3 - "$out/track/summary.json" <<'PY' || cat "$out/track/summary.json"
import json, sys
s = json.load(open(sys.argv[1]))
print("demo: tracked", s.get("frames"), "frames; median ms per stage:")
for stage, t in sorted(s.get("timing_ms", {}).items()):
    print(f"  {stage:10s} {t['median']:8.2f}")
PY

cat > "$out/README.md" <<MD
# segcat demo output
- office-tour/: the synthetic input (TUM layout + instances/, categories/, parts/, scene.json)
- office-tour-sheet.png: a few frames — colour, depth, instance and category masks
- track/labels/NNNNNN.png: 16-bit segment labels per frame (0 = no depth)
- track/overlay/NNNNNN.png: segments coloured by track ID; inconsistent segments hatched red
- track/frames.jsonl: per frame, every segment's id, consistent flag, SFV, and per-stage timing_ms
- track/summary.json: frame count and mean/median per-stage times
- config.json: every parameter used (segcat config)
MD
echo "demo: outputs described in $out/README.md"
