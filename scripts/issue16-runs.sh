#!/usr/bin/env bash
# Issue 16's runs, lane by lane, all from the expert view, one seed, one thread per run, one run
# at a time per lane (two lanes fill the two cores). Each run is `sensorbench train ... --resume`
# with a pinned binary (/work/bin/sensorbench-COMMIT, a copy of build/sensorbench at COMMIT):
#   drq-screen   item 3, the pixel SAC core toward DrQ's settings (40k env steps each)
#   dadac-screen item 3, DA-DAC (fixed camera) at the settings drq-screen found, as far as a session allows
#   preset       item 4, dreamer on cheetah at several budgets, under
#                runs/preset-screen/<env>/dreamer/<setting>/d3a90e-45/seed0
#   calibration  items 3 and 5, the controls and the fixed baselines at the `small` preset, under
#                runs/calibration/<env>/<method>/d3a90e-45/seed0 (what `report --name calibration` reads)
# Resumable: rerun the same lane after a kill; each run goes on from its newest checkpoint and a
# finished run is skipped.
#   scripts/issue16-runs.sh COMMIT LANE [SETTING]     (SETTING: only the run of that name, e.g. depth16)
set -euo pipefail
cd "$(dirname "$0")/.."
commit=${1:?usage: $0 COMMIT LANE [SETTING]} lane=${2:?usage: $0 COMMIT LANE [SETTING]} only=${3:-}
bin=/work/bin/sensorbench-$commit
[[ -x $bin ]] || { echo "issue16-runs: no pinned binary $bin" >&2; exit 2; }
export OMP_WAIT_POLICY=PASSIVE
# A run: "directory|method|env|env steps|--set lines".
case $lane in
  # Replayed sequence-steps per env step (batch x length x updates / 1000): small 10, upd200 40,
  # b16l50 80 (Dreamer v1: 250); depth16 doubles the conv stacks' width at small's ratio.
  preset) s=runs/preset-screen/cheetah/dreamer
          runs=("$s/upd200|dreamer|cheetah|100000|--set run.updates_per_train=200"
                "$s/depth16|dreamer|cheetah|100000|--set agent.world_model.depth=16"
                "$s/b16l50|dreamer|cheetah|100000|--set agent.batch_size=16 --set agent.seq_len=50 --set run.updates_per_train=100") ;;
  # The controls and the fixed baselines at the `small` preset; dreamer's `small` run is also
  # the preset screen's `small` point (copied there by ship-runs).
  calibration) c=runs/calibration/cheetah
               runs=("$c/dreamer|dreamer|cheetah|100000|"
                     "$c/tpil|tpil|cheetah|100000|"
                     "$c/drq|drq|cheetah|100000|") ;;
  # DrQ's settings, as far as the budget allows, at 40k env steps (DrQ-v2: 73 there, 9.7 at 20k):
  # small replays 64 x 1/8 = 8 samples per env step; DrQ-v2 256 x 1/4 = 64; DrQ (v1, SAC) used lr 1e-3.
# (Edit this file by rename, e.g. sed -i: a lane's bash reads it while it runs.)
  drq-screen) d=runs/drq-screen/cheetah/drq
              runs=("$d/small|drq|cheetah|40000|"
                    "$d/te4b128|drq|cheetah|40000|--set run.train_every=4 --set agent.batch_size=128"
                    "$d/te4b128lr3|drq|cheetah|40000|--set run.train_every=4 --set agent.batch_size=128 --set agent.actor_lr=3e-4 --set agent.critic_lr=3e-4"
                    "$d/lr3|drq|cheetah|40000|--set agent.actor_lr=3e-4 --set agent.critic_lr=3e-4"
                    "$d/te4b64|drq|cheetah|40000|--set run.train_every=4"
                    "$d/te8b128lr3|drq|cheetah|40000|--set agent.batch_size=128 --set agent.actor_lr=3e-4 --set agent.critic_lr=3e-4") ;;
  # The same settings on DA-DAC (fixed camera), whose update costs about 2.5x drq's (its D and
  # expert batch): te4b128lr3 is about 3.5 core-hours per 100k, te8b128lr3 about half that.
  dadac-screen) a=runs/dadac-screen/cheetah/dadac
                runs=("$a/small|dadac|cheetah|40000|"
                      "$a/te8b128lr3|dadac|cheetah|40000|--set agent.sac.batch_size=128 --set agent.sac.actor_lr=3e-4 --set agent.sac.critic_lr=3e-4"
                      "$a/te4b128lr3|dadac|cheetah|40000|--set run.train_every=4 --set agent.sac.batch_size=128 --set agent.sac.actor_lr=3e-4 --set agent.sac.critic_lr=3e-4") ;;
  *) echo "issue16-runs: unknown lane '$lane' (preset, calibration, drq-screen, dadac-screen)" >&2; exit 2 ;;
esac
for r in "${runs[@]}"; do
  IFS='|' read -r base method env steps sets <<<"$r"
  dir=$base/d3a90e-45/seed0
  [[ -z $only || $(basename "$base") == "$only" ]] || continue
  if [[ -f $dir/status.json ]] && grep -q '"finished"' "$dir/status.json"; then continue; fi
  resume=(); [[ -f $dir/config.json ]] && resume=(--resume)
  mkdir -p "$(dirname "$dir")"
  # shellcheck disable=SC2086  # $sets is a list of --set arguments
  { time nice -n 5 "$bin" train --method "$method" --env "$env" --view expert --preset small --threads 1 --steps "$steps" $sets \
      --out "$dir" --quiet "${resume[@]}"; } >>"$dir.log" 2>&1 || echo "issue16-runs: $dir failed (see $dir.log)" >&2
done
