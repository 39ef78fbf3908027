#!/usr/bin/env bash
# Issue 15's screens, round by round, as they were run (cheetah SENSOR from Hard d5a60e-20,
# small preset, seed 0, one thread per run, two runs at a time): each round is one
# scripts/camera-screen.sh call with a pinned binary (/work/bin/sensorbench-<commit>, a copy of
# build/sensorbench at that commit). Resumable: rerun the same round after a kill.
#   scripts/issue15-screen.sh ROUND      (ROUND: 2 to 7; rounds 8 to 10 take a variant: 8 camhead1)
set -euo pipefail
cd "$(dirname "$0")/.."
out=runs/camera-screen steps=20000
case ${1:?usage: $0 ROUND} in
  2) b=/work/bin/sensorbench-58ac1eb
     scripts/camera-screen.sh $b $steps $out "logit|--set agent.reward=logit" \
       "lambda-target|--set agent.return_kind=lambda --set agent.target_critic_every=100" ;;
  3) b=/work/bin/sensorbench-58ac1eb
     scripts/camera-screen.sh $b $steps $out "sweep|--set agent.prefill_sensor=sweep" "upd200|--set run.updates_per_train=200" ;;
  4) b=/work/bin/sensorbench-58ac1eb
     c="--set agent.reward=logit --set agent.return_kind=lambda --set agent.target_critic_every=100 --set agent.prefill_sensor=sweep"
     scripts/camera-screen.sh $b $steps $out "combo2|$c" "combo2-upd200|$c --set run.updates_per_train=200" ;;
  5) b=/work/bin/sensorbench-b714712
     scripts/camera-screen.sh $b $steps $out "pess1|--set agent.pessimism=1" "pess10|--set agent.pessimism=10" ;;
  # Round 6: the discriminator's signal (D stayed at chance in rounds 2-5), on top of the only
  # variant that ended inside the pose box (combo2-upd200).
  6) b=/work/bin/sensorbench-0e4c938
     c="--set agent.reward=logit --set agent.return_kind=lambda --set agent.target_critic_every=100 --set agent.prefill_sensor=sweep --set run.updates_per_train=200"
     scripts/camera-screen.sh $b $steps $out "c2u-strongD|$c --set agent.disc_lr=8e-4 --set agent.gp_weight=0.1" ;;
  # Round 7 (session 10): where the camera's signal is lost. Three 30k runs (combo2; combo2 with
  # free nats 1; with camera exploration noise 0.5) under runs/view-probe, then `view-probe` of each
  # along d, a and e, for the expert's and a random policy's states (results/camera/view-probe/,
  # .../freenats1/, .../camnoise05/).
  7) b=/work/bin/sensorbench-4fd6c14 probe=build/sensorbench
     c="--set agent.reward=logit --set agent.return_kind=lambda --set agent.target_critic_every=100 --set agent.prefill_sensor=sweep"
     for v in "combo2|" "combo2-freenats1|--set agent.world_model.free_nats=1" "combo2-camnoise05|--set agent.sensor_expl_noise=0.5"; do
       name=${v%%|*} sets=${v#*|} dir=runs/view-probe/cheetah-sensor-$name-d5a60e-20
       resume=(); [[ -f $dir/config.json ]] && resume=(--resume)
       grep -qs '"finished"' "$dir/status.json" || { time nice -n 5 "$b" train --method sensor --env cheetah --view d5a60e-20 --preset small \
         --threads 1 --steps 30000 $c $sets --out "$dir" --quiet "${resume[@]}"; } >>"$dir.log" 2>&1
       out=results/camera/view-probe; [[ $name == combo2 ]] || out=$out/${name#combo2-}
       for p in expert random; do for x in d a e; do
         "$probe" view-probe --run "$dir" --vary $x --policy $p --episodes 2 --quiet --out "$out"
       done; done
     done ;;
  # Round 8 (session 11): the camera head (agent.camera_head, a pose head on the GRU state) on top
  # of combo2 at weights 1 and 100 (at 1 its loss is ~0.17 beside a reconstruction loss of ~11,300);
  # the same 30k runs and probes as round 7 (results/camera/view-probe/camhead1/, .../camhead100/);
  # camhead1-camnoise05 adds camera exploration noise 0.5 (session 11's last screen);
  # camhead1-bound1 bounds the camera actions' pre-tanh mean at 1 (session 12: the cameras that
  # miss park at range ends, where a mean bound of 5 leaves tanh no slope to come back on).
  # Round 9 (session 12): the same protocol with binary 5395550 (per-axis camera noise; trains
  # every round-8 variant identically): camhead1-axisnoise = noise 0.5 on a and e, 0.1 on d;
  # camhead1-dstep02 = a 5x smaller distance step (0.2 m per unit action: the cameras that come
  # home miss on d, which moves 10% of its range per step against 0.6-1.1% for a and e), the
  # prefill's d sweep 5x longer so that it covers the same box; camhead1-motorD = D judges motor
  # actions only (with camera actions in D's input every camera move looks un-expert, so the
  # camera may stop wherever it first gets to); camhead1-D4 = D's learning rate 5x (4e-4; at
  # 8e-5 its outputs span 0.49-0.51 over the whole d range at 30k, so the camera's reward is
  # mostly noise); camhead1-seed1 = camhead1 at seed 1 (every screen so far is seed 0, and at 10k
  # nearly every one of them has its camera at the same corner, (10, 180, 0): the shared
  # initialisation, not the switch, decides the early drift); camhead1-D4-seed1 likewise.
  # Round 10 (planned in session 13, after the 100k study's probes: D points home along d and e,
  # imagination's home-coming is weak or wrong-signed near the expert view): camhead3 and
  # camhead3-seed1, a camera head between round 8's 1 (converges, biased) and 10 (a corner).
  8|9|10) b=/work/bin/sensorbench-1a15f67 probe=/work/bin/sensorbench-1a15f67  # 40990f6 trains the SENSOR family identically
     [[ $1 != 8 ]] && b=/work/bin/sensorbench-5395550 probe=/work/bin/sensorbench-5395550
     c="--set agent.reward=logit --set agent.return_kind=lambda --set agent.target_critic_every=100 --set agent.prefill_sensor=sweep"
     v=${2:?usage: $0 8 camhead1|camhead10|camhead100|camhead1-camnoise05|camhead1-bound1 or $0 9 camhead1-axisnoise|camhead1-dstep02|camhead1-motorD|camhead1-D4|camhead1-seed1|camhead1-D4-seed1 or $0 10 camhead3|camhead3-seed1}
     case $v in camhead1) sets="--set agent.camera_head=1" ;;
                camhead3) sets="--set agent.camera_head=3" ;;
                camhead3-seed1) sets="--set agent.camera_head=3 --seed 1" ;;
                camhead10) sets="--set agent.camera_head=10" ;;
                camhead100) sets="--set agent.camera_head=100" ;;
                camhead1-camnoise05) sets="--set agent.camera_head=1 --set agent.sensor_expl_noise=0.5" ;;
                camhead1-bound1) sets="--set agent.camera_head=1 --set agent.sensor_mean_bound=1" ;;
                camhead1-axisnoise) sets="--set agent.camera_head=1 --set agent.sensor_expl_noise_axes=[0.1,0.5,0.5]" ;;
                camhead1-seed1) sets="--set agent.camera_head=1 --seed 1" ;;
                camhead1-D4-seed1) sets="--set agent.camera_head=1 --set agent.disc_lr=4e-4 --seed 1" ;;
                camhead1-D4) sets="--set agent.camera_head=1 --set agent.disc_lr=4e-4" ;;
                camhead1-motorD) sets="--set agent.camera_head=1 --set agent.disc_action=motor" ;;
                camhead1-dstep02) sets="--set agent.camera_head=1 --set sim.sensor_scale=[0.2,1,1] --set agent.prefill_sweep_steps=[25,90,45]" ;;
                *) echo "issue15-screen: unknown round-8/9/10 variant '$v'" >&2; exit 2 ;; esac
     dir=runs/view-probe/cheetah-sensor-combo2-$v-d5a60e-20
     resume=(); [[ -f $dir/config.json ]] && resume=(--resume)
     mkdir -p runs/view-probe
     grep -qs '"finished"' "$dir/status.json" || { time "$b" train --method sensor --env cheetah --view d5a60e-20 --preset small \
       --threads 1 --steps 30000 $c $sets --out "$dir" --quiet "${resume[@]}"; } >>"$dir.log" 2>&1
     for p in expert random; do for x in d a e; do
       "$probe" view-probe --run "$dir" --vary $x --policy $p --episodes 2 --quiet --out results/camera/view-probe/$v
     done; done ;;
  *) echo "issue15-screen: unknown round '$1'" >&2; exit 2 ;;
esac
