#!/usr/bin/env bash
# Issue 16's runs, lane by lane, all from the expert view, one seed, one thread per run, one run
# at a time per lane (two lanes fill the two cores). Each run is `sensorbench train ... --resume`
# with a pinned binary (/work/bin/sensorbench-COMMIT, a copy of build/sensorbench at COMMIT):
#   drq-screen   item 3, the pixel SAC core toward DrQ's settings (40k env steps each)
#   dadac-screen item 3, DA-DAC (fixed camera) at the settings drq-screen found, as far as a session allows
#   preset       item 4, dreamer on cheetah at several budgets, under
#                runs/preset-screen/<env>/dreamer/<setting>/d3a90e-45/seed0
#   calibration-a, -b, -c  item 5, the controls and the fixed baselines at the `small` preset,
#                under runs/calibration/<env>/<method>/d3a90e-45/seed0 (what `report --name calibration`
#                reads); seed-calibration copies the preset screen's depth16 run in as the start of one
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
  # Item 5: the controls and the fixed baselines at the `small` preset (conv depth 16 for the
  # model-based family, batch 128 and lr 3e-4 for the pixel SAC core), in two lanes of about equal
  # cost. The cheetah dreamer run goes on from the preset screen's depth16 run (100k, the same
  # resolved config), copied in by `scripts/issue16-runs.sh COMMIT seed-calibration` before the
  # lanes start. disentangail-pixels is DisentanGAIL with its image learner (the issue's "its pixel
  # learner too"; the report names a run by its directory). (The drq screen's runs cannot be extended: the SAC replay's capacity is the run's
  # env steps, and a resume refuses a replay saved with another.)
  # (Session 12 moved walker dreamer from lane a's end to lane b's, which had less left to run.)
  calibration-a) c=runs/calibration
                 runs=("$c/cheetah/dreamer|dreamer|cheetah|300000|"
                       "$c/cheetah/dadac|dadac|cheetah|100000|"
                       "$c/cheetah/vmail|vmail|cheetah|100000|"
                       "$c/cheetah/disentangail-pixels|disentangail|cheetah|100000|--set agent.learner=pixels") ;;
  calibration-b) c=runs/calibration
                 runs=("$c/cheetah/drq|drq|cheetah|100000|"
                       "$c/cheetah/tpil|tpil|cheetah|100000|"
                       "$c/walker/drq|drq|walker|100000|"
                       "$c/cheetah/disentangail|disentangail|cheetah|100000|") ;;
  # Session 13 gave walker dreamer 300k (the longest run left) a lane of its own, so that it runs
  # beside the others instead of after them.
  calibration-c) c=runs/calibration
                 runs=("$c/walker/dreamer|dreamer|walker|300000|") ;;
  # Copies the preset screen's depth16 run in as the start of cheetah dreamer (once; a copy already there stays).
  seed-calibration)
    seed() { [[ -e $2 ]] || { mkdir -p "$(dirname "$2")" && cp -a "$1" "$2.tmp" && mv "$2.tmp" "$2"; }; }
    seed runs/preset-screen/cheetah/dreamer/depth16/d3a90e-45 runs/calibration/cheetah/dreamer/d3a90e-45
    exit 0 ;;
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
  # Session 11: what TPIL's discriminator rewards (reward_env_corr in train.csv, from 40990f6), at
  # 20k env steps: the `small` setting and without the domain head (review-model-free.md item 5:
  # with no view gap the gradient reversal can only erase behaviour features).
  tpil-screen) t=runs/tpil-screen/cheetah/tpil
               runs=("$t/small|tpil|cheetah|20000|"
                     "$t/dw0|tpil|cheetah|20000|--set agent.discriminator.domain_weight=0") ;;
  # Session 12: does DA-DAC's D rate unseen expert frames as expert? heldout1 keeps the last demo
  # out of D and logs D's logit on it (disc_heldout_logit) beside training demos' (from 5395550).
  dadac-probe) a=runs/dadac-probe/cheetah/dadac
               runs=("$a/heldout1|dadac|cheetah|20000|--set agent.heldout_demos=1") ;;
  # The same question for TPIL's pair D (binary 7e1d7d0: tpil gained it at 18a7443).
  tpil-probe) t=runs/tpil-probe/cheetah/tpil
              runs=("$t/heldout1|tpil|cheetah|20000|--set agent.heldout_demos=1") ;;
  *) echo "issue16-runs: unknown lane '$lane' (preset, calibration-a, calibration-b, calibration-c, seed-calibration, drq-screen, dadac-screen, tpil-screen, dadac-probe, tpil-probe)" >&2; exit 2 ;;
esac
for r in "${runs[@]}"; do
  IFS='|' read -r base method env steps sets <<<"$r"
  dir=$base/d3a90e-45/seed0
  [[ -z $only || $(basename "$base") == "$only" ]] || continue
  # Skipped when finished at (or past) its env steps; a finished shorter run goes on (--resume).
  if [[ -f $dir/status.json ]] && grep -q '"finished"' "$dir/status.json" \
     && (( $(grep -o '"env_steps": *[0-9]*' "$dir/status.json" | head -1 | grep -o '[0-9]*$') >= steps )); then continue; fi
  resume=(); [[ -f $dir/config.json ]] && resume=(--resume)
  mkdir -p "$(dirname "$dir")"
  # The train process's CPU seconds go to $dir.cpu/<start time> every 20 s (scripts/cpu-watch.sh),
  # so an invocation killed with its session still leaves its cost; `time` covers finished ones.
  mkdir -p "$dir.cpu"
  # shellcheck disable=SC2086  # $sets is a list of --set arguments
  { time { nice -n 5 "$bin" train --method "$method" --env "$env" --view expert --preset small --threads 1 --steps "$steps" $sets \
      --out "$dir" --quiet "${resume[@]}" & pid=$!; scripts/cpu-watch.sh $pid "$dir.cpu/$(date +%s)" & wait $pid; }; } >>"$dir.log" 2>&1 \
    || echo "issue16-runs: $dir failed (see $dir.log)" >&2
done
