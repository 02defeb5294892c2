#!/usr/bin/env bash
# test.sh - set up (packages, meshes, build) and run the test suite.
# Extra arguments go to ctest, e.g. ./test.sh -R bvh -V
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"
scripts/setup.sh
cd build
export CLRT_REQUIRE_OPENCL=1
exec ctest --output-on-failure -j2 "$@"
