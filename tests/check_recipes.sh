#!/usr/bin/env bash
# tests/check_recipes.sh SCRIPTS_DIR - the shell recipes of a split render parse (bash -n), and
# the Slurm script is an array job that hands its task id to clrt_task.sh. One line per
# problem, exit 1.
set -uo pipefail
dir="$1"
status=0
for f in clrt_task.sh render_local.sh slurm_render.sbatch; do
  bash -n "$dir/$f" || { echo "$dir/$f: bash -n failed" >&2; status=1; }
done
grep -q '^#SBATCH ' "$dir/slurm_render.sbatch" || { echo "$dir/slurm_render.sbatch: no #SBATCH lines" >&2; status=1; }
grep -q 'clrt_task.sh "${SLURM_ARRAY_TASK_ID' "$dir/slurm_render.sbatch" ||
  { echo "$dir/slurm_render.sbatch: does not pass SLURM_ARRAY_TASK_ID to clrt_task.sh" >&2; status=1; }
exit $status
