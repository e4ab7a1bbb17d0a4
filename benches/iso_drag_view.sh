#!/usr/bin/env bash
# An iso drag in the viewer: `isocast view` under Xvfb, Bonsai, 500x500, Neubauer/6, 41
# scripted frames with the iso value moving 30 -> 50 (a new value every frame, the
# engine-core issue's --iso-path) against the same frames with the iso fixed at 40.
# Alternated twice; the median interval between presented frames over frames 1..40.
# Usage: benches/iso_drag_view.sh [RESULTS_FILE]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-benches/results/lavapipe-iso-drag-view.txt}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/isocast/target}
bin="$CARGO_TARGET_DIR/release/isocast"
data=${ISOCAST_DATA_DIR:-../shared/datasets}/bonsai_256x256x256_uint8.raw
[ -f "$data" ] || { echo "error: $data not found (set ISOCAST_DATA_DIR)" >&2; exit 1; }
display=:$((90 + RANDOM % 9))
Xvfb "$display" -screen 0 1024x768x24 >/dev/null 2>&1 &
xvfb=$!
csv=$(mktemp -d)
trap 'kill $xvfb; rm -rf "$csv"' EXIT
sleep 1
run() { # name, then view arguments
  local name=$1; shift
  DISPLAY=$display "$bin" view --volume "$data" "$@" --width 500 --height 500 --frames 41 \
    --frame-times "$csv/$name.csv" --force >/dev/null
  python3 - "$csv/$name.csv" "$name" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))[1:]
gaps = [float(r["interval_ms"]) for r in rows if r["interval_ms"]]
draws = [float(r["draw_ms"]) for r in rows if r["draw_ms"]]
gpu = [float(r["gpu_ms"]) for r in rows if r["gpu_ms"]]
print(f"{sys.argv[2]:<10} median interval {statistics.median(gaps):6.1f} ms  draw {statistics.median(draws):6.1f} ms  ray cast GPU {statistics.median(gpu):6.1f} ms  (iso {rows[0]['iso']}..{rows[-1]['iso']})")
PY
}
{
  echo "isocast view, Bonsai, 500x500, neubauer 6, 41 frames, $("$bin" devices 2>/dev/null | head -1)"
  for pass in 1 2; do
    run fixed --iso 40
    run drag --iso 40 --iso-path 30:50
  done
} | tee "$out"
