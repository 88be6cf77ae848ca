#!/usr/bin/env bash
# End to end (issue 12): `segcat detect` on the 300 real 7-Scenes frames with every output and with
# --no-overlay, --threads 1 against the default; wall frames/s and peak RSS (/usr/bin/time), the
# median of RUNS runs (default 3) each; then --realtime on the same 30 Hz recording (dropped frames,
# latency). The store: door, file cabinet and chair learned from a synthetic office tour (5
# templates). Usage: bench_end_to_end.sh [BUILD] [SEGCAT]; RUNS=N, THREADS="1 2 3".
set -euo pipefail
build=${1:-build}
segcat=${2:-$build/bin/segcat}
runs=${RUNS:-3}
threads=${THREADS:-"1 default"}
data="$(cd "$(dirname "$0")/.." && pwd)/../shared/data/7scenes-redkitchen-tsdf"
[ -d "$data" ] || { echo "bench_end_to_end: $data missing" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$segcat" synth --scene office-tour --frames 120 --seed 1 -o "$work/tour" --quiet
"$segcat" learn "$work/tour" --from-labels "$work/tour" --category all -t "$work/store.json" \
  --quiet 2>/dev/null
frames=$(ls "$data"/frame-*.depth.png | wc -l)
echo "== end to end: segcat detect, $frames 7-Scenes frames, $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-12s %-8s %10s %10s %10s\n' outputs threads "frames/s" "wall s" "peak MB"
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
for outputs in all --no-overlay; do
  for t in $threads; do
    flag=""; [ "$t" = default ] || flag="--threads $t"
    walls=(); rss=()
    for ((i = 0; i < runs; ++i)); do
      extra=""; [ "$outputs" = all ] || extra="--no-overlay"
      /usr/bin/time -f "%e %M" -o "$work/time" "$segcat" detect "$data" -t "$work/store.json" \
        -o "$work/out" --overwrite --quiet $flag $extra
      read -r wall kb < "$work/time"
      walls+=("$wall"); rss+=("$kb")
    done
    w=$(printf '%s\n' "${walls[@]}" | median)
    m=$(printf '%s\n' "${rss[@]}" | median)
    awk -v o="$outputs" -v t="$t" -v n="$frames" -v w="$w" -v m="$m" \
      'BEGIN {printf "%-12s %-8s %10.1f %10.2f %10.1f\n", o, t, n / w, w, m / 1024}'
  done
done
echo "== --realtime (30 Hz recording, every output)"
for ((i = 0; i < runs; ++i)); do
  "$segcat" detect "$data" -t "$work/store.json" -o "$work/out" --overwrite --quiet --realtime
done
