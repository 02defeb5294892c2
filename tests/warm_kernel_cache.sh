#!/usr/bin/env bash
# warm_kernel_cache.sh CLRT ASSET_DIR - the ctest fixture "kernel_cache", not a test: traces a
# small one-mesh scene and a small two-level scene with clrt bench (every layout, on the host
# and on every OpenCL implementation, packets too), so that PoCL's and Mesa's kernel caches hold
# those kernel variants before the device suites, which run two at a time, would each compile
# them. From a cold cache the variants take about 50 s to build once; without the fixture
# several suites built them side by side. Fails only where clrt bench fails.
set -euo pipefail
clrt=$1
assets=$2
export RUSTICL_ENABLE=${RUSTICL_ENABLE:-llvmpipe}  # as test_main.cc does for the test binaries
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
if ! "$clrt" bench "$assets/cache/bunny.obj" "$assets/scenes/mixed.json" --width 32 --height 18 --reps 1 \
     --layout all --no-embree --json "$out/bench.json" > "$out/log" 2>&1; then
  cat "$out/log"
  exit 1
fi
echo "kernel caches warm: $(grep -c '"name"' "$out/bench.json") tracer entries built"
