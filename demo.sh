#!/usr/bin/env bash
# demo.sh - set up (packages, meshes, build) and render the default scene.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"
scripts/setup.sh
mkdir -p out
./build/clrt render assets/scenes/default.json -o out/default.png --width 1280 --height 720 --spp 4
echo "wrote out/default.png"
