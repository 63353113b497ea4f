#!/usr/bin/env bash
# The galimo coordinator as a Slurm job of its own, publishing where it listens on shared storage.
#
#   GALIMO_SHARED=/shared/galimo sbatch deploy/slurm/coordinator.sbatch
#   (deploy/slurm/submit.sh does this, the workers and the job in one command)
#
# It binds any free port on every interface of its node (CURVE keys make that safe) and writes
# GALIMO_COORDINATOR_FILE (`--endpoint-file`, with `--advertise-host $(hostname)`): the worker and
# control endpoints and its public key. Workers (`--coordinator-file`) and the CLI find it there.
# Arguments after the script name go to `galimo coordinator`. Settings, from the environment:
#   GALIMO                   the galimo executable (default: `galimo` in PATH, else /usr/local/bin/galimo)
#   GALIMO_SHARED            a directory on shared storage (required unless the settings below are set)
#   GALIMO_COORDINATOR_FILE  where to publish the endpoints (default $GALIMO_SHARED/coordinator.endpoints)
#   GALIMO_KEYS              keys directory (default $GALIMO_SHARED/keys): coordinator.key, and the
#                            public keys it admits in workers/*.pub, admins/*.pub, readers/*.pub (optional)
#   GALIMO_STATE_DIR         SQLite state (default $GALIMO_SHARED/state). On shared storage a requeued
#                            coordinator continues every job on whatever node it lands; one process
#                            uses it at a time (a lock), so SQLite's file locking on NFS is not raced.
#   GALIMO_WORKER_PORT, GALIMO_CONTROL_PORT   fixed ports (default: any free one, published in the file)
#
# Signals: scancel, preemption and a time limit send SIGTERM; srun (exec'd below, so it is the batch
# step itself) forwards it to the coordinator, which commits, tells the workers, removes the
# endpoint file and exits 0. kill -9 is safe too: every result is committed before it counts.
# Requeue: with --requeue (below) a preempted coordinator goes back to the queue; once it runs again
# it rewrites the endpoint file, the workers read it on their next reconnect and keep their tasks.
# (Arrays and their throttle `%K` concern the workers: see worker.sbatch.)
# One CPU: the coordinator mostly waits on its sockets; its SQLite commits are small.
#
#SBATCH --job-name=galimo-coordinator
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=galimo-coordinator-%j.out
set -uo pipefail

galimo=${GALIMO:-$(command -v galimo || echo /usr/local/bin/galimo)}
shared=${GALIMO_SHARED:-}
endpoint_file=${GALIMO_COORDINATOR_FILE:-${shared:+$shared/coordinator.endpoints}}
keys=${GALIMO_KEYS:-${shared:+$shared/keys}}
state=${GALIMO_STATE_DIR:-${shared:+$shared/state}}
cpus=${SLURM_CPUS_PER_TASK:-1}

fail() { echo "galimo coordinator.sbatch: $*" >&2; exit 2; }
[[ -x "$galimo" ]] || fail "no galimo executable at '$galimo' (set GALIMO)"
[[ -n "$endpoint_file" && -n "$state" ]] || fail "set GALIMO_SHARED (or GALIMO_COORDINATOR_FILE and GALIMO_STATE_DIR)"
[[ -n "$keys" && -r "$keys/coordinator.key" ]] || fail "cannot read '$keys/coordinator.key' (set GALIMO_KEYS)"
[[ -d "$keys/workers" && -d "$keys/admins" ]] || fail "$keys needs workers/ and admins/ with the admitted *.pub"
mkdir -p "$state" "$(dirname "$endpoint_file")" || fail "cannot create $state"

args=(--listen "tcp://0.0.0.0:${GALIMO_WORKER_PORT:-*}" --control "tcp://0.0.0.0:${GALIMO_CONTROL_PORT:-*}"
      --state-dir "$state" --endpoint-file "$endpoint_file" --advertise-host "$(hostname)"
      --secret-key "$keys/coordinator.key" --worker-keys "$keys/workers" --admin-keys "$keys/admins")
[[ -d "$keys/readers" ]] && args+=(--client-keys "$keys/readers")

echo "galimo coordinator job ${SLURM_JOB_ID:-?} on $(hostname) (restart ${SLURM_RESTART_COUNT:-0}) at $(date -Is)"
# srun (22.05 does not pass --cpus-per-task on by itself) runs the coordinator as the job's step.
exec srun --ntasks=1 --cpus-per-task="$cpus" "$galimo" coordinator "${args[@]}" "$@"
