#!/usr/bin/env bash
# scripts/measure_api_paths.sh [SCENE] [REPS] - one ray file traced through the three ways into
# clrt, one after the other: `clrt trace --reps`, the C++ API (examples/consumer/trace_rays,
# built against the installed package by ctest install:consumer) and the Python module
# (python/bench_module.py). Host tracer. The figures of docs/library.md, "Measured".
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scene=${1:-assets/cache/dragon_871k.obj} reps=${2:-5}
rays=out/rays_1m.bin
mkdir -p out
[ -f "$rays" ] || build/clrt rays "$scene" --kind camera --width 1000 --height 1000 -o "$rays"
trace_rays=build/tests/install_check/consumer/trace_rays
[ -x "$trace_rays" ] || (cd build && ctest -R install:consumer > /dev/null)
echo "== clrt trace --reps $reps (host)"
build/clrt trace "$scene" --rays "$rays" --hits out/hits_1m.bin --device host --reps "$reps" | tail -2
echo "== C++ API (the installed package: examples/consumer/trace_rays)"
"$trace_rays" "$scene" "$rays" "$reps" host
echo "== Python module (python/bench_module.py)"
PYTHONPATH=build/python /usr/bin/python3 python/bench_module.py "$scene" "$rays" --reps "$reps"
