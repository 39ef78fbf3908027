#!/usr/bin/env bash
# Copies the model-based learning-evidence runs (small preset, cheetah, Hard d5a60e-20, seed 0)
# into results/model-based/ and plots them. The runs themselves are made with:
#   sensorbench demos --env cheetah --view d3a90e-45 --episodes 10 --out data/cheetah-expert.h5
#   sensorbench train --method M --env cheetah --view d5a60e-20 --preset small --seed 0 --threads 1 \
#     --demos data/cheetah-expert.h5 --out runs/small/cheetah/M/d5a60e-20/seed0      (M = sensor, vmail)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
out=results/model-based
mkdir -p "$out"
expert=$(python3 -c "import json;print(json.load(open('results/experts/cheetah-eval10.json'))['return_mean'])")
runs=() labels=()
for m in sensor vmail; do
  run=runs/small/cheetah/$m/d5a60e-20/seed0
  [[ -f $run/eval.csv ]] || continue
  cp "$run/eval.csv" "$out/cheetah-hard-$m-eval.csv"
  cp "$run/train.csv" "$out/cheetah-hard-$m-train.csv"
  runs+=("$run") labels+=("$m")
done
build/sensorbench plot --runs "${runs[@]}" --labels "${labels[@]}" --hline "$expert" --hline-label "expert (SAC, 10 ep.)" \
  --title "cheetah from Hard d5a60e-20, small preset, seed 0" --out "$out/cheetah-hard-return.png"
build/sensorbench plot --runs "${runs[@]}" --labels "${labels[@]}" --column view_error_final \
  --title "camera error to d3a90e-45 at episode end (0 = expert view)" --out "$out/cheetah-hard-view-error.png"
