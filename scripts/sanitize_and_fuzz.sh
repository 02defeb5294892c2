#!/usr/bin/env bash
# Builds clrt and its tests with clang under AddressSanitizer + UndefinedBehaviorSanitizer
# (build-san/), runs the test suites there, then fuzzes the input paths (scene JSON,
# OBJ, .clrt, glTF) with libFuzzer for a seeded minute, starting from the committed corpus.
# Called by test.sh; skipped with a message where clang or its runtime is missing.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
CXX_SAN=$(command -v clang++-14 || command -v clang++ || true)
if [ -z "$CXX_SAN" ] || ! ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; then
  echo "sanitize_and_fuzz: SKIPPED: clang++ with the libFuzzer runtime (libclang-rt-14-dev) not found"
  exit 0
fi
if [ -f build-san/CMakeCache.txt ] && ! grep -qxF "CMAKE_HOME_DIRECTORY:INTERNAL=$(pwd -P)" build-san/CMakeCache.txt; then
  rm -rf build-san
fi
if [ ! -f build-san/CMakeCache.txt ]; then
  cmake -S . -B build-san -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$CXX_SAN" \
    -DCLRT_SANITIZE=ON -DCLRT_FUZZ=ON > /dev/null
fi
echo "sanitize_and_fuzz: building build-san/ (clang, ASan + UBSan)"
cmake --build build-san -j2 > build-san/build.log 2>&1 || { tail -40 build-san/build.log; exit 1; }
# Every suite under the sanitizers, the OpenCL ones included (the drivers run inside the
# sanitized process; their own code is not instrumented, ours is). Only the clang syntax checks
# of the kernels are left out: they do not run clrt code. A process that loads the OpenCL
# drivers cannot be leak-checked: LeakSanitizer dies at exit walking the dynamic TLS of the
# libraries the ICD loader dlopens (PoCL's, Mesa's), and PoCL and its LLVM leak whenever they
# compile a kernel. So the tests that may open an OpenCL device carry the ctest label "opencl"
# (the doctest suite "opencl", tests/doctest_labels.cmake; LABELS on the scripted tests) and run
# with leak checking off (ASan and UBSan still on); every other test runs with it on and with
# CLRT_TEST_FORBID_OPENCL=1, under which clrt aborts, saying so, at its first OpenCL call: a
# test that opens a device without the label fails here instead of crashing LeakSanitizer.
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# the ray-mix suites trace a quarter of their rays here (tests/oracle.cc test_rays); the
# first pass of test.sh traces them all
export CLRT_TEST_RAY_SCALE=0.25
# The two groups run side by side, so that each one's last long suites overlap the other's
# work instead of leaving a core idle (310 s one after the other in a fresh run); the OpenCL
# group's report follows the other's.
opencl_log=build-san/ctest-opencl.log
(cd build-san && ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 ctest --output-on-failure -j2 -L '^opencl$') \
  > "$opencl_log" 2>&1 &
opencl_pid=$!
plain_status=0 opencl_status=0
(cd build-san && CLRT_TEST_FORBID_OPENCL=1 ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
  ctest --output-on-failure -j2 -LE '^opencl$' -E '^opencl_c') || plain_status=$?
wait "$opencl_pid" || opencl_status=$?
cat "$opencl_log"
if [ "$plain_status" -ne 0 ] || [ "$opencl_status" -ne 0 ]; then
  echo "sanitize_and_fuzz: the sanitizer build's suites failed (exit $plain_status, OpenCL group $opencl_status)"
  exit 1
fi
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
# Fuzzing: seeds are the corpus files, each prefixed by the byte that selects its parser (byte 4
# for glTF, as for the glTF seeds in tests/fuzz/seeds/gltf_*); all share the same seeded minute.
corpus=build-san/fuzz-corpus
rm -rf "$corpus" && mkdir -p "$corpus"
for f in tests/corpus/*.json; do { printf '\x00'; cat "$f"; } > "$corpus/json_$(basename "$f")"; done
for f in tests/corpus/*.obj; do { printf '\x01'; cat "$f"; } > "$corpus/obj_$(basename "$f")"; done
for f in tests/corpus/*.gltf; do { printf '\x04'; cat "$f"; } > "$corpus/gltf_$(basename "$f")"; done
for f in tests/fuzz/seeds/*; do [ -f "$f" ] && cp "$f" "$corpus/"; done
echo "sanitize_and_fuzz: fuzzing scene JSON / OBJ / .clrt / glTF loaders for 60 s (seed 1)"
status=0
CLRT_TEST_FORBID_OPENCL=1 build-san/fuzz_inputs -seed=1 -max_total_time=60 -max_len=65536 -rss_limit_mb=4096 -print_final_stats=1 \
  "$corpus" > build-san/fuzz.log 2>&1 || status=$?
grep -E "^#[0-9]+ +DONE|stat::number_of_executed_units|stat::new_units_added|stat::peak_rss|ERROR|SUMMARY" build-san/fuzz.log || true
if [ "$status" -ne 0 ]; then tail -40 build-san/fuzz.log; echo "sanitize_and_fuzz: the fuzzer found a problem (exit $status)"; exit 1; fi
echo "sanitize_and_fuzz: clean"
