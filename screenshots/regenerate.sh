#!/usr/bin/env bash
# Regenerates every PNG in screenshots/ from the real program (run from the repository root).
# Needs: xvfb, xauth, imagemagick, mesa-vulkan-drivers (see ../shared/STACK.md or .ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
bin=./target/release/voxarm
demo=$(mktemp -d)
"$bin" studio --out "$demo" >/dev/null

# One frame of each camera, frame 70: inside the occlusion stretch (left_front).
f=frame_000070.png
convert "$demo/images/front/$f" "$demo/images/above/$f" +append /tmp/voxarm_row1.png
convert "$demo/images/right_front/$f" "$demo/images/left_front/$f" +append /tmp/voxarm_row2.png
convert /tmp/voxarm_row1.png /tmp/voxarm_row2.png -append screenshots/studio_frame70.png
c=calibration.png
convert "$demo/images/front/$c" "$demo/images/above/$c" +append /tmp/voxarm_row1.png
convert "$demo/images/right_front/$c" "$demo/images/left_front/$c" +append /tmp/voxarm_row2.png
convert /tmp/voxarm_row1.png /tmp/voxarm_row2.png -append screenshots/studio_calibration.png

# The workbench in a real window on the demo project (calibrated first, so the panels show
# solved cameras): the overview, then the Calibrate panel (the selector button at 120,44 of the
# 1280x800 window) with the first reference point chosen.
"$bin" calibrate "$demo/project.json" >/dev/null
mkdir -p -m 0700 /tmp/xdg
export XDG_RUNTIME_DIR=/tmp/xdg
xvfb-run -a -s "-screen 0 1280x800x24" bash -c "
  $bin --project $demo/project.json & A=\$!
  sleep 6
  import -window root screenshots/workbench_overview.png
  xdotool mousemove 120 44 click 1
  sleep 2
  import -window root screenshots/workbench_calibrate.png
  kill \$A"
rm -rf "$demo"
echo "screenshots regenerated"
