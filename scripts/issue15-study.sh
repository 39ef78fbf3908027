#!/usr/bin/env bash
# Issue 15's confirmation runs of a screened variant, cheetah, 50k env steps, trained from two
# hard views and evaluated from all four, camera mode and sample. The binary is pinned
# (/work/bin/sensorbench-COMMIT, a copy of build/sensorbench at COMMIT). Variants:
#   combo2-upd200    (session 8) centred logit reward, lambda-return, slow target critic, camera
#                    sweep in the prefill, 4x updates
#   combo2-camhead1  (session 11) the same switches at 1x updates plus the camera head
#                    (agent.camera_head=1), the best of the view-probe screens at 30k
#   combo2-camhead1-D4  (session 13) plus D's learning rate 5x (4e-4): the 100k study of
#                    combo2-camhead1 converged from one training view to a point 0.7 m too
#                    close, where D's span along d was 0.05; at 4e-4 the 30k screens' span doubled
# Resumable: rerun the same command after a kill; finished runs are not retrained. The pinned
# COMMIT trains; the table is written last by the evaluation binary (EVAL_COMMIT, below).
#   scripts/issue15-study.sh COMMIT [VARIANT [ENV STEPS [METHOD]]]
#     VARIANT: combo2-upd200 (the default), combo2-camhead1 or combo2-camhead1-D4; ENV and STEPS (default cheetah
#     50000) other than those train fresh runs under runs/camera-study-<STEPS/1000>k and write
#     results/camera/study-<VARIANT>-<ENV>-<STEPS/1000>k (session 12: item 4's 100k study of
#     combo2-camhead1, the candidate default, on both envs).
#     METHOD: sensor (the default) or vmail-as (session 14: item 4's "V-MAIL-AS runs with the same
#     fixes and is reported beside it"; its single actor's lambda-return needs agent.bootstrap=true,
#     which SENSOR has by default, so that is added); results go to ...-<STEPS/1000>k-vmail-as.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=/work/bin/sensorbench-${1:?usage: $0 COMMIT [VARIANT [ENV STEPS [METHOD]]]}
env=${3:-cheetah} steps=${4:-50000} method=${5:-sensor} name=camera-study
[[ -x $bin ]] || { echo "issue15-study: no pinned binary $bin" >&2; exit 2; }
export OMP_WAIT_POLICY=PASSIVE
combo2="agent.reward=logit|agent.return_kind=lambda|agent.target_critic_every=100|agent.prefill_sensor=sweep"
case ${2:-combo2-upd200} in
  combo2-upd200) variant="combo2-upd200|$combo2|run.updates_per_train=200" out=results/camera ;;
  combo2-camhead1) variant="combo2-camhead1|$combo2|agent.camera_head=1" out=results/camera/study-camhead1 ;;
  combo2-camhead1-D4) variant="combo2-camhead1-D4|$combo2|agent.camera_head=1|agent.disc_lr=4e-4" out=results/camera/study-camhead1-D4 ;;
  *) echo "issue15-study: unknown variant '$2'" >&2; exit 2 ;;
esac
case $method in
  sensor) ;;
  vmail-as) variant+="|agent.bootstrap=true" ;;
  *) echo "issue15-study: METHOD must be sensor or vmail-as" >&2; exit 2 ;;
esac
[[ $env == cheetah || $env == walker ]] || { echo "issue15-study: ENV must be cheetah or walker" >&2; exit 2; }
[[ $steps =~ ^[1-9][0-9]*000$ ]] || { echo "issue15-study: STEPS must be a whole number of thousands" >&2; exit 2; }
if [[ $env != cheetah || $steps != 50000 ]]; then
  name=camera-study-$((steps / 1000))k out=results/camera/study-${variant%%|*}-$env-$((steps / 1000))k
fi
[[ $method == sensor ]] || out+=-$method
study_args=(camera-study --env "$env" --method "$method" --steps "$steps" --variant "$variant" --train-views d5a60e-20,d1a120e-30
            --sensor-eval mode,sample --episodes 3 --threads 1 --name "$name" --runs runs --out "$out")
nice -n "${NICE:-5}" "$bin" "${study_args[@]}" --test-views hard --jobs 2 &
study=$!
# Each training cell runs as a `matrix` child; their CPU seconds go to runs/$name.cpu/<date>-<pid>
# every 20 s (scripts/cpu-watch.sh), so a session's kill still leaves what each invocation cost;
# <date>-<pid>.cmd names the cell (its command line).
mkdir -p "runs/$name.cpu"
while kill -0 $study 2>/dev/null; do
  for pid in $(pgrep -f -- "matrix .*--name $name .*--methods $method " || true); do
    f=runs/$name.cpu/$(date +%F)-$pid  # pids repeat across sessions, not within a day's one
    [[ -e $f.watch ]] || { touch "$f.watch"; tr '\0' ' ' <"/proc/$pid/cmdline" >"$f.cmd" || true; scripts/cpu-watch.sh "$pid" "$f" & }
  done
  sleep 20
done
wait $study
# The table and figures once more from the finished runs, by an evaluation binary whose sampled
# rows regenerate (EVAL_COMMIT, default 407f514: since then evaluation seeds its sampling per
# episode; the training binary's sampled rows are one draw of its process's stream), with the
# expert view among the test views (item 4: the return from the hard views against the expert's).
eval_bin=/work/bin/sensorbench-${EVAL_COMMIT:-407f514}
[[ -x $eval_bin ]] || { echo "issue15-study: no evaluation binary $eval_bin" >&2; exit 2; }
nice -n "${NICE:-5}" "$eval_bin" "${study_args[@]}" --test-views hard,expert --eval-only --quiet
