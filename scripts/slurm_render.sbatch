#!/usr/bin/env bash
# scripts/slurm_render.sbatch - a split render as a Slurm array job: array task i runs task i
# of clrt_task.sh (one frame, or one tile of one frame). Submit from the checkout, with the
# settings of clrt_task.sh in the environment (sbatch exports it by default), e.g.:
#   export SCENE=assets/scenes/default.json OUT_DIR=$PWD/out/split FRAMES=0:240 TILES=1x1
#   n=$(scripts/clrt_task.sh count)
#   job=$(sbatch --parsable --array=0-$((n - 1)) scripts/slurm_render.sbatch)
#   sbatch --dependency=afterok:$job --wrap 'scripts/clrt_task.sh stitch'   # for TILES other than 1x1
# (--array=0-$((n - 1))%100 runs at most 100 at a time.) OUT_DIR must be on a file system every
# node sees.
#SBATCH --job-name=clrt-render
#SBATCH --cpus-per-task=2
#SBATCH --output=clrt-render-%A_%a.log
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
exec scripts/clrt_task.sh "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=0-N}"
