#!/usr/bin/env bash
# Issue 16's runs, lane by lane, all from the expert view, one seed, one thread per run, one run
# at a time per lane (two lanes fill the two cores). Each run is `sensorbench train ... --resume`
# with a pinned binary (/work/bin/sensorbench-COMMIT, a copy of build/sensorbench at COMMIT):
#   preset       item 4, dreamer on cheetah at several budgets, under
#                runs/preset-screen/<env>/dreamer/<setting>/d3a90e-45/seed0
#   calibration  items 3 and 5, the controls and the fixed baselines at the `small` preset, under
#                runs/calibration/<env>/<method>/d3a90e-45/seed0 (what `report --name calibration` reads)
# Resumable: rerun the same lane after a kill; each run goes on from its newest checkpoint and a
# finished run is skipped.
#   scripts/issue16-runs.sh COMMIT LANE
set -euo pipefail
cd "$(dirname "$0")/.."
commit=${1:?usage: $0 COMMIT LANE} lane=${2:?usage: $0 COMMIT LANE}
bin=/work/bin/sensorbench-$commit
[[ -x $bin ]] || { echo "issue16-runs: no pinned binary $bin" >&2; exit 2; }
export OMP_WAIT_POLICY=PASSIVE
# A run: "directory|method|env|env steps|--set lines".
case $lane in
  # Replayed sequence-steps per env step (batch x length x updates / 1000): small 10, upd200 40,
  # b16l50 80 (Dreamer v1: 250); depth16 doubles the conv stacks' width at small's ratio.
  preset) s=runs/preset-screen/cheetah/dreamer
          runs=("$s/small|dreamer|cheetah|100000|"
                "$s/upd200|dreamer|cheetah|100000|--set run.updates_per_train=200"
                "$s/b16l50|dreamer|cheetah|100000|--set agent.batch_size=16 --set agent.seq_len=50 --set run.updates_per_train=100"
                "$s/depth16|dreamer|cheetah|100000|--set agent.world_model.depth=16") ;;
  calibration) c=runs/calibration/cheetah
               runs=("$c/tpil|tpil|cheetah|100000|"
                     "$c/drq|drq|cheetah|100000|") ;;
  *) echo "issue16-runs: unknown lane '$lane' (preset, calibration)" >&2; exit 2 ;;
esac
for r in "${runs[@]}"; do
  IFS='|' read -r base method env steps sets <<<"$r"
  dir=$base/d3a90e-45/seed0
  if [[ -f $dir/status.json ]] && grep -q '"finished"' "$dir/status.json"; then continue; fi
  resume=(); [[ -f $dir/config.json ]] && resume=(--resume)
  mkdir -p "$(dirname "$dir")"
  # shellcheck disable=SC2086  # $sets is a list of --set arguments
  { time nice -n 5 "$bin" train --method "$method" --env "$env" --view expert --preset small --threads 1 --steps "$steps" $sets \
      --out "$dir" --quiet "${resume[@]}"; } >>"$dir.log" 2>&1 || echo "issue16-runs: $dir failed (see $dir.log)" >&2
done
