#!/usr/bin/env bash
# One command for the common case on a Slurm cluster: keys, the coordinator job, the worker array, the job.
#
#   deploy/slurm/submit.sh --workers 64 --job configs/jobs/paper-combined.yaml
#
# Options:
#   --workers N        workers to start: a job array of N tasks, one `galimo worker` each (0: none, to
#                      add a job to a coordinator this shared directory already runs)
#   --job FILE         the job YAML to submit (configs/jobs/example.yaml explains it)
#   --dataset NAME=DIR a KITTI odometry root on shared storage offered as NAME (repeatable; every
#                      worker gets all of them). Default: the job's `dataset:` NAME from
#                      SHARED/datasets/NAME (a directory or a link to one)
#   --shared DIR       shared storage every node sees (default $GALIMO_SHARED, else ~/galimo-slurm):
#                      coordinator.endpoints, coordinator.job, datasets/, state/, cache/, logs/
#   --keys DIR         CURVE keys (default SHARED/keys); missing ones are made with `galimo keygen`:
#                      coordinator.key, worker.key (the whole array shares it), admin.key (yours,
#                      to submit), and the public ones the coordinator admits in workers/ and admins/
#   --throttle K       at most K array tasks at once (--array=1-N%K)
#   --partition P      the partition of both jobs (default: the cluster's)
#   --time T           time limit of both jobs (sbatch --time; default: the partition's)
#   --wait S           how long to wait for the coordinator to publish its endpoints (default 600 s;
#                      a pending coordinator job counts against it)
#   --galimo PATH      the galimo executable, the same path on every node (default $GALIMO, else
#                      `galimo` in PATH, else /usr/local/bin/galimo)
#   -h, --help         this text
#
# A coordinator job of this shared directory that still runs (its id is in SHARED/coordinator.job)
# is used again; otherwise a new one starts, and continues any unfinished job of SHARED/state.
# Both jobs are submitted with --requeue (a preempted or failed node's task goes back to the queue)
# and --export=ALL (the scripts read the GALIMO_* settings below from the environment).
# Anything else sbatch takes comes from its own variables: SBATCH_ACCOUNT, SBATCH_QOS, ...
# GALIMO_STOP_GRACE_S (default 0) is how long a worker may finish its task on SIGTERM.
# The jobs stay up for more galimo jobs when this one is done: `scancel` them when finished (printed).
# Exit codes: 0 submitted, 1 a failure (the message says which and where its log is), 2 usage.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

usage() { sed -n '2,/^# Exit codes/p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
die() { echo "submit: $*" >&2; exit 1; }
usage_error() { echo "submit: $*" >&2; echo "(deploy/slurm/submit.sh --help)" >&2; exit 2; }
absolute() { [[ "$1" == /* ]] && echo "$1" || echo "$PWD/$1"; }

workers="" job="" shared=${GALIMO_SHARED:-$HOME/galimo-slurm} keys="" throttle="" partition=""
time_limit="" wait_s=600 datasets=()
galimo=${GALIMO:-$(command -v galimo || echo /usr/local/bin/galimo)}
while (($#)); do
  case $1 in
    -h|--help) usage; exit 0 ;;
    --workers|--job|--dataset|--shared|--keys|--throttle|--partition|--time|--wait|--galimo)
      (($# >= 2)) || usage_error "$1 needs a value" ;;&
    --workers) workers=$2 ;;
    --job) job=$2 ;;
    --dataset) datasets+=("$2") ;;
    --shared) shared=$2 ;;
    --keys) keys=$2 ;;
    --throttle) throttle=$2 ;;
    --partition) partition=$2 ;;
    --time) time_limit=$2 ;;
    --wait) wait_s=$2 ;;
    --galimo) galimo=$2 ;;
    *) usage_error "unknown option $1" ;;
  esac
  shift 2
done

# --- Arguments and local files: checked before anything is submitted. -----------------------------
[[ "$workers" =~ ^[0-9]+$ ]] || usage_error "give --workers N (a number, 0 for none)"
[[ -n "$job" ]] || usage_error "give --job FILE (a job YAML)"
[[ -z "$throttle" || "$throttle" =~ ^[1-9][0-9]*$ ]] || usage_error "--throttle takes a positive number"
[[ "$wait_s" =~ ^[0-9]+$ ]] || usage_error "--wait takes seconds"
[[ -r "$job" && -f "$job" ]] || die "cannot read the job file $job"
[[ -x "$galimo" ]] || die "no galimo executable at $galimo (--galimo PATH or GALIMO)"
job=$(absolute "$job")
shared=$(absolute "$shared")
keys=$(absolute "${keys:-$shared/keys}")
endpoint_file="$shared/coordinator.endpoints"

# The job's top-level `dataset: NAME` (quotes and a trailing comment stripped).
job_dataset() {
  sed -n 's/^dataset:[[:space:]]*\([^#]*\).*$/\1/p' "$job" | head -n 1 | tr -d "\"' \t\r"
}

# worker_args: --dataset NAME=DIR for every dataset, each DIR an existing directory.
resolve_datasets() {
  worker_args=()
  if ((${#datasets[@]} == 0)); then
    local name
    name=$(job_dataset)
    [[ -n "$name" ]] || die "$job names no dataset: (give --dataset NAME=DIR)"
    [[ -d "$shared/datasets/$name" ]] ||
      die "no directory $shared/datasets/$name for the job's dataset '$name': give --dataset $name=DIR" \
          "(a KITTI odometry root on shared storage) or link it there"
    datasets=("$name=$shared/datasets/$name")
  fi
  local d dir
  for d in "${datasets[@]}"; do
    [[ "$d" == ?*=?* ]] || usage_error "--dataset takes NAME=DIR, got '$d'"
    dir=${d#*=}
    if [[ "$dir" != virtual:* ]]; then
      dir=$(cd "$(absolute "$dir")" 2>/dev/null && pwd) || die "--dataset ${d%%=*}: no directory ${d#*=}"
    fi
    worker_args+=(--dataset "${d%%=*}=$dir")
  done
}
((workers == 0)) || resolve_datasets

# --- Slurm: reachable before anything is made or submitted. -----------------------------------------
check_slurm() {
  local tool probe
  for tool in sbatch squeue; do
    command -v "$tool" >/dev/null ||
      die "Slurm not reachable: no $tool in PATH (run this on a login node of the cluster; module load slurm?)"
  done
  probe=$(squeue --noheader --user "$(id -un)" --format %i 2>&1) ||
    die "Slurm not reachable: \`squeue --user $(id -un)\` failed${SLURM_CONF:+ (SLURM_CONF=$SLURM_CONF)}:" \
        "${probe:-no output}"
}
check_slurm

# --- Keys. ----------------------------------------------------------------------------------------
# A secret key galimo will accept: a readable regular file with a secret, private to its owner.
check_secret_key() {
  local file=$1 mode
  [[ -f "$file" && -r "$file" ]] && head -c 1 "$file" >/dev/null 2>&1 ||
    die "keys unreadable: cannot read $file"
  grep -q '^secret=' "$file" 2>/dev/null || die "keys unreadable: $file holds no secret key (not made by galimo keygen?)"
  mode=$(stat -c %a "$file")
  [[ "$mode" =~ [0-7]00$ ]] || die "keys unreadable: $file may be read by others (mode $mode): chmod 600 it; galimo refuses it"
}

# Makes what is missing (galimo keygen never overwrites), then checks every key.
ensure_keys() {
  [[ -e "$keys" && ! -d "$keys" ]] && die "keys unreadable: $keys is not a directory"
  if [[ ! -d "$keys" ]]; then
    mkdir -p "$keys" && chmod 700 "$keys" || die "cannot create the keys directory $keys"
  fi
  [[ -r "$keys" && -x "$keys" ]] || die "keys unreadable: cannot list $keys"
  mkdir -p "$keys/workers" "$keys/admins" || die "cannot create $keys/workers and $keys/admins"
  local name
  for name in coordinator worker admin; do
    if [[ ! -e "$keys/$name.key" && ! -L "$keys/$name.key" ]]; then
      [[ -e "$keys/$name.pub" ]] && die "keys unreadable: $keys/$name.pub has no $name.key beside it (restore the key or remove the .pub)"
      "$galimo" keygen --name "$name" --out "$keys" >/dev/null || die "galimo keygen --name $name --out $keys failed"
      echo "submit: made the key $keys/$name.key"
    fi
    check_secret_key "$keys/$name.key"
    [[ -r "$keys/$name.pub" ]] || die "keys unreadable: cannot read $keys/$name.pub"
  done
  [[ -e "$keys/workers/worker.pub" ]] || cp "$keys/worker.pub" "$keys/workers/worker.pub"
  [[ -e "$keys/admins/admin.pub" ]] || cp "$keys/admin.pub" "$keys/admins/admin.pub"
}
mkdir -p "$shared/logs" "$shared/state" "$shared/cache" || die "cannot create directories in $shared"
ensure_keys
admin_key="$keys/admin.key"

# --- The jobs. ------------------------------------------------------------------------------------
# A job's state; "" once Slurm no longer knows it, UNREACHABLE when squeue fails otherwise.
slurm_state() {
  local out
  if out=$(squeue --noheader --jobs "$1" --format %T 2>&1); then
    echo "${out%%$'\n'*}"
  elif [[ "$out" == *"Invalid job id"* ]]; then
    echo ""
  else
    echo UNREACHABLE
  fi
}
slurm_reason() { squeue --noheader --jobs "$1" --format %r 2>/dev/null | head -n 1; }
sbatch_args=(--parsable --export=ALL --requeue)
[[ -n "$partition" ]] && sbatch_args+=(--partition="$partition")
[[ -n "$time_limit" ]] && sbatch_args+=(--time="$time_limit")

export GALIMO="$galimo" GALIMO_SHARED="$shared" GALIMO_KEYS="$keys" GALIMO_COORDINATOR_FILE="$endpoint_file"
export GALIMO_STOP_GRACE_S="${GALIMO_STOP_GRACE_S:-0}"

# Prints the id of the job sbatch submitted (--parsable: "ID" or "ID;CLUSTER").
sbatch_or_die() {
  local what=$1 out err
  shift
  err=$(mktemp)
  if ! out=$(sbatch "${sbatch_args[@]}" "$@" 2>"$err"); then
    out=$(cat "$err"); rm -f "$err"
    die "Slurm refused the $what (sbatch failed): $out"
  fi
  rm -f "$err"
  out=${out##*$'\n'}
  echo "${out%%;*}"
}

coordinator_alive() {
  case $(slurm_state "$1") in
    PENDING|CONFIGURING|RUNNING|REQUEUED|REQUEUE_HOLD|REQUEUE_FED|RESIZING|SUSPENDED|UNREACHABLE) return 0 ;;
    *) return 1 ;;
  esac
}

start_coordinator() {
  local previous=""
  [[ -r "$shared/coordinator.job" ]] && previous=$(cat "$shared/coordinator.job")
  if [[ -n "$previous" ]] && coordinator_alive "$previous"; then
    coordinator=$previous
    echo "submit: using the coordinator job $coordinator that runs for $shared"
    return
  fi
  rm -f "$endpoint_file"  # written by a coordinator that is gone: never read it as ours
  coordinator=$(sbatch_or_die "coordinator job" --job-name galimo-coordinator \
    --output "$shared/logs/coordinator-%j.out" "$here/coordinator.sbatch")
  echo "$coordinator" >"$shared/coordinator.job"
  echo "submit: coordinator job $coordinator submitted"
}

coordinator_log() { echo "$shared/logs/coordinator-$1.out"; }

# Fails with the job, its state and its log when the coordinator job ended.
explain_dead_coordinator() {
  local state=$1 log
  log=$(coordinator_log "$coordinator")
  local what="the coordinator job $coordinator ended (${state:-no longer known to Slurm})"
  if [[ -e "$endpoint_file" ]]; then
    what="$endpoint_file is stale: $what and nothing answers there"
  else
    what="$what without publishing $endpoint_file"
  fi
  echo "submit: $what; its log: $log" >&2
  [[ -r "$log" ]] && tail -n 15 "$log" | sed 's/^/  | /' >&2
  exit 1
}

# Until the endpoint file exists and the coordinator answers `galimo status` through it.
wait_for_coordinator() {
  local start=$SECONDS deadline=$((SECONDS + wait_s)) state="" said_pending=0
  while ((SECONDS < deadline)); do
    state=$(slurm_state "$coordinator")
    if [[ -e "$endpoint_file" ]] &&
       "$galimo" status --coordinator-file "$endpoint_file" --secret-key "$admin_key" --json >/dev/null 2>&1; then
      echo "submit: coordinator up: $(grep -E '^(worker|control)=' "$endpoint_file" | tr '\n' ' ')"
      return
    fi
    coordinator_alive "$coordinator" || explain_dead_coordinator "$state"
    if [[ "$state" == PENDING ]] && ((!said_pending && SECONDS - start >= 3)); then
      echo "submit: the coordinator job $coordinator is pending ($(slurm_reason "$coordinator")); waiting up to ${wait_s} s"
      said_pending=1
    fi
    sleep 1
  done
  local file_state="not written"
  [[ -e "$endpoint_file" ]] && file_state="written, but nothing answers there"
  die "timed out after ${wait_s} s waiting for the coordinator: job $coordinator is ${state:-unknown}" \
      "($(slurm_reason "$coordinator")), $endpoint_file $file_state; its log: $(coordinator_log "$coordinator")" \
      "(--wait S to wait longer)"
}

start_workers() {
  array=""
  ((workers > 0)) || return 0
  array=$(sbatch_or_die "worker array" --job-name galimo-worker --array="1-$workers${throttle:+%$throttle}" \
    --output "$shared/logs/worker-%A_%a.out" "$here/worker.sbatch" "${worker_args[@]}")
  echo "submit: worker array $array submitted ($workers task(s)${throttle:+, at most $throttle at once})"
}

start_coordinator
wait_for_coordinator
start_workers
control=(--coordinator-file "$endpoint_file" --secret-key "$admin_key")
if ! galimo_job=$("$galimo" submit "${control[@]}" "$job"); then
  die "galimo submit refused $job (above); the cluster stays up: scancel ${array:+$array }$coordinator to stop it"
fi

cat <<EOF

coordinator job: $coordinator
worker array: ${array:-none}
galimo job: $galimo_job
logs: $shared/logs
watch:   $galimo status $galimo_job --watch ${control[*]}
results: $galimo results $galimo_job ${control[*]}
workers: $galimo workers ${control[*]}
slurm:   squeue --jobs ${array:+$array,}$coordinator
stop:    ${array:+scancel $array; }scancel $coordinator   (workers first: they hand back their tasks; a later submit.sh continues unfinished jobs)
EOF
