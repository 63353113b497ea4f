#!/usr/bin/env bash
# The main job of galimo, end to end on a fresh machine:
#   1. install what is missing and build `galimo` (Release);
#   2. generate three KITTI-format sequences: urban "04" and highway "01" to tune on, suburban "00"
#      as the holdout the GA never sees;
#   3. build their frontend caches once (tracks + LIDAR depth + labels), so every GA evaluation
#      only pays for the backend;
#   4. start a coordinator and two workers in the background (deploy/local-cluster.sh);
#   5. submit configs/jobs/demo.yaml, show its progress, print the stock-versus-tuned table;
#   6. write the best parameters, the job's history and evaluations, and the tuning report
#      (index.html, figures, and the KITTI-format trajectories of best and stock) to out/demo/.
# Whatever happens (also Ctrl-C), the processes it started are stopped.
#
# Environment: GALIMO_DEMO_OUT (default out/demo), GALIMO_LISTEN / GALIMO_CONTROL (endpoints,
# default tcp://127.0.0.1:5555 / :5556), GALIMO_DEMO_HIGHWAY_FRAMES (default 300).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${GALIMO_DEMO_OUT:-"$root/out/demo"}
highway_frames=${GALIMO_DEMO_HIGHWAY_FRAMES:-300}
export GALIMO_LISTEN=${GALIMO_LISTEN:-tcp://127.0.0.1:5555}
export GALIMO_CONTROL=${GALIMO_CONTROL:-tcp://127.0.0.1:5556}
galimo="$root/build/galimo"
data="$out/data"
cluster="$out/cluster"
start_s=$SECONDS

step() { printf '\n== %s (%ds)\n' "$*" $((SECONDS - start_s)); }

step "dependencies and build"
bash "$root/deploy/install-deps.sh"
cmake -S "$root" -B "$root/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build" --target galimo --parallel "$(nproc)"

step "generated sequences in $data"
generate() {  # scenario sequence frames seed
  if [[ -f "$data/poses/$2.txt" && $(wc -l <"$data/poses/$2.txt") -eq $3 ]]; then
    echo "sequence $2 ($3 frames) exists (delete $data to regenerate)"
  else
    "$galimo" synth --scenario "$1" --sequence "$2" --frames "$3" --seed "$4" --out "$data"
  fi
}
generate urban 04 271 4
generate highway 01 "$highway_frames" 1
generate suburban 00 300 0

step "frontend caches"
for seq in 04 01 00; do
  "$galimo" frontend --dataset "$data" --sequence "$seq" --cache-dir "$cluster/cache"
done

cleanup() { GALIMO_LISTEN=$GALIMO_LISTEN bash "$root/deploy/local-cluster.sh" stop --dir "$cluster"; }
trap cleanup EXIT
trap 'exit 130' INT TERM

step "coordinator and two workers"
rm -rf "$cluster/state"
bash "$root/deploy/local-cluster.sh" start --dataset "demo=$data" --workers 2 --dir "$cluster"

step "tuning job configs/jobs/demo.yaml"
job=$("$galimo" submit "$root/configs/jobs/demo.yaml")
echo "submitted job $job"
"$galimo" status "$job" --watch

step "results"
"$galimo" results "$job" --export "$out/results"
"$galimo" results "$job" --json >"$out/results/results.json"

step "report"
"$galimo" report "$job" --out "$out/report"

step "done"
echo "best parameters:  $out/results/best_params.yaml"
echo "history, evaluations: $out/results/*.csv"
echo "trajectories (KITTI format): $out/report/poses/{tuned,stock,ground_truth}/NN.txt"
echo "report: $out/report/index.html (figures as SVG and PDF in $out/report/figures)"
