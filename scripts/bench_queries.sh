#!/usr/bin/env bash
# bench_queries.sh - the figures of the query API (issue #24), in one run: clrt trace's median
# of --reps passes for closest, all and count queries on the 871k dragon's camera and diffuse
# rays (host and PoCL), the cost of masks on the armadillos (the same scene with and without an
# instance mask), and contains' points per second (Python). Usage: scripts/bench_queries.sh [OUT]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
out=${1:-out/queries}
mkdir -p "$out"
clrt=build/clrt
reps=${REPS:-5}
median() { sed -n 's/.*trace median \([0-9.]*\) ms.*/\1/p' | tail -1; }
trace() {  # scene rays device query [mask]
  local extra=()
  [ -n "${5:-}" ] && extra=(--mask "$5")
  "$clrt" trace "$1" --rays "$2" --hits "$out/out.bin" --device "$3" --query "$4" --reps "$reps" "${extra[@]}" 2>&1 | median
}
pocl=$("$clrt" devices 2>/dev/null | sed -n 's/^ *\(cl:[0-9]*:[0-9]*\) .*pthread.*/\1/p' | head -1)
# the medium tree (no spatial splits: a device counts in one pass; with them it makes room and
# counts again, tests/test_queries.cpp), as clrt bench builds it
"$clrt" build assets/cache/dragon_871k.obj --quality medium -o "$out/dragon.clrt" > /dev/null
"$clrt" rays "$out/dragon.clrt" -o "$out/dragon_camera.rays" > /dev/null
"$clrt" rays "$out/dragon.clrt" --kind diffuse -o "$out/dragon_diffuse.rays" > /dev/null
echo "| rays | device | closest ms | all ms | count ms | hits a ray | closest, host:double ms |"
echo "|---|---|---|---|---|---|---|"
for kind in camera diffuse; do
  rays="$out/dragon_$kind.rays"
  for dev in host ${pocl:+$pocl}; do
    c=$(trace "$out/dragon.clrt" "$rays" "$dev" closest)
    a=$(trace "$out/dragon.clrt" "$rays" "$dev" all)
    n=$(trace "$out/dragon.clrt" "$rays" "$dev" count)
    per=$("$clrt" trace "$out/dragon.clrt" --rays "$rays" --hits "$out/out.bin" --device host --query count 2>&1 |
      sed -n 's/.* hits, \([0-9.]*\) a ray/\1/p')
    dbl=""
    [ "$dev" = host ] && dbl=$(trace "$out/dragon.clrt" "$rays" host:double closest)
    echo "| dragon $kind | $dev | $c | $a | $n | $per | $dbl |"
  done
done
# masks: every instance of the armadillos keeps all bits but one, which gets mask 2
python3 - assets/scenes/armadillos.json "$out/armadillos_masked.json" <<'PY'
import json, os, sys
src, dst = sys.argv[1], sys.argv[2]
s = json.load(open(src))
base = os.path.relpath(os.path.dirname(os.path.abspath(src)), os.path.dirname(os.path.abspath(dst)))
for m in s["meshes"]:
    m["file"] = os.path.join(base, m["file"])
s["instances"][0]["mask"] = 2
json.dump(s, open(dst, "w"))
PY
"$clrt" build assets/scenes/armadillos.json -o "$out/arm.clrt" > /dev/null
"$clrt" build "$out/armadillos_masked.json" -o "$out/arm_masked.clrt" > /dev/null
"$clrt" rays "$out/arm.clrt" -o "$out/arm_camera.rays" > /dev/null
"$clrt" rays "$out/arm.clrt" --kind shadow -o "$out/arm_shadow.rays" > /dev/null
echo
echo "| armadillos | device | closest, no masks ms | closest, masks ms | any (shadow), no masks ms | any, masks ms |"
echo "|---|---|---|---|---|---|"
for dev in host ${pocl:+$pocl}; do
  echo "| camera/shadow | $dev | $(trace "$out/arm.clrt" "$out/arm_camera.rays" "$dev" closest) |" \
    "$(trace "$out/arm_masked.clrt" "$out/arm_camera.rays" "$dev" closest 1) |" \
    "$(trace "$out/arm.clrt" "$out/arm_shadow.rays" "$dev" any) |" \
    "$(trace "$out/arm_masked.clrt" "$out/arm_shadow.rays" "$dev" any 1) |"
done
echo
PYTHONPATH=build/python /usr/bin/python3 - "$pocl" <<'PY'
import sys, time
import numpy as np
import clrt
path = "assets/cache/armadillo.obj"
scene = clrt.Scene.load(path)
v = np.array([[float(x) for x in line.split()[1:4]] for line in open(path) if line.startswith("v ")])
lo, hi = v.min(axis=0), v.max(axis=0)
p = np.random.default_rng(1).uniform(lo, hi, (200000, 3)).astype(np.float32)
for dev in ["host"] + ([sys.argv[1]] if sys.argv[1] else []):
    scene.contains(p[:1000], device=dev)
    best = min((lambda t: (scene.contains(p, device=dev), time.perf_counter() - t)[1])(time.perf_counter()) for _ in range(3))
    print(f"contains on the armadillo, {dev}: {len(p)} points in {best * 1e3:.0f} ms, {len(p) / best / 1e6:.2f} M points/s")
PY
