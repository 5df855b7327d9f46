#!/usr/bin/env bash
# The residual-RL study of docs/residual.md: 3 training seeds of the recommended
# configuration and of TD3 from scratch (same hyperparameters and budget), two runs at a
# time on 2 cores, then every table, the learning curve and docs/residual_results.json.
#   bash scripts/residual_study.sh [OUT]      (default OUT=runs/final; about 2 h here)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/final}
hp=agents/hyperparams/td3_impedance.yaml
train() { affenv-train --algo td3 --hyperparams "$hp" --out "$out" --no-progress --n-test 4 "$@"; }
for seed in 0 1 2; do
  train --seed "$seed" --name "td3_impedance_seed$seed" > "$out.td3_impedance_seed$seed.log" 2>&1 &
  train --seed "$seed" --no-base --name "td3_scratch_seed$seed" > "$out.td3_scratch_seed$seed.log" 2>&1 &
  wait
done
python scripts/residual_results.py --runs "$out" --workers 2
