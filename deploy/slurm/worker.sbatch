#!/usr/bin/env bash
# galimo workers as a Slurm job array: one `galimo worker` per array task, started through srun.
#
#   GALIMO_SHARED=/shared/galimo sbatch --array=1-64 deploy/slurm/worker.sbatch --dataset kitti=/shared/kitti
#   (deploy/slurm/submit.sh does this, the coordinator and the job in one command)
#
# Arguments after the script name go to `galimo worker` (at least one --dataset NAME=DIR, on storage
# every node sees). Settings, from the environment of sbatch (it exports the submitter's):
#   GALIMO                   the galimo executable (default: `galimo` in PATH, else /usr/local/bin/galimo)
#   GALIMO_SHARED            a directory on shared storage (required unless all three below are set)
#   GALIMO_COORDINATOR_FILE  the coordinator's endpoint file (default $GALIMO_SHARED/coordinator.endpoints):
#                            its worker endpoint and public key; read again before every reconnect,
#                            so a coordinator that was requeued onto another node is found again
#   GALIMO_KEYS              the keys directory (default $GALIMO_SHARED/keys); the array shares one key,
#   GALIMO_WORKER_KEY        $GALIMO_KEYS/worker.key unless this names another one
#   GALIMO_CACHE_DIR         frontend cache, shared by all workers (default $GALIMO_SHARED/cache)
#   GALIMO_STOP_GRACE_S      on SIGTERM, finish the task in hand only if it ends within this (default 0:
#                            hand it back at once; the coordinator re-queues it for another worker)
#   GALIMO_MAX_RESTARTS      restarts of a worker that gave up a hung evaluation (exit 75), default 5
#
# The worker's name is JOB_TASK@NODE (e.g. 4711_3@node17): `galimo workers` and the coordinator's
# log name it so, e.g. "worker 4711_3@node17 gets no tasks of job 2: fingerprint of sequence 04 is
# ..." for a node whose copy of the data differs. A node that lacks a dataset directory altogether
# fails at once with a message naming the task, the node and the directory (exit 2).
#
# Signals: scancel, preemption, a time limit and `scontrol requeue` send SIGTERM to the job's
# steps (srun also forwards what the batch shell gets, see on_signal). The worker hands its task
# back, says goodbye, and exits 0 well inside KillWait.
#
# Requeue: --requeue (below) lets Slurm put a preempted task or one on a failed node back in the
# queue. `scancel` is final (the task ends CANCELLED); `scontrol requeue JOB_TASK` puts a running
# or ended task back by hand (a running one gets SIGTERM first, as above). A requeued task waits
# out the credential lifetime (AuthInfo cred_expire, 120 s by default; its reason is BeginTime),
# then starts on any node as JOB_TASK@ITS_NODE; workers are stateless, so that is always safe,
# and its log (--open-mode=append) gains a section that starts "(restart N".
# Throttle: `--array=1-64%16` runs at most 16 tasks at once (submit.sh --throttle 16); change it
# later with `scontrol update JobId=JOB ArrayTaskThrottle=K`.
#
# --cpus-per-task=1: one evaluation is one thread. The LIMO backend's solvers are single-threaded
# (bit-identical results), and the worker's ZeroMQ thread sleeps in poll. Only a missing frontend cache is computed with more threads (OpenCV); build the
# cache once beforehand (`galimo frontend ... --cache-dir $GALIMO_CACHE_DIR`) and 1 CPU per worker
# is right: 2 would leave one idle. Memory: ask for what one sequence's cache needs (--mem).
#
#SBATCH --job-name=galimo-worker
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=galimo-worker-%A_%a.out
set -uo pipefail

galimo=${GALIMO:-$(command -v galimo || echo /usr/local/bin/galimo)}
shared=${GALIMO_SHARED:-}
coordinator_file=${GALIMO_COORDINATOR_FILE:-${shared:+$shared/coordinator.endpoints}}
keys=${GALIMO_KEYS:-${shared:+$shared/keys}}
key=${GALIMO_WORKER_KEY:-${keys:+$keys/worker.key}}
cache=${GALIMO_CACHE_DIR:-${shared:+$shared/cache}}
stop_grace=${GALIMO_STOP_GRACE_S:-0}
max_restarts=${GALIMO_MAX_RESTARTS:-5}
cpus=${SLURM_CPUS_PER_TASK:-1}
node=$(hostname -s)
# The array task as Slurm names it (JOB_TASK, what scontrol and scancel take; a plain job: its id)
# and its node: the worker's name in `galimo workers` and in every coordinator message about it.
task=${SLURM_ARRAY_JOB_ID:+${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}}
task=${task:-${SLURM_JOB_ID:-$$}}
name="$task@$node"

fail() { echo "galimo worker $task on node $node: $*" >&2; exit 2; }

# Every DIR of --dataset NAME=DIR (or --dataset=NAME=DIR) is a directory on this node: a node
# without the shared storage mounted says so here, before anything connects.
check_datasets() {
  local previous="" arg spec
  for arg in "$@"; do
    spec=""
    [[ "$previous" == --dataset ]] && spec=$arg
    [[ "$arg" == --dataset=* ]] && spec=${arg#--dataset=}
    previous=$arg
    [[ -n "$spec" ]] || continue
    [[ "$spec" == ?*=?* ]] || fail "--dataset takes NAME=DIR, got '$spec'"
    local dir=${spec#*=}
    [[ "$dir" == virtual:* || -d "$dir/sequences" ]] ||
      fail "dataset ${spec%%=*}: no directory $dir/sequences on this node (is the shared storage mounted here?)"
  done
}
[[ -x "$galimo" ]] || fail "no galimo executable at '$galimo' (set GALIMO)"
[[ -n "$coordinator_file" ]] || fail "set GALIMO_SHARED (or GALIMO_COORDINATOR_FILE)"
[[ -n "$key" && -f "$key" && -r "$key" ]] ||
  fail "keys unreadable: cannot read the worker key '$key' (set GALIMO_KEYS or GALIMO_WORKER_KEY)"
[[ -n "$cache" ]] || fail "set GALIMO_SHARED (or GALIMO_CACHE_DIR)"
(($#)) || fail "give the datasets as arguments: --dataset NAME=DIR"
check_datasets "$@"
mkdir -p "$cache" || fail "cannot create the cache directory $cache"

child=""
stopping=0
# Slurm signals the steps itself; forwarding what the batch shell gets covers a signal sent to the
# batch step only (scancel --batch, --signal=B:TERM@60). A second SIGTERM is harmless to galimo.
on_signal() {
  stopping=1
  [[ -n "$child" ]] && kill -TERM "$child" 2>/dev/null
}
trap on_signal TERM INT

# Runs the worker as a job step and returns its exit code; a trapped signal only interrupts `wait`.
run_step() {
  srun --ntasks=1 --cpus-per-task="$cpus" "$galimo" worker \
    --coordinator-file "$coordinator_file" --secret-key "$key" --cache-dir "$cache" \
    --id "$name" --stop-grace-s "$stop_grace" "$@" &
  child=$!
  while :; do
    wait "$child"
    kill -0 "$child" 2>/dev/null || break
  done
  wait "$child"  # the step's own status (bash keeps it), not the interrupted wait's
  local rc=$?
  child=""
  return "$rc"
}

echo "galimo worker $name on $(hostname) (restart ${SLURM_RESTART_COUNT:-0}, $cpus cpu) at $(date -Is)"
restarts=0
while :; do
  run_step "$@"
  rc=$?
  if ((stopping)); then
    echo "galimo worker $name: stopped by a signal (exit $rc)"
    exit "$rc"
  fi
  # 75: the worker gave up an evaluation that hung past its limit; it wants a fresh process.
  if ((rc == 75 && restarts < max_restarts)); then
    restarts=$((restarts + 1))
    echo "galimo worker $name: restart $restarts of $max_restarts after exit 75 (hung evaluation)"
    continue
  fi
  echo "galimo worker $name: exited with $rc"
  exit "$rc"
done
