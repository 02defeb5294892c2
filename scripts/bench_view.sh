#!/bin/bash
# scripts/bench_view.sh [CLRT] - clrt view's frame times (docs/performance.md): default.json and
# armadillos.json at 640x360 and 1280x720, 1 spp a frame, on the host and on the best OpenCL
# device, each the medians of 100 frames after 10 of warm-up (--stats), under Xvfb. Needs the
# meshes (assets/fetch.sh) and xvfb-run; prints one line per run. Measures, asserts nothing.
set -euo pipefail
cd "$(dirname "$0")/.."
clrt=${1:-build/clrt}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for scene in default armadillos; do
  for size in "640 360" "1280 720"; do
    for dev in host cl; do
      set -- $size
      line=$(xvfb-run -a -s "-screen 0 1920x1080x24" "$clrt" view "assets/scenes/$scene.json" --width "$1" \
        --height "$2" --device "$dev" --exit-after 110 --screenshot "$out/shot.png" --stats | tail -1)
      echo "$scene ${1}x$2 $dev: $line"
    done
  done
done
