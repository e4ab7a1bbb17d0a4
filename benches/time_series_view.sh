#!/usr/bin/env bash
# Playback in the viewer: `isocast view` under Xvfb, 500x500, Neubauer/6, iso 40, 41
# scripted frames (a step per frame) of the contrast sequence benches/time_series.sh
# writes, with union levels read ahead and not, per-step levels, and step 0 alone as a
# still volume (the same view; the iso fixed). Alternated twice; the median interval
# between presented frames over frames 1..40 of each run, as steps (or frames) per second.
# Usage: benches/time_series_view.sh [SCRATCH_DIR] [RESULTS_FILE]
set -euo pipefail
cd "$(dirname "$0")/.."
scratch=${1:-/tmp/isocast-series}
out=${2:-benches/results/lavapipe-time-series-view.txt}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/isocast/target}
bin="$CARGO_TARGET_DIR/release/isocast"
[ -f "$scratch/contrast/bonsai_c9.nrrd" ] || { echo "run benches/time_series.sh first" >&2; exit 1; }
display=:$((90 + RANDOM % 9))
Xvfb "$display" -screen 0 1024x768x24 >/dev/null 2>&1 &
xvfb=$!
trap 'kill $xvfb' EXIT
sleep 1
csv=$(mktemp -d)
run() { # name, then view arguments
  local name=$1; shift
  DISPLAY=$display "$bin" view "$@" --iso 40 --width 500 --height 500 --frames 41 \
    --frame-times "$csv/$name.csv" --force >/dev/null
  python3 - "$csv/$name.csv" "$name" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))[1:]
gaps = [float(r["interval_ms"]) for r in rows if r["interval_ms"]]
m = statistics.median(gaps)
print(f"{sys.argv[2]:<22} median interval {m:6.1f} ms  {1e3 / m:5.1f} /s  (steps {rows[0]['step'] or '-'}..{rows[-1]['step'] or '-'})")
PY
}
{
  echo "isocast view, 500x500, neubauer 6, iso 40, 41 frames, $("$bin" devices 2>/dev/null | head -1)"
  for pass in 1 2; do
    run still --volume "$scratch/contrast/bonsai_c0.nrrd"
    run union-read-ahead --volume "$scratch/contrast/bonsai_*.nrrd"
    run union-no-read-ahead --volume "$scratch/contrast/bonsai_*.nrrd" --read-ahead off
  done
  run per-step-read-ahead --volume "$scratch/contrast/bonsai_*.nrrd" --series-levels per-step
} | tee "$out"
