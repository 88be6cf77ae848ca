#!/usr/bin/env bash
# `make demo`: the most complete pipeline that exists, on the embedded default.
set -euo pipefail
segcat=${1:-build/bin/segcat}
out=${2:-out/demo}
mkdir -p "$out"
"$segcat" config > "$out/config.json"
echo "demo: wrote the parameters to $out/config.json"
