#!/usr/bin/env bash
# scripts/measure_split.sh [SCENE] - the figures of docs/split-renders.md's report: one
# process against 4 processes of scripts/render_local.sh (2x2 tiles of 1280x720, 4 spp; then 4
# frames of an animation), on the host and on OpenCL (--device cl), 3 rounds each, every split
# image compared byte for byte with the one-process image; then the per-task overhead of a lone
# tile from clrt's -v timings, with PoCL's kernel cache warm and cold. Writes under out/measure.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scene="${1:-assets/scenes/default.json}" anim="${ANIM:-assets/scenes/armadillos.json}"
clrt=build/clrt out=out/measure
size=(--width 1280 --height 720 --spp 4)
mkdir -p "$out"
secs() { local s e; s=$(date +%s%N); "$@" > "$out/last.log" 2>&1; e=$(date +%s%N); echo "$(((e - s) / 1000000))"; }
same() { cmp -s "$1" "$2" && echo identical || echo DIFFERENT; }
for dev in host cl; do
  for round in 1 2 3; do
    rm -rf "$out/split"
    one=$(secs "$clrt" render "$scene" -o "$out/one.png" "${size[@]}" --device $dev)
    split=$(secs env SCENE="$scene" OUT_DIR="$out/split" WIDTH=1280 HEIGHT=720 SPP=4 TILES=2x2 \
            CLRT="$clrt" CLRT_ARGS="--device $dev -v" scripts/render_local.sh 4)
    tile=$(secs "$clrt" render "$scene" -o "$out/tile.png" "${size[@]}" --device $dev --tile 640,360,640,360)
    echo "$dev round $round: 1 process ${one} ms, 4 processes (2x2 tiles) ${split} ms" \
         "($(same "$out/one.png" "$out/split/frame_0000.png")), one tile alone ${tile} ms; load $(cut -d' ' -f1 /proc/loadavg)"
  done
  echo "$dev: the 4 tasks of the last split (-v):"
  grep -h "loaded\|scene hash\|kernel compile" "$out"/split/logs/task_*.log | sed 's/^/  /'
done
for round in 1 2 3; do
  rm -rf "$out/anim" "$out/anim_one" && mkdir -p "$out/anim_one"
  one=$(secs "$clrt" render "$anim" -o "$out/anim_one/frame_%04d.png" --frames 4 --device host)
  split=$(secs env SCENE="$anim" OUT_DIR="$out/anim" FRAMES=0:4 CLRT="$clrt" CLRT_ARGS="--device host" \
          scripts/render_local.sh 4)
  s=identical
  for f in 0 1 2 3; do
    [ "$(same "$out/anim_one/frame_000$f.png" "$out/anim/frame_000$f.png")" = identical ] || s=DIFFERENT
  done
  echo "frames 0:4 of $anim, 640x360: 1 process ${one} ms, 4 processes (a frame each) ${split} ms ($s)"
done
echo "a lone tile, -v (PoCL kernel cache warm, then cold):"
for cache in warm cold; do
  env_args=()
  [ $cache = cold ] && env_args=(POCL_CACHE_DIR="$(mktemp -d)")
  for dev in host cl; do
    [ $dev = host ] && [ $cache = cold ] && continue
    env "${env_args[@]}" "$clrt" render "$scene" -o "$out/tile.png" "${size[@]}" --device $dev -v \
      --tile 640,360,640,360 | grep "loaded\|scene hash\|kernel compile" | sed "s/^/  $dev, $cache: /"
  done
done
start=$(date +%s%N)
"$clrt" stitch -o "$out/stitched.png" "$out"/split/tiles/*.png | sed 's/^/  /'
echo "stitch of the 4 tiles: $((($(date +%s%N) - start) / 1000000)) ms wall"
