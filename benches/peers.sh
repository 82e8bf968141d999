#!/usr/bin/env bash
# voxarm against the peers of ../shared/peers on the same work, side by side: the default demo
# (or DEMO_DIR) copied and set to the peers' grid and silhouettes (150 x 150 x 100 at 1 cm,
# max-channel difference > 40 levels, no clean-up, the whole person carved), then
# `voxarm bench --carve` and numba_carve.py run alternately ROUNDS times; prints each run
# and the medians with the ratios. Needs a Python with numpy, pillow and numba: PYTHON
# (default python3; `python3 -m venv V && V/bin/pip install numpy pillow numba`).
# Usage: benches/peers.sh [DEMO_DIR] [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
demo=${1:-/tmp/demo}
rounds=${2:-5}
python=${PYTHON:-python3}
peers=../shared/peers
cargo build --release --no-default-features --features cli -q
bin=$PWD/target/release/voxarm
[ -f "$demo/project.json" ] || "$bin" studio --out "$demo" > /dev/null
"$bin" calibrate "$demo/project.json" > /dev/null || true
work=$(mktemp -d /tmp/voxarm-peers.XXXXXX)
trap 'rm -rf "$work"' EXIT
cp -r "$demo/." "$work/"
"$bin" set "$work/project.json" \
    'grid={"origin_cm":[-75,-75,-10],"voxel_cm":1,"dims":[150,150,100]}' \
    silhouette.mode=difference \
    'silhouette.difference={"metric":"max_channel","threshold":{"levels":40}}' \
    'silhouette.cleanup={"radius_px":0,"min_area_px":0}' carve.volume=silhouette > /dev/null
for _ in $(seq "$rounds"); do
    echo "voxarm $("$bin" bench "$work/project.json" --carve --frames 30 --json)"
    echo "numba $("$python" "$peers/numba_carve.py" "$work" 30)"
done | tee "$work/runs.txt"
"$python" - "$work/runs.txt" <<'PY'
import json, statistics, sys
runs = {"voxarm": [], "numba": []}
for line in open(sys.argv[1]):
    who, _, js = line.partition(" ")
    runs[who].append(json.loads(js))
med = lambda who, key: statistics.median(r[key] for r in runs[who])
v_s, v_c = med("voxarm", "silhouette_ms"), med("voxarm", "carve_ms")
n_s, n_c = med("numba", "silhouette_ms"), med("numba", "carve_ms")
print(json.dumps({"rounds": len(runs["voxarm"]),
    "voxarm": {"silhouette_ms": v_s, "carve_ms": v_c, "total_ms": v_s + v_c},
    "numba": {"silhouette_ms": n_s, "carve_ms": n_c, "total_ms": n_s + n_c},
    "speedup": {"carve": n_c / v_c, "total": (n_s + n_c) / (v_s + v_c)}}))
PY
