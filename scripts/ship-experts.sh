#!/usr/bin/env bash
# Trains (or resumes) the state-based SAC experts and ships them into results/experts/:
# weights, training curves (CSV and PNG) and a 10-episode evaluation.
#   scripts/ship-experts.sh [walker] [cheetah]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh >&2
envs=("$@")
((${#envs[@]})) || envs=(walker cheetah)
mkdir -p results/experts runs
for env in "${envs[@]}"; do
  run=runs/expert-$env
  OMP_NUM_THREADS=1 build/sensorbench train --method sac-state --env "$env" --preset expert --seed 1 --threads 1 --out "$run" --resume --quiet
  cp "$run/policy.pt" "results/experts/$env.pt"
  cp "$run/eval.csv" "results/experts/$env-eval.csv"
  cp "$run/train.csv" "results/experts/$env-train.csv"
  build/sensorbench plot --runs "$run" --labels "sac-state $env" --title "SAC expert, $env (5 eval episodes per point)" \
    --out "results/experts/$env-curve.png"
  build/sensorbench eval --method sac-state --checkpoint "results/experts/$env.pt" --env "$env" --episodes 10 --json \
    | tail -n 1 > "results/experts/$env-eval10.json"
  cat "results/experts/$env-eval10.json"
done
