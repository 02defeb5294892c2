#!/usr/bin/env bash
# scripts/render_local.sh [JOBS] - a split render on this machine: every task of clrt_task.sh
# (same environment: SCENE, OUT_DIR, FRAMES, TILES, WIDTH, ...) as its own process, JOBS at a
# time (default: the core count) through xargs -P, then the tiles stitched. Each task's output
# is in OUT_DIR/logs/task_N.log. With GNU parallel the task step is the same one line:
#   seq 0 $(($(scripts/clrt_task.sh count) - 1)) | parallel -j JOBS scripts/clrt_task.sh
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
jobs="${1:-$(nproc)}"
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || { echo "render_local.sh: JOBS '$jobs' is not a positive number" >&2; exit 1; }
count="$("$here/clrt_task.sh" count)"
export LOG_DIR="${LOG_DIR:-${OUT_DIR:?render_local.sh: set OUT_DIR}/logs}"
if ! seq 0 $((count - 1)) | xargs -P "$jobs" -n 1 "$here/clrt_task.sh"; then
  for log in "$LOG_DIR"/task_*.log; do
    grep -H '^clrt' "$log" >&2 || true
  done
  echo "render_local.sh: some of the $count tasks failed (logs in $LOG_DIR)" >&2
  exit 1
fi
"$here/clrt_task.sh" stitch
