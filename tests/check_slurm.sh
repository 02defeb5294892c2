#!/usr/bin/env bash
# tests/check_slurm.sh CLRT SOURCE_DIR - the Slurm recipe of docs/split-renders.md on a real
# Slurm: munged, slurmctld and slurmd started here as a one-node cluster (configuration, key,
# state, spool, logs and pid files in a temporary folder; loopback addresses, free ports, a
# munge socket of its own, so a system munged or Slurm is left alone), the recipe's two sbatch
# lines run from SOURCE_DIR (an array job over 2 frames of 2x2 tiles, then the stitch job after
# it), and the stitched frames compared byte for byte with one process's `clrt render --frames
# 0:2`.
# Exit 0 when they match, 1 on a failure, 77 (a skip, with its reason) where a daemon cannot
# start: not root, no slurm-wlm or munge. The daemons are stopped on every exit path.
# shellcheck disable=SC2016  # the recipe's sbatch lines are matched with their $ as they are
set -euo pipefail
clrt="$(realpath "$1")" src="$(realpath "$2")"
skip() { echo "SKIPPED: $*"; exit 77; }
fail() { echo "check_slurm.sh: $*" >&2; exit 1; }
# Well under ctest's TIMEOUT (300 s), so that the trap below still runs on a hang.
deadline=$((SECONDS + 200))

((EUID == 0)) || skip "not root (slurmd, SlurmUser=root here, must be root to start jobs as their user)"
for tool in munged mungekey munge unmunge slurmctld slurmd sbatch scontrol sinfo squeue scancel python3; do
  command -v "$tool" >/dev/null || skip "no $tool on the PATH (slurm-wlm and munge, from scripts/setup.sh)"
done
# Nothing of a Slurm this may run under: its job's variables, sbatch's input ones.
while read -r name; do unset "$name"; done < <(compgen -e | grep -E '^(SLURM|SBATCH)_' || true)
node="$(hostname -s)"
[ -n "$node" ] || skip "hostname -s is empty (slurmd names its node after it)"

tmp="$(mktemp -d "${TMPDIR:-/tmp}/clrt-slurm.XXXXXX")"
chmod 711 "$tmp"  # munged wants its socket's folder searchable by every user (not listable)
submitted=()
stop() {  # pid file: TERM the daemon it names and wait for it to go, KILL after 10 s
  local pid
  pid="$(cat "$1" 2>/dev/null)" || return 0
  [[ "$pid" =~ ^[0-9]+$ ]] && kill -0 "$pid" 2>/dev/null || return 0
  kill -TERM "$pid" 2>/dev/null || return 0
  for _ in $(seq 50); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.2
  done
  echo "check_slurm.sh: $(basename "$1" .pid) ($pid) ignored TERM, killed" >&2
  kill -KILL "$pid" 2>/dev/null || true
}
cleanup() {
  local status=$?
  trap - EXIT INT TERM HUP
  if ((${#submitted[@]})) && ((status != 0)); then
    timeout 10 scancel "${submitted[@]}" 2>/dev/null || true
    for _ in $(seq 20); do
      [ -z "$(timeout 5 squeue -h -j "$(IFS=,; echo "${submitted[*]}")" 2>/dev/null)" ] && break
      sleep 0.5
    done
  fi
  stop "$tmp/slurmd.pid"
  stop "$tmp/slurmctld.pid"
  stop "$tmp/munged.pid"
  rm -rf "$tmp"
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT TERM HUP
show_log() {  # file: its last lines on stderr
  [ -s "$1" ] && { echo "--- last lines of $(basename "$1")" >&2; tail -n 15 "$1" >&2; }
  return 0
}

start=$SECONDS
sock="$tmp/munge.socket"
mungekey --create --keyfile="$tmp/munge.key" >/dev/null 2>&1 ||
  dd if=/dev/urandom of="$tmp/munge.key" bs=1024 count=1 status=none
chmod 600 "$tmp/munge.key"
if ! munged --socket="$sock" --key-file="$tmp/munge.key" --pid-file="$tmp/munged.pid" \
     --log-file="$tmp/munged.log" --seed-file="$tmp/munged.seed" </dev/null >"$tmp/munged.out" 2>&1 ||
   ! munge --socket="$sock" -n | unmunge --socket="$sock" >/dev/null 2>&1; then
  cat "$tmp/munged.out" >&2
  show_log "$tmp/munged.log"
  skip "munged does not start, or its credentials do not decode (log above)"
fi

read -r ctld_port slurmd_port < <(python3 -c '
import socket
held = [socket.socket() for _ in range(2)]
for s in held: s.bind(("127.0.0.1", 0))
print(*(s.getsockname()[1] for s in held))')
# The node as slurmd finds it (CPUs, sockets, memory), so that it does not drain it.
hardware="$(slurmd -C | head -n 1 | sed -n "s/^NodeName=[^ ]* //p")"
[ -n "$hardware" ] || skip "slurmd -C does not describe this node"
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/logs" "$tmp/out" "$tmp/one"
export SLURM_CONF="$tmp/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=clrt-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
MinJobAge=600
PlugStackConfig=$tmp/plugstack.conf
NodeName=$node NodeAddr=127.0.0.1 $hardware State=UNKNOWN
PartitionName=clrt Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -f "$SLURM_CONF" </dev/null >"$tmp/slurmctld.out" 2>&1 ||
  { cat "$tmp/slurmctld.out" >&2; show_log "$tmp/slurmctld.log"; skip "slurmctld does not start (log above)"; }
slurmd -f "$SLURM_CONF" </dev/null >"$tmp/slurmd.out" 2>&1 ||
  { cat "$tmp/slurmd.out" >&2; show_log "$tmp/slurmd.log"; skip "slurmd does not start (log above)"; }
state=""
up_by=$((SECONDS + 30))
while ((SECONDS < up_by)); do
  state="$(timeout 10 sinfo -h -n "$node" -o %t 2>/dev/null || true)"
  [ "$state" = idle ] && break
  sleep 0.5
done
if [ "$state" != idle ]; then
  show_log "$tmp/slurmctld.log"
  show_log "$tmp/slurmd.log"
  skip "node $node is '${state:-not listed}' after 30 s, not idle (logs above)"
fi
echo "cluster up in $((SECONDS - start)) s: node $node ($hardware), ports $ctld_port and $slurmd_port"

# The recipe in docs/split-renders.md: its settings for this test, then its two sbatch lines as
# they are.
recipe="$src/docs/split-renders.md"
submit="$(grep -m 1 '^job=$(sbatch ' "$recipe")" ||
  fail "docs/split-renders.md has no 'job=\$(sbatch ...' line (the Slurm recipe)"
stitch="$(grep -m 1 '^sbatch --dependency=afterok:$job ' "$recipe")" ||
  fail "docs/split-renders.md has no 'sbatch --dependency=afterok:\$job ...' line (the Slurm recipe's stitch)"
echo "docs/split-renders.md: $submit"
echo "docs/split-renders.md: $stitch"
scene=assets/scenes/armadillos.json
export SCENE=$scene OUT_DIR=$tmp/out FRAMES=0:2 TILES=2x2 WIDTH=320 HEIGHT=180 CLRT="$clrt"
# Where the job logs go (the script's --output is relative to the checkout): the environment
# overrides #SBATCH lines, so the recipe's lines need no more options.
export SBATCH_OUTPUT="$tmp/logs/%x-%j.log"
cd "$src"
start=$SECONDS
job=""
eval "$submit"
[[ "$job" =~ ^[0-9]+$ ]] || fail "the array job was not submitted: job='$job'"
submitted+=("$job")
stitch_reply="$(eval "$stitch")"
[[ "$stitch_reply" =~ ^Submitted\ batch\ job\ ([0-9]+) ]] || fail "the stitch job was not submitted: '$stitch_reply'"
stitch_job="${BASH_REMATCH[1]}"
submitted+=("$stitch_job")
echo "submitted array job $job ($(scripts/clrt_task.sh count) tasks) and stitch job $stitch_job"

job_states() {  # job id: JobState of each of its jobs (array tasks), then Reason, one pair a line
  timeout 10 scontrol -o show job "$1" | sed -n 's/.*JobState=\([A-Z_]*\) Reason=\([^ ]*\).*/\1 \2/p'
}
summary() {  # job_states lines: each state and reason with its count
  sort | uniq -c | awk '{ printf "%s%s (%s) x%d", sep, $2, $3, $1; sep = ", " }'
}
failed_logs() {
  show_log "$tmp/slurmctld.log"
  for log in "$tmp"/logs/*.log; do show_log "$log"; done
}
while :; do
  states="$(job_states "$job"; job_states "$stitch_job")"
  if grep -Eq '^(FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE|PREEMPTED) |DependencyNeverSatisfied' <<<"$states"; then
    failed_logs
    fail "a job failed: $(summary <<<"$states")"
  fi
  [ -n "$states" ] && ! grep -vq '^COMPLETED ' <<<"$states" && break
  ((SECONDS < deadline)) || { failed_logs; fail "jobs not done in time: $(summary <<<"$states")"; }
  sleep 1
done
tasks="$(job_states "$job" | wc -l)"
((tasks == 8)) || fail "the array job ran $tasks tasks, not 8 (2 frames of 2x2 tiles)"
echo "8 array tasks and the stitch job completed in $((SECONDS - start)) s"

start=$SECONDS
"$clrt" render "$scene" --width 320 --height 180 --spp 1 --seed 1 --depth 3 --frames 0:2 \
  -o "$tmp/one/frame_%04d.png" >"$tmp/one.log" 2>&1 || { cat "$tmp/one.log" >&2; fail "clrt render --frames 0:2 failed"; }
echo "one process rendered the 2 frames in $((SECONDS - start)) s"
for f in frame_0000.png frame_0001.png; do
  [ -f "$tmp/out/$f" ] || fail "the stitch job wrote no $f"
  cmp "$tmp/out/$f" "$tmp/one/$f" || fail "$f: the stitched frame differs from clrt render --frames 0:2"
done
echo "both stitched frames are byte-identical to clrt render --frames 0:2"
