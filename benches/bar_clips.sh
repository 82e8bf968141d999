#!/usr/bin/env bash
# The real-motion table of the README: every clip of ../shared/data/mocap/BAR_CLIPS rendered
# by the studio with the person followed (--bvh-root full, 150 frames), calibrated from the
# simulated clicks and tracked with the project's defaults, Kalman on and off.
# Usage: benches/bar_clips.sh [OUT_DIR]   (prints one JSON line per clip and run, then the
# lost frames summed per run). Which frames a run loses depends on the image noise, so compare
# a change over more than one render: STUDIO_ARGS="--seed 2 --board-views 0" renders another
# (the README's second render), --seed 3 a third.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/voxarm-bar}
mocap=../shared/data/mocap
cargo build --release --no-default-features --features cli -q
bin=target/release/voxarm
mkdir -p "$out"
read -ra studio_args <<< "${STUDIO_ARGS:-}"
while read -r clip; do
    [ -n "$clip" ] || continue
    name=$(basename "$clip" .bvh)
    dir="$out/$name"
    rm -rf "$dir"
    "$bin" studio --out "$dir" --bvh "$mocap/$clip" --bvh-root full --frames 150 \
        "${studio_args[@]}" > /dev/null
    "$bin" calibrate "$dir/project.json" > /dev/null
    "$bin" track "$dir/project.json" --kalman both --out "$dir/poses.json" --json \
        | tee "$dir/track.json" | python3 -c "
import json, sys
d = json.load(sys.stdin)
for r in d['runs']:
    print(json.dumps({'clip': '$name', 'kalman': r['kalman'], 'frames': r['frames'],
        'elbow': r['elbow_err_cm'], 'wrist': r['wrist_err_cm'], 'lost': r['lost_frames'],
        'waist': r['torso_err_cm']['mean'], 'ms': r['ms_per_frame'], 'faults': d.get('fault_frames', 0)}))
"
done < "$mocap/BAR_CLIPS"
python3 - "$out" "$mocap/BAR_CLIPS" <<'PY'
import json, os, sys
total = {}
names = [os.path.splitext(os.path.basename(l.strip()))[0] for l in open(sys.argv[2]) if l.strip()]
for name in names:
    for r in json.load(open(os.path.join(sys.argv[1], name, 'track.json')))['runs']:
        key = 'on' if r['kalman'] else 'off'
        total[key] = total.get(key, 0) + r['lost_frames']
print(json.dumps({'lost_frames_total': total, 'clips': len(names)}))
PY
