#!/usr/bin/env bash
# test.sh - set up (packages, meshes, build) and run the test suite: every ctest suite of
# build/, then the sanitizer build with every suite again and a minute of fuzzing
# (scripts/sanitize_and_fuzz.sh). Extra arguments go to ctest, e.g. ./test.sh -R bvh -V
# (with arguments the sanitizer stage is skipped).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"
scripts/setup.sh
export CLRT_REQUIRE_OPENCL=1
(cd build && ctest --output-on-failure -j2 "$@")
if [ "$#" -eq 0 ]; then
  scripts/sanitize_and_fuzz.sh
fi
