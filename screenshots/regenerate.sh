#!/usr/bin/env bash
# Regenerates every PNG in screenshots/ from the real program (run from the repository root).
# Needs: xvfb, xauth, imagemagick, mesa-vulkan-drivers (see ../shared/STACK.md or .ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
bin=./target/release/voxarm
demo=$(mktemp -d)
"$bin" studio --out "$demo" >/dev/null
# The route a user takes first: each lens from its board pictures, then the clicks snapped
# and the cameras placed by PnP.
"$bin" intrinsics "$demo/project.json" >/dev/null
"$bin" calibrate "$demo/project.json" >/dev/null

# One frame of each camera, frame 70: inside the occlusion stretch (left_front).
f=frame_000070.png
convert "$demo/images/front/$f" "$demo/images/above/$f" +append /tmp/voxarm_row1.png
convert "$demo/images/right_front/$f" "$demo/images/left_front/$f" +append /tmp/voxarm_row2.png
convert /tmp/voxarm_row1.png /tmp/voxarm_row2.png -append screenshots/studio_frame70.png
c=calibration.png
convert "$demo/images/front/$c" "$demo/images/above/$c" +append /tmp/voxarm_row1.png
convert "$demo/images/right_front/$c" "$demo/images/left_front/$c" +append /tmp/voxarm_row2.png
convert /tmp/voxarm_row1.png /tmp/voxarm_row2.png -append screenshots/studio_calibration.png
b=boards/board_005.png
convert "$demo/images/front/$b" "$demo/images/above/$b" +append /tmp/voxarm_row1.png
convert "$demo/images/right_front/$b" "$demo/images/left_front/$b" +append /tmp/voxarm_row2.png
convert /tmp/voxarm_row1.png /tmp/voxarm_row2.png -append screenshots/studio_boards.png

# The workbench in a real window (Xvfb, Vulkan on lavapipe) on the demo project: it visits
# every panel, tracks once for the Track panel, and saves screenshots/workbench_PANEL.png
# itself (`--screenshots`), then quits.
mkdir -p -m 0700 /tmp/xdg
export XDG_RUNTIME_DIR=/tmp/xdg
xvfb-run -a -s "-screen 0 1400x860x24" \
  "$bin" --project "$demo/project.json" --screenshots screenshots
rm -rf "$demo"
echo "screenshots regenerated"
