#!/usr/bin/env bash
# Copies the model-based learning-evidence runs (small preset, cheetah, Hard d5a60e-20, seed 0)
# into results/model-based/ and plots them. The runs themselves are made with:
#   sensorbench demos --env cheetah --view d3a90e-45 --episodes 10 --out data/cheetah-expert.h5
#   sensorbench train --method M --env cheetah --view d5a60e-20 --preset small --seed 0 --threads 1 \
#     --demos data/cheetah-expert.h5 --out runs/small/cheetah/M/d5a60e-20/seed0      (M = sensor, vmail, bc)
#   and BC from the expert view too: the same with --method bc --view d3a90e-45.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
out=results/model-based
mkdir -p "$out"
expert=$(python3 -c "import json;print(json.load(open('results/experts/cheetah-eval10.json'))['return_mean'])")
runs=() labels=()
for cell in sensor/d5a60e-20 vmail/d5a60e-20 bc/d5a60e-20 bc/d3a90e-45; do
  m=${cell%/*} view=${cell#*/}
  run=runs/small/cheetah/$cell/seed0
  [[ -f $run/eval.csv ]] || continue
  cp "$run/eval.csv" "$out/cheetah-$view-$m-eval.csv"
  cp "$run/train.csv" "$out/cheetah-$view-$m-train.csv"
  runs+=("$run") labels+=("$m $view")
done
build/sensorbench plot --runs "${runs[@]}" --labels "${labels[@]}" --hline "$expert" --hline-label "expert (SAC, 10 ep.)" \
  --title "cheetah, small preset, seed 0 (start view in the legend)" --out "$out/cheetah-return.png"
build/sensorbench plot --runs "${runs[@]}" --labels "${labels[@]}" --column view_error_final \
  --title "camera error to d3a90e-45 at episode end (0 = expert view)" --out "$out/cheetah-view-error.png"
