#!/usr/bin/env bash
# isocast against VTK's mesh path (flying edges, the mesh drawn by OpenGL) on the same
# views: Bonsai at iso 40, 500x500, fov 30, the 20 frames of `isocast render --orbit 20`
# (VTK takes its eyes from isocast's JSON), each run a new process, so a new iso value;
# the two alternated ROUNDS times. Both read their pixels back every frame.
#
#   bash benches/vtk_side_by_side.sh [ROUNDS]
#
# Makes a venv with VTK from PyPI on first use (VTK_VENV, default
# ~/.cache/isocast/vtk-venv; needs the network once) and runs VTK under xvfb-run (GLX on
# the same llvmpipe). ISOCAST_BIN: the binary (default the release build); OUT: where the
# per-round JSON and the summary go (default benches/results/lavapipe-vtk-side-by-side).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
rounds=${1:-3}
data_dir=${ISOCAST_DATA_DIR:-$repo/../shared/datasets}
data=$data_dir/bonsai_256x256x256_uint8.raw
bin=${ISOCAST_BIN:-${CARGO_TARGET_DIR:-$HOME/.cache/isocast/target}/release/isocast}
venv=${VTK_VENV:-$HOME/.cache/isocast/vtk-venv}
out=${OUT:-$repo/benches/results/lavapipe-vtk-side-by-side}
[ -f "$data" ] || { echo "error: $data not found (set ISOCAST_DATA_DIR)" >&2; exit 1; }
[ -x "$bin" ] || { echo "error: $bin not found (make demo builds it, or set ISOCAST_BIN)" >&2; exit 1; }
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet vtk
fi
mkdir -p "$out"
frames=$(mktemp -d)
trap 'rm -rf "$frames"' EXIT
for round in $(seq "$rounds"); do
    "$bin" render --volume "$data" --iso 40 --width 500 --height 500 --fov 30 \
        --orbit 20 --out "$frames/round$round.png" --json > "$out/isocast-$round.json"
    xvfb-run -a "$venv/bin/python" "$repo/benches/vtk_orbit.py" --data "$data" \
        --dims 256,256,256 --iso 40 --eyes "$out/isocast-$round.json" --json "$out/vtk-$round.json"
done
python3 - "$out" "$rounds" <<'EOF' | tee "$out/summary.txt"
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
iso = [json.load(open(f"{out}/isocast-{r}.json")) for r in range(1, rounds + 1)]
vtk = [json.load(open(f"{out}/vtk-{r}.json")) for r in range(1, rounds + 1)]
print(f"Bonsai iso 40, 500x500, fov 30, 20-frame orbit at a new iso value, {rounds} rounds alternated")
print(f"isocast: {iso[0]['device']} ({iso[0]['driver']}); VTK {vtk[0]['vtk']}: {'; '.join(vtk[0]['renderer'])}")
print("(frame: from the call to the pixels on the host; VTK drawn: Render() and WaitForCompletion() without the readback)")
print("round  isocast median frame ms  first frame ms  | VTK median frame ms  drawn ms  extract ms  first frame ms  triangles")
for r, (a, b) in enumerate(zip(iso, vtk), 1):
    f = [x["frame_ms"] for x in a["frames"]]
    print(f"{r:5}  {statistics.median(f):23.1f}  {f[0]:14.1f}  | {b['frame_ms_median']:19.1f}  {b['drawn_ms_median']:8.1f}  {b['extract_ms']:10.1f}  {b['frame_ms'][0]:14.1f}  {b['triangles']}")
im = statistics.median(statistics.median(x["frame_ms"] for x in a["frames"]) for a in iso)
vm = statistics.median(b["frame_ms_median"] for b in vtk)
ifirst = statistics.median(a["frames"][0]["frame_ms"] for a in iso)
vfirst = statistics.median(b["extract_ms"] + b["frame_ms"][0] for b in vtk)
vd = statistics.median(b["drawn_ms_median"] for b in vtk)
print(f"median over rounds: isocast {im:.1f} ms a frame, VTK {vm:.1f} ms: {vm / im:.2f}x (VTK drawn without its readback {vd:.1f} ms: {vd / im:.2f}x)")
print(f"first frame at the new iso value: isocast {ifirst:.1f} ms, VTK extraction + first frame {vfirst:.1f} ms: {vfirst / ifirst:.2f}x")
EOF
