#!/usr/bin/env bash
# `make demo`: the most complete pipeline that exists, on the embedded default.
set -euo pipefail
segcat=${1:-build/bin/segcat}
out=${2:-out/demo}
mkdir -p "$out"
"$segcat" config > "$out/config.json"
echo "demo: wrote the parameters to $out/config.json"
# The embedded default input: a synthetic office tour with ground truth (docs/synth.md).
"$segcat" synth --scene office-tour --frames 300 --seed 1 --overwrite -o "$out/office-tour" \
  --preview "$out/office-tour-sheet.png"
echo "demo: rendered $out/office-tour (contact sheet $out/office-tour-sheet.png)"
"$segcat" info "$out/office-tour"
