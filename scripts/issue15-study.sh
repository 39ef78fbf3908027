#!/usr/bin/env bash
# Issue 15's confirmation run of the screen's best variant (combo2-upd200: centred logit reward,
# lambda-return, slow target critic, camera sweep in the prefill, 4x updates), cheetah, 50k env
# steps, trained from two hard views and evaluated from all four, camera mode and sample. The
# binary is pinned (/work/bin/sensorbench-COMMIT, a copy of build/sensorbench at COMMIT).
# Resumable: rerun the same command after a kill; finished runs are not retrained.
#   scripts/issue15-study.sh COMMIT
set -euo pipefail
cd "$(dirname "$0")/.."
bin=/work/bin/sensorbench-${1:?usage: $0 COMMIT}
[[ -x $bin ]] || { echo "issue15-study: no pinned binary $bin" >&2; exit 2; }
export OMP_WAIT_POLICY=PASSIVE
nice -n 5 "$bin" camera-study --env cheetah --steps 50000 \
  --variant "combo2-upd200|agent.reward=logit|agent.return_kind=lambda|agent.target_critic_every=100|agent.prefill_sensor=sweep|run.updates_per_train=200" \
  --train-views d5a60e-20,d1a120e-30 --test-views hard --sensor-eval mode,sample --episodes 3 \
  --jobs 2 --threads 1 --name camera-study --runs runs --out results/camera
