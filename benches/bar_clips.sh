#!/usr/bin/env bash
# The real-motion table of the README: every clip of ../shared/data/mocap/BAR_CLIPS rendered
# by the studio with the person followed (--bvh-root full, 150 frames), calibrated from the
# simulated clicks and tracked with the project's defaults, Kalman on and off.
# Usage: benches/bar_clips.sh [OUT_DIR]   (prints one JSON line per clip)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/voxarm-bar}
mocap=../shared/data/mocap
cargo build --release --no-default-features --features cli -q
bin=target/release/voxarm
mkdir -p "$out"
while read -r clip; do
    [ -n "$clip" ] || continue
    name=$(basename "$clip" .bvh)
    dir="$out/$name"
    rm -rf "$dir"
    "$bin" studio --out "$dir" --bvh "$mocap/$clip" --bvh-root full --frames 150 > /dev/null
    "$bin" calibrate "$dir/project.json" > /dev/null
    "$bin" track "$dir/project.json" --kalman both --out "$dir/poses.json" --json \
        | python3 -c "
import json, sys
d = json.load(sys.stdin)
for r in d['runs']:
    print(json.dumps({'clip': '$name', 'kalman': r['kalman'], 'frames': r['frames'],
        'elbow': r['elbow_err_cm'], 'wrist': r['wrist_err_cm'], 'lost': r['lost_frames'],
        'waist': r['torso_err_cm']['mean'], 'ms': r['ms_per_frame'], 'faults': d.get('fault_frames', 0)}))
"
done < "$mocap/BAR_CLIPS"
