#!/usr/bin/env bash
# The time-series benchmark: two 10-step 256³ u8 sequences made from Bonsai
# (../shared/datasets), written to a scratch folder once before anything is timed, then
# `isocast bench --time-series` on each (500x500, Neubauer/6, iso 40, the default
# framing camera): per step the upload and first/steady frames, then playback with the
# next step read ahead and without, union and per-step levels, against the still frame.
#   drift:    step t is Bonsai moved 3t samples along +x (the surface moves 27 samples)
#   contrast: step t is Bonsai with every sample scaled by 1 + 0.03 t (clamped at 255),
#             as contrast arriving (the iso-40 surface grows into the darker tissue)
# Usage: benches/time_series.sh [SCRATCH_DIR] [RESULTS_PREFIX]
set -euo pipefail
cd "$(dirname "$0")/.."
scratch=${1:-/tmp/isocast-series}
prefix=${2:-benches/results/lavapipe-time-series}
data=${ISOCAST_DATA_DIR:-../shared/datasets}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/isocast/target}
sh .ci/cargo build --release --bin isocast
mkdir -p "$scratch"
if [ ! -f "$scratch/contrast/bonsai_c9.nrrd" ]; then
  python3 - "$data/bonsai_256x256x256_uint8.raw" "$scratch" <<'PY'
import os, sys
source, out = sys.argv[1], sys.argv[2]
b = open(source, "rb").read()
n = 256
header = b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 256 256 256\nspacings: 1 1 1\nencoding: raw\n\n"
for kind in ("drift", "contrast"):
    os.makedirs(os.path.join(out, kind), exist_ok=True)
for t in range(10):
    shift = 3 * t
    moved = bytearray(n ** 3)
    view = memoryview(b)
    for row in range(n * n):
        o = row * n
        moved[o + shift:o + n] = view[o:o + n - shift]
    with open(os.path.join(out, "drift", f"bonsai_d{t}.nrrd"), "wb") as f:
        f.write(header + bytes(moved))
    scale = 1.0 + 0.03 * t
    table = bytes(min(255, int(round(v * scale))) for v in range(256))
    with open(os.path.join(out, "contrast", f"bonsai_c{t}.nrrd"), "wb") as f:
        f.write(header + b.translate(table))
PY
  sync
  sleep 30 # let the page cache's writeback finish before timing
fi
for kind in drift contrast; do
  "$CARGO_TARGET_DIR/release/isocast" bench --time-series "$scratch/$kind/bonsai_*.nrrd" \
    --iso 40 --repeats 5 --passes 2 --json "$prefix-$kind.json" --force \
    | tee "$prefix-$kind.txt"
done
