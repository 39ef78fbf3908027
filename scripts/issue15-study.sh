#!/usr/bin/env bash
# Issue 15's confirmation runs of a screened variant, cheetah, 50k env steps, trained from two
# hard views and evaluated from all four, camera mode and sample. The binary is pinned
# (/work/bin/sensorbench-COMMIT, a copy of build/sensorbench at COMMIT). Variants:
#   combo2-upd200    (session 8) centred logit reward, lambda-return, slow target critic, camera
#                    sweep in the prefill, 4x updates
#   combo2-camhead1  (session 11) the same switches at 1x updates plus the camera head
#                    (agent.camera_head=1), the best of the view-probe screens at 30k
# Resumable: rerun the same command after a kill; finished runs are not retrained.
#   scripts/issue15-study.sh COMMIT [VARIANT]     (VARIANT: combo2-upd200, the default, or combo2-camhead1)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=/work/bin/sensorbench-${1:?usage: $0 COMMIT [VARIANT]}
[[ -x $bin ]] || { echo "issue15-study: no pinned binary $bin" >&2; exit 2; }
export OMP_WAIT_POLICY=PASSIVE
combo2="agent.reward=logit|agent.return_kind=lambda|agent.target_critic_every=100|agent.prefill_sensor=sweep"
case ${2:-combo2-upd200} in
  combo2-upd200) variant="combo2-upd200|$combo2|run.updates_per_train=200" out=results/camera ;;
  combo2-camhead1) variant="combo2-camhead1|$combo2|agent.camera_head=1" out=results/camera/study-camhead1 ;;
  *) echo "issue15-study: unknown variant '$2'" >&2; exit 2 ;;
esac
nice -n "${NICE:-5}" "$bin" camera-study --env cheetah --steps 50000 --variant "$variant" \
  --train-views d5a60e-20,d1a120e-30 --test-views hard --sensor-eval mode,sample --episodes 3 \
  --jobs 2 --threads 1 --name camera-study --runs runs --out "$out"
