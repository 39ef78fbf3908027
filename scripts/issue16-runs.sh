#!/usr/bin/env bash
# Issue 16's calibration runs, lane by lane: the true-reward controls and the fixed baselines
# from the expert view, one seed, `small` preset, one thread per run, one run at a time per lane
# (two lanes fill the two cores). Each run is `sensorbench train ... --resume` with a pinned
# binary (/work/bin/sensorbench-COMMIT, a copy of build/sensorbench at COMMIT) under
#   runs/calibration/<env>/<method>/<variant>/d3a90e-45/seed0
# Resumable: rerun the same lane after a kill; each run goes on from its newest checkpoint and a
# finished run is skipped.
#   scripts/issue16-runs.sh COMMIT LANE     (LANE: preset | baselines)
set -euo pipefail
cd "$(dirname "$0")/.."
commit=${1:?usage: $0 COMMIT LANE} lane=${2:?usage: $0 COMMIT LANE}
bin=/work/bin/sensorbench-$commit
[[ -x $bin ]] || { echo "issue16-runs: no pinned binary $bin" >&2; exit 2; }
export OMP_WAIT_POLICY=PASSIVE
# A run: "method|env|variant|env steps|--set lines".
case $lane in
  # Item 4, the preset: dreamer at today's small (10 replayed sequence-steps per env step), and
  # at 4x the updates (40).
  preset) runs=("dreamer|cheetah|small|100000|"
                "dreamer|cheetah|upd200|100000|--set run.updates_per_train=200") ;;
  # Items 3 and 5: TPIL with its fixes (the defaults), then the pixel SAC control.
  baselines) runs=("tpil|cheetah|fixed|100000|"
                   "drq|cheetah|small|100000|") ;;
  *) echo "issue16-runs: unknown lane '$lane' (preset, baselines)" >&2; exit 2 ;;
esac
for r in "${runs[@]}"; do
  IFS='|' read -r method env variant steps sets <<<"$r"
  dir=runs/calibration/$env/$method/$variant/d3a90e-45/seed0
  if [[ -f $dir/status.json ]] && grep -q '"finished"' "$dir/status.json"; then continue; fi
  resume=(); [[ -f $dir/config.json ]] && resume=(--resume)
  mkdir -p "$(dirname "$dir")"
  # shellcheck disable=SC2086  # $sets is a list of --set arguments
  { time nice -n 5 "$bin" train --method "$method" --env "$env" --view expert --preset small --threads 1 --steps "$steps" $sets \
      --out "$dir" --quiet "${resume[@]}"; } >>"$dir.log" 2>&1 || echo "issue16-runs: $dir failed (see $dir.log)" >&2
done
