#!/usr/bin/env bash
# The residual-RL study of docs/residual_study.md: 3 training seeds of each configuration (the
# recommended force residual on top of the constant-gain correction, the impedance-gain
# residual, and TD3 from scratch; the same TD3 hyperparameters and budget), two runs at a
# time on 2 cores, then every table, the learning curve and docs/residual_results.json.
#   bash studies/residual_study.sh [OUT]      (default OUT=runs/final; about 3 h here)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/final}
hp=agents/hyperparams
train() { affenv-train --algo td3 --out "$out" --no-progress --n-test 4 "$@"; }
runs=()
for seed in 0 1 2; do
  runs+=("--hyperparams $hp/td3_force_on_gains.yaml --seed $seed --name td3_force_on_gains_seed$seed")
  runs+=("--hyperparams $hp/td3_impedance.yaml --seed $seed --name td3_impedance_seed$seed")
  runs+=("--hyperparams $hp/td3_impedance.yaml --seed $seed --no-base --name td3_scratch_seed$seed")
done
for ((i = 0; i < ${#runs[@]}; i += 2)); do
  for job in "${runs[@]:i:2}"; do
    # shellcheck disable=SC2086  # each entry is a list of arguments
    train $job > "$out.${job##* }.log" 2>&1 &
  done
  wait
done
python studies/residual_results.py --runs "$out" --workers 2
