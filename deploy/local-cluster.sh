#!/usr/bin/env bash
# A local galimo cluster: one coordinator and N workers in the background, on 127.0.0.1.
#
#   deploy/local-cluster.sh start --dataset NAME=DIR [--dataset ...] [--workers 2]
#                                 [--evaluator limo|analytic[:MS]] [--dir out/cluster]
#   deploy/local-cluster.sh stop  [--dir out/cluster]
#
# Endpoints: $GALIMO_LISTEN (default tcp://127.0.0.1:5555) for workers, $GALIMO_CONTROL (default
# tcp://127.0.0.1:5556) for the CLI. State (SQLite), frontend caches, logs and pids go to --dir.
# `stop` sends SIGTERM (workers hand back their task and say goodbye), then SIGKILL after 10 s.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
galimo=${GALIMO:-"$root/build/galimo"}
listen=${GALIMO_LISTEN:-tcp://127.0.0.1:5555}
control=${GALIMO_CONTROL:-tcp://127.0.0.1:5556}

usage() { sed -n '2,11p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 2; }
(($# >= 1)) || usage
action=$1; shift
dir="$root/out/cluster"; workers=2; evaluator=limo; datasets=()
while (($#)); do
  case $1 in
    --dataset) datasets+=(--dataset "$2"); shift 2 ;;
    --workers) workers=$2; shift 2 ;;
    --evaluator) evaluator=$2; shift 2 ;;
    --dir) dir=$2; shift 2 ;;
    *) echo "local-cluster: unknown option $1" >&2; usage ;;
  esac
done

stop_cluster() {
  [[ -f "$dir/pids" ]] || { echo "local-cluster: nothing running under $dir"; return 0; }
  local pids; pids=$(cat "$dir/pids")
  kill -TERM $pids 2>/dev/null || true
  for _ in $(seq 100); do
    kill -0 $pids 2>/dev/null || break
    sleep 0.1
  done
  kill -KILL $pids 2>/dev/null || true
  rm -f "$dir/pids"
  echo "local-cluster: stopped"
}

start_cluster() {
  [[ -x "$galimo" ]] || { echo "local-cluster: $galimo not built (run deploy/test.sh or cmake --build build)" >&2; exit 1; }
  ((${#datasets[@]})) || { echo "local-cluster: give at least one --dataset NAME=DIR" >&2; exit 2; }
  [[ -f "$dir/pids" ]] && stop_cluster
  mkdir -p "$dir/logs" "$dir/state" "$dir/cache"
  "$galimo" coordinator --listen "$listen" --control "$control" --state-dir "$dir/state" \
    >"$dir/logs/coordinator.log" 2>&1 &
  echo $! >"$dir/pids"
  for i in $(seq "$workers"); do
    "$galimo" worker --coordinator "$listen" "${datasets[@]}" --cache-dir "$dir/cache" \
      --evaluator "$evaluator" --id "worker-$i" >"$dir/logs/worker-$i.log" 2>&1 &
    echo $! >>"$dir/pids"
  done
  echo "local-cluster: coordinator + $workers workers started (logs in $dir/logs)"
}

case $action in
  start) start_cluster ;;
  stop) stop_cluster ;;
  *) usage ;;
esac
