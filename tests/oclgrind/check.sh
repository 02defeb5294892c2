#!/usr/bin/env bash
# tests/oclgrind/check.sh - kernel memory safety: runs the real clrt binary under Oclgrind (an
# OpenCL device simulator that reports out-of-bounds, uninitialised and racy accesses and API
# misuse) on tiny scenes, one case per kernel variant. A case fails on a nonzero exit, on
# anything Oclgrind (or clrt) writes to stderr, which is printed, if it did not run on the
# Oclgrind device, or if its output differs from the host tracer's (trace and render cases).
#
# usage: check.sh CLRT WORK_DIR CASE   CASE: setup (scenes, device and layout probes), list,
#                                      one of the cases below, or all (setup and every case)
# ctest runs setup once (a fixture) and each case as its own test (tests/CMakeLists.txt).
# Exit 77 (ctest: skipped) where oclgrind is missing, unless CLRT_REQUIRE_OPENCL=1.
#
# clrt runs in the environment the oclgrind wrapper gives a program (asked of the wrapper, so
# it follows the package's paths; its --check-api --data-races --uninitialized), with two
# additions: the kernels build with -cl-opt-disable (Oclgrind 21.10's uninitialised-value
# plugin stops with "Unsupported instruction: freeze" on LLVM's optimised integer division),
# and $OCLGRIND_FILL_SHIM (fill_as_write.cpp, default CLRT's dir/tests/libclrt_oclgrind_fill.so)
# is preloaded ahead of Oclgrind's runtime, so that buffers cleared with clEnqueueFillBuffer
# count as initialised (Oclgrind 21.10 marks only host writes).
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
assets="$here/../../assets"
[ "$#" -eq 3 ] || { echo "usage: $0 CLRT WORK_DIR CASE|setup|list|all"; exit 2; }
CLRT="$1" WORK="$2" CASE="$3"

# BVH layouts, in one place. A command whose --help has no --layout runs once, with its
# default. One that has it runs once per layout its help lists (a CLI11 set "{binary,wide}" or
# "binary|wide"), or per layout named here where the help lists none in those forms; every
# layout used must be accepted by a host run of the command, and every one named here must be used.
LAYOUTS="binary wide compressed"

# Every case: "name|clrt arguments"; {S} is the scene directory, {O} the case's output directory.
# Variants covered: trace.cl tlas and single, each without and with RT_OCCLUSION, on camera rays
# and on invalid/edge rays, in the single-ray walks of CPU devices (CLRT_TEST_GPU_WALK=0: the
# simulator says it is a GPU); the same in the walks a GPU gets (RT_GPU: cases named *_gpu run
# with CLRT_TEST_GPU_WALK=1); bench --methods adds RT_PLAIN_SLAB, RT_PLAIN_TRIANGLE and both (with
# RT_OCCLUSION) on a tlas and a single scene; render.cl with RT_NORMALS RT_TEXTURES RT_MIRROR
# RT_OCCLUSION (tlas and single), without lights (no RT_OCCLUSION, geometric normals), with no
# instances at all, and one renderer kept across two animation frames.
CASES=(
  "trace_tlas|trace {S}/full.json --rays {S}/full.rays --hits {O}/hits.bin"
  "trace_tlas_occlusion|trace {S}/full.json --rays {S}/full.rays --hits {O}/occ.bin --occlusion"
  "trace_single|trace {S}/sphere.obj --rays {S}/sphere.rays --hits {O}/hits.bin"
  "trace_single_occlusion|trace {S}/sphere.obj --rays {S}/sphere.rays --hits {O}/occ.bin --occlusion"
  "trace_odd_rays|trace {S}/full.json --rays {S}/odd.rays --hits {O}/occ.bin --occlusion"
  "trace_odd_rays_single|trace {S}/sphere.obj --rays {S}/odd.rays --hits {O}/hits.bin"
  "trace_tlas_gpu|trace {S}/full.json --rays {S}/full.rays --hits {O}/hits.bin"
  "trace_tlas_occlusion_gpu|trace {S}/full.json --rays {S}/odd.rays --hits {O}/occ.bin --occlusion"
  "trace_single_gpu|trace {S}/sphere.obj --rays {S}/sphere.rays --hits {O}/hits.bin"
  "bench_methods|bench {S}/full.json {S}/sphere.obj --methods --no-embree --width 6 --height 4 --reps 1"
  "render_full|render {S}/full.json -o {O}/full.png --width 16 --height 12 --spp 1 --depth 3"
  "render_full_gpu|render {S}/full.json -o {O}/full.png --width 16 --height 12 --spp 1 --depth 3"
  "render_single|render {S}/single.json -o {O}/single.png --width 16 --height 12 --spp 1 --depth 2"
  "render_dark|render {S}/dark.json -o {O}/dark.png --width 16 --height 12 --spp 1"
  "render_empty|render {S}/empty.json -o {O}/empty.png --width 8 --height 6 --spp 1"
  "render_frames|render {S}/full.json -o {O}/frame_%d.png --frames 2 --width 8 --height 6 --spp 2 --depth 1"
  "render_tile|render {S}/full.json -o {O}/tile_%d.png --frames 1:3 --tile 5,3,7,6 --width 16 --height 12 --spp 2"
)

fail() { echo "oclgrind check: FAILED: $*"; exit 1; }

if [ "$CASE" = list ]; then
  for c in "${CASES[@]}"; do echo "${c%%|*}"; done
  exit 0
fi
OCLGRIND="${OCLGRIND:-oclgrind}"  # the wrapper, by name or path
if ! command -v "$OCLGRIND" > /dev/null 2>&1; then
  [ "${CLRT_REQUIRE_OPENCL:-0}" = 1 ] && fail "oclgrind not found (scripts/setup.sh installs it)"
  echo "oclgrind check: SKIPPED: oclgrind not found (apt-get install oclgrind)"
  exit 77
fi
[ -x "$CLRT" ] || fail "no clrt binary at $CLRT"
scenes="$WORK/scenes"
shim="${OCLGRIND_FILL_SHIM:-$(dirname "$CLRT")/tests/libclrt_oclgrind_fill.so}"
[ -f "$shim" ] || fail "no $shim (the clrt_oclgrind_fill target of tests/CMakeLists.txt)"

ocl_env=()
while IFS= read -r line; do
  case "$line" in
    LD_PRELOAD=*) ocl_env+=("LD_PRELOAD=$shim:${line#LD_PRELOAD=}") ;;
    LD_LIBRARY_PATH=* | OCLGRIND_*=*) ocl_env+=("$line") ;;
  esac
done < <("$OCLGRIND" --check-api --data-races --uninitialized --num-threads 1 --build-options -cl-opt-disable env)
grep -q "LD_PRELOAD=$shim:.*liboclgrind" <<<"${ocl_env[*]}" ||
  fail "cannot tell the environment oclgrind runs programs in (got: ${ocl_env[*]})"
under_oclgrind() { env "${ocl_env[@]}" "$@"; }

# The layouts to run `clrt $1` with, one per line ("default": without --layout).
layouts_of() {
  local help text listed="" w
  help="$("$CLRT" "$1" --help 2>&1)" || fail "clrt $1 --help: $help"
  # the --layout entry: its line and the wrapped lines after it, up to the next option
  text="$(awk '/^ *-/ { on = /--layout([^a-z-]|$)/ } on' <<<"$help" | tr '\n' ' ')"
  if [ -z "$text" ]; then echo default; return; fi
  if [[ "$text" =~ \{([^}]*)\} ]]; then
    listed="$(tr ',' '\n' <<<"${BASH_REMATCH[1]}" | sed 's/->.*//; s/[" ]//g')"
  elif [[ "$text" =~ ([A-Za-z0-9_]+(\|[A-Za-z0-9_]+)+) ]]; then
    listed="$(tr '|' '\n' <<<"${BASH_REMATCH[1]}")"
  else
    listed="$LAYOUTS"
  fi
  for w in $LAYOUTS; do
    grep -qx "$w" <<<"$listed" || fail "layout '$w' (LAYOUTS in $0) is not among those clrt $1 --help lists: $text"
  done
  # each must be accepted: one host run of the command on the sphere, a few rays
  local probe=("$scenes/sphere.obj" --layout)
  for w in $listed; do
    case "$1" in
      trace) "$CLRT" trace "${probe[@]}" "$w" --rays "$scenes/odd.rays" --hits "$WORK/probe.bin" --device host ;;
      render) "$CLRT" render "${probe[@]}" "$w" -o "$WORK/probe.png" --width 2 --height 2 --device host ;;
      *) "$CLRT" "$1" "${probe[@]}" "$w" --device none --no-embree --width 2 --height 2 --reps 1 ;;
    esac > "$WORK/probe.txt" 2>&1 || fail "clrt $1 --layout $w (listed by its --help) is refused: $(tail -n 3 "$WORK/probe.txt")"
  done
  echo "$listed"
}

if [ "$CASE" = setup ]; then
  rm -rf "$WORK"
  mkdir -p "$scenes" || fail "cannot create $WORK"
  python3 "$here/make_scenes.py" "$scenes" "$assets" || fail "make_scenes.py"
  "$CLRT" rays "$scenes/full.json" -o "$scenes/full.rays" --width 24 --height 18 > /dev/null || fail "clrt rays"
  "$CLRT" rays "$scenes/sphere.obj" -o "$scenes/sphere.rays" --width 24 --height 18 > /dev/null || fail "clrt rays"
  # Oclgrind replaces the ICD loader: its device must be the only one, or the cases would run
  # on another driver.
  out="$(under_oclgrind "$CLRT" devices 2>&1)" || fail "clrt devices under oclgrind: $out"
  echo "$out"
  if [ "$(grep -c "^platform" <<<"$out")" != 1 ] || ! grep -q "^platform 0: Oclgrind" <<<"$out"; then
    fail "clrt devices under oclgrind lists other platforms than Oclgrind's"
  fi
  for cmd in trace render bench; do
    l="$(layouts_of $cmd)" || { echo "$l"; exit 1; }
    echo "oclgrind check: clrt $cmd layouts: ${l//$'\n'/ }"
  done
  exit 0
fi
if [ "$CASE" = all ]; then
  "$0" "$CLRT" "$WORK" setup || exit 1
  status=0
  for c in "${CASES[@]}"; do "$0" "$CLRT" "$WORK" "${c%%|*}" || status=1; done
  exit $status
fi

args=""
for c in "${CASES[@]}"; do [ "${c%%|*}" = "$CASE" ] && args="${c#*|}"; done
[ -n "$args" ] || fail "unknown case '$CASE' (see: $0 CLRT DIR list)"
[ -f "$scenes/full.rays" ] || fail "no scenes in $scenes: run the setup case first"
cmd="${args%% *}"
layouts="$(layouts_of "$cmd")" || { echo "$layouts"; exit 1; }

# The case's words with {S} (scenes) and {O} (an output directory) filled in, into argv.
expand() {
  local w
  argv=()
  for w in $args; do
    w="${w//\{S\}/$scenes}"
    argv+=("${w//\{O\}/$1}")
  done
  [ "$layout" = default ] || argv+=(--layout "$layout")
}

status=0
for layout in $layouts; do
  out="$WORK/$CASE-$layout"
  rm -rf "$out" && mkdir -p "$out/host"
  expand "$out"
  label="$CASE, layout $layout: clrt ${argv[*]} --device cl:0:0"
  t0=$(date +%s%N)
  gpu_walk=0
  [[ "$CASE" == *_gpu ]] && gpu_walk=1
  under_oclgrind CLRT_TEST_GPU_WALK=$gpu_walk "$CLRT" "${argv[@]}" --device cl:0:0 > "$out/stdout.txt" 2> "$out/stderr.txt"
  rc=$?
  t1=$(date +%s%N)
  if [ "$rc" -ne 0 ] || [ -s "$out/stderr.txt" ]; then
    reports=$(grep -cE "^[A-Z][A-Za-z -]+(read|write|race|value|error|ERROR)" "$out/stderr.txt")
    echo "oclgrind check: FAILED: $label: exit status $rc, $reports reports; stderr (first 200 lines of $out/stderr.txt):"
    head -n 200 "$out/stderr.txt"
    echo "---- stdout (last 10 lines)"
    tail -n 10 "$out/stdout.txt"
    status=1
    continue
  fi
  if ! grep -q "Oclgrind" "$out/stdout.txt"; then
    echo "oclgrind check: FAILED: $label did not run on the Oclgrind device:"
    tail -n 10 "$out/stdout.txt"
    status=1
    continue
  fi
  grep -E "variant" "$out/stdout.txt" | sort -u
  got_gpu_walk=0
  grep -qE "^(kernel variant|variant:) .*GPU walk" "$out/stdout.txt" && got_gpu_walk=1
  if [ "$got_gpu_walk" != "$gpu_walk" ]; then
    echo "oclgrind check: FAILED: $label: the kernel variant is not the walk asked for (GPU walk: $gpu_walk):"
    grep -E "variant" "$out/stdout.txt"
    status=1
    continue
  fi
  # The simulated device against the host tracer: the same hits, occlusion bytes and pixels.
  same=1
  if [ "$cmd" != bench ]; then
    expand "$out/host"
    if ! "$CLRT" "${argv[@]}" --device host > "$out/host/stdout.txt" 2>&1; then
      echo "oclgrind check: FAILED: $label: the host run failed:"
      tail -n 5 "$out/host/stdout.txt"
      same=0
    fi
    for f in "$out"/host/*; do
      name="$(basename "$f")"
      # a tile's sidecar names the device that rendered it
      [ "$name" = stdout.txt ] || [[ "$name" == *.tile.json ]] || cmp -s "$f" "$out/$name" ||
        { echo "oclgrind check: FAILED: $label: $name differs from the host tracer's ($f)"; same=0; }
    done
  fi
  [ "$same" = 1 ] || { status=1; continue; }
  echo "oclgrind check: ok $label ($(( (t1 - t0) / 1000000 )) ms)"
done
exit $status
