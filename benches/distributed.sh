#!/usr/bin/env bash
# Sort-last rendering over MPI on one machine (`isocast render --distributed`, feature
# mpi): per N = 1, 2, 4 ranks, each rank's peak RSS, render time and the compositing cost,
# for Bonsai at 500x500 and 1920x1080 (3 rounds, rank counts alternated) and, where
# benches/big_volume.sh has written it, the 4 GiB procedural volume at 500x500 (one round).
# Usage: benches/distributed.sh [RESULTS_PREFIX]   (writes PREFIX.jsonl and PREFIX.md)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/isocast/target}
prefix=${1:-benches/results/lavapipe-distributed}
bonsai=../shared/datasets/bonsai_256x256x256_uint8.raw
big=${BIG_VOLUME:-/tmp/isocast-big/procedural_2048x2048x1024_uint8.raw}
cargo build --release --features mpi --bin isocast
bin=$CARGO_TARGET_DIR/release/isocast
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
: >"$prefix.jsonl"

# run LABEL RANKS ARGS...: one distributed frame, its JSON record appended with the label.
run() {
  local label=$1 ranks=$2
  shift 2
  mpirun --allow-run-as-root --oversubscribe --bind-to none -np "$ranks" \
    "$bin" render --distributed --json --force --out "$scratch/$label-$ranks.png" "$@" \
    >"$scratch/record.json"
  python3 - "$scratch/record.json" "$label" >>"$prefix.jsonl" <<'PY'
import json, sys
record = json.load(open(sys.argv[1]))
record["label"] = sys.argv[2]
print(json.dumps(record))
PY
}

if [ -f "$bonsai" ]; then
  for round in 1 2 3; do
    for ranks in 1 2 4; do
      run bonsai-500x500 "$ranks" --volume "$bonsai" --iso 40 --width 500 --height 500
      run bonsai-1920x1080 "$ranks" --volume "$bonsai" --iso 40 --width 1920 --height 1080
    done
  done
fi
if [ -f "$big" ]; then
  for ranks in 1 2 4; do
    run procedural-4gib-500x500 "$ranks" --volume "$big" --iso 128 --brick-cells 128 --width 500 --height 500
  done
fi

python3 - "$prefix.jsonl" >"$prefix.md" <<'PY'
import json, statistics, sys
from collections import defaultdict
runs = defaultdict(list)
for line in open(sys.argv[1]):
    r = json.loads(line)
    runs[(r["label"], r["ranks"])].append(r)
device = next(iter(runs.values()))[0]["device"]
print(f"Device: {device}, every rank on this machine's 2 cores. Medians over the rounds.\n")
print("| volume, image | ranks | brick cells | stored per rank (MB, max) | peak RSS per rank (MB, max / min) | render wall ms (slowest rank) | GPU ms (slowest rank) | compositing ms (rank 0) | bytes sent per rank (max) |")
print("|---|---|---|---|---|---|---|---|---|")
med = lambda xs: statistics.median(xs) if xs else float("nan")
for (label, ranks), rs in sorted(runs.items(), key=lambda kv: (kv[0][0], kv[0][1])):
    parts = [r["parts"] for r in rs]
    stored = max(p["stored_bytes"] for p in parts[0]) / 1e6
    rss_max = med([max(p["peak_rss_bytes"] for p in ps) for ps in parts]) / 1e6
    rss_min = med([min(p["peak_rss_bytes"] for p in ps) for ps in parts]) / 1e6
    wall = med([max(p["render_wall_ms"] for p in ps) for ps in parts])
    gpu = med([max(p["render_gpu_ms"] or 0 for p in ps) for ps in parts])
    comp = med([ps[0]["composite_ms"] for ps in parts])
    sent = max(p["bytes_sent"] for p in parts[0])
    print(f"| {label} | {ranks} | {rs[0]['brick_cells']} | {stored:.1f} | {rss_max:.0f} / {rss_min:.0f} | {wall:.1f} | {gpu:.1f} | {comp:.2f} | {sent} |")
PY
cat "$prefix.md"
