#!/usr/bin/env bash
# The bricked-volume benchmark row: a procedural 2048x2048x1024 u8 volume (4 GiB, over
# lavapipe's 2 GiB allocation limit) written to a scratch folder once, then rendered at
# 500x500 from 5 orbit positions, timed from process start with /usr/bin/time (peak RSS).
# Usage: benches/big_volume.sh [SCRATCH_DIR] [RESULTS_PREFIX]
# Generate the file before timing anything: writing 4 GiB slows the machine for a while.
set -euo pipefail
cd "$(dirname "$0")/.."
scratch=${1:-/tmp/isocast-big}
prefix=${2:-benches/results/lavapipe-bricked-4gib}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/isocast/target}
target=$CARGO_TARGET_DIR
cargo build --release --bin isocast --example procedural_volume
volume="$scratch/procedural_2048x2048x1024_uint8.raw"
mkdir -p "$scratch"
if [ ! -f "$volume" ]; then
  "$target/release/examples/procedural_volume" "$volume" 2048x2048x1024
  sync
  sleep 60 # let the page cache's writeback finish before timing
fi
RUST_LOG=info /usr/bin/time -f "%e s %M KB" -o "$prefix.time" \
  "$target/release/isocast" render --volume "$volume" --iso 128 --orbit 5 \
  --out "$scratch/big.png" --force --json >"$prefix.json" 2>"$prefix.log"
echo "process: $(cat "$prefix.time")"
python3 - "$prefix.json" <<'PY'
import json, statistics, sys
r = json.load(open(sys.argv[1]))
u = r["upload"]
gpu = [f["gpu_ms"] for f in r["frames"]]
print(f"{r['device']}: bricks {u['bricks']['grid']} of {u['bricks']['brick_cells']} cells, "
      f"{u['image_bytes']} bytes resident; upload + structures {u['upload_wall_time']:.0f} ms "
      f"(min/max GPU {u['minmax_gpu_time']:.0f} ms); GPU ms per frame median {statistics.median(gpu):.0f} "
      f"(frames {', '.join(f'{g:.0f}' for g in gpu)})")
PY
