#!/usr/bin/env bash
# scripts/clrt_task.sh - one task of a render split into frames and tiles, for any scheduler:
# Slurm array jobs (slurm_render.sbatch), Kubernetes Indexed Jobs (k8s_render_job.yaml) and
# local processes (render_local.sh) all call it with their task index.
#
#   clrt_task.sh count    how many tasks the settings make (frames x tiles)
#   clrt_task.sh INDEX    task INDEX (0-based): frame FIRST + INDEX / tiles, tile INDEX % tiles
#   clrt_task.sh stitch   assembles every frame's tiles (nothing to do for TILES=1x1)
#
# Settings come from the environment, so every scheduler passes them the same way:
#   SCENE      scene file (required)
#   OUT_DIR    output directory (required): frames OUT_DIR/frame_NNNN.png, tiles and their
#              sidecars OUT_DIR/tiles/frame_NNNN_tile_NNN.png(.tile.json)
#   FRAMES     A:B, frames A..B-1 (default 0:1)
#   TILES      CxR, C columns and R rows of tiles per frame (default 1x1: whole frames)
#   WIDTH HEIGHT SPP SEED DEPTH   the render's settings (defaults 640 360 1 1 3, clrt's)
#   CLRT       the clrt binary (default: clrt on PATH, else build/clrt of this checkout)
#   CLRT_ARGS  more clrt render arguments, e.g. "--device host --verbose"
#   LOG_DIR    where set, task INDEX writes its output to LOG_DIR/task_INDEX.log
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
die() { echo "clrt_task.sh: $*" >&2; exit 1; }
number() {  # name value: a whole number
  [[ "$2" =~ ^[0-9]{1,9}$ ]] || die "$1 '$2' is not a whole number"
  echo $((10#$2))
}

: "${SCENE:?clrt_task.sh: set SCENE to the scene file}" "${OUT_DIR:?clrt_task.sh: set OUT_DIR}"
FRAMES="${FRAMES:-0:1}" TILES="${TILES:-1x1}"
[[ "$FRAMES" =~ ^([0-9]+):([0-9]+)$ ]] || die "FRAMES '$FRAMES' is not A:B"
first=$(number FRAMES "${BASH_REMATCH[1]}") end=$(number FRAMES "${BASH_REMATCH[2]}")
((first < end)) || die "FRAMES '$FRAMES' is empty (A:B renders A..B-1)"
[[ "$TILES" =~ ^([0-9]+)x([0-9]+)$ ]] || die "TILES '$TILES' is not CxR"
cols=$(number TILES "${BASH_REMATCH[1]}") rows=$(number TILES "${BASH_REMATCH[2]}")
((cols > 0 && rows > 0)) || die "TILES '$TILES' has no tiles"
width=$(number WIDTH "${WIDTH:-640}") height=$(number HEIGHT "${HEIGHT:-360}")
((cols <= width && rows <= height)) || die "TILES '$TILES' has more tiles than the ${width}x${height} image has pixels"
tiles=$((cols * rows)) count=$(((end - first) * cols * rows))
if [ -z "${CLRT:-}" ]; then
  CLRT="$(command -v clrt || echo "$here/../build/clrt")"
fi
settings=(--width "$width" --height "$height" --spp "$(number SPP "${SPP:-1}")" --seed "$(number SEED "${SEED:-1}")"
          --depth "$(number DEPTH "${DEPTH:-3}")")
read -r -a extra <<<"${CLRT_ARGS:-}"
tile_png() { printf '%s/tiles/frame_%04d_tile_%03d.png' "$OUT_DIR" "$1" "$2"; }

case "${1:-}" in
  count)
    echo "$count" ;;
  stitch)
    ((tiles > 1)) || exit 0
    for ((f = first; f < end; f++)); do
      pngs=()
      for ((t = 0; t < tiles; t++)); do pngs+=("$(tile_png "$f" "$t")"); done
      "$CLRT" stitch -o "$(printf '%s/frame_%04d.png' "$OUT_DIR" "$f")" "${pngs[@]}"
    done ;;
  *)
    index=$(number INDEX "${1:-}")
    ((index < count)) || die "task $index is past the last task, $((count - 1))"
    frame=$((first + index / tiles)) t=$((index % tiles))
    mkdir -p "$OUT_DIR/tiles"
    if [ -n "${LOG_DIR:-}" ]; then mkdir -p "$LOG_DIR" && exec >"$LOG_DIR/task_$index.log" 2>&1; fi
    if ((tiles == 1)); then
      exec "$CLRT" render "$SCENE" "${settings[@]}" "${extra[@]}" --frames "$frame:$((frame + 1))" \
        -o "$(printf '%s/frame_%04d.png' "$OUT_DIR" "$frame")"
    fi
    # Column c spans [c W / C, (c + 1) W / C): tiles differ by at most one pixel.
    c=$((t % cols)) r=$((t / cols))
    x0=$((c * width / cols)) x1=$(((c + 1) * width / cols)) y0=$((r * height / rows)) y1=$(((r + 1) * height / rows))
    exec "$CLRT" render "$SCENE" "${settings[@]}" "${extra[@]}" --frames "$frame:$((frame + 1))" \
      --tile "$x0,$y0,$((x1 - x0)),$((y1 - y0))" -o "$(tile_png "$frame" "$t")" ;;
esac
