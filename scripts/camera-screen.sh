#!/usr/bin/env bash
# Issue 15's first screen: short cheetah SENSOR runs from Hard, one per variant, two at a time
# (one thread each), resumable: rerun the same command after a kill and each run continues from
# its newest checkpoint. A variant is "label|--set lines"; without VARIANTS, the two below.
#   scripts/camera-screen.sh BINARY STEPS [OUT [VARIANT...]]
set -euo pipefail
bin=${1:?usage: $0 BINARY STEPS [OUT]} steps=${2:?usage: $0 BINARY STEPS [OUT]} out=${3:-runs/camera-screen}
[[ -x $bin ]] || { echo "camera-screen: '$bin' is not an executable" >&2; exit 2; }
[[ $steps =~ ^[1-9][0-9]*$ ]] || { echo "camera-screen: STEPS must be a positive integer" >&2; exit 2; }
variants=(
  "item1-defaults|"
  "still-prefill|--set agent.prefill_sensor_scale=0"
)
(($# > 3)) && variants=("${@:4}")
export OMP_WAIT_POLICY=PASSIVE
mkdir -p "$out"
for v in "${variants[@]}"; do
  label=${v%%|*} sets=${v#*|}
  dir=$out/$label
  resume=(); [[ -f $dir/config.json ]] && resume=(--resume)
  # shellcheck disable=SC2086  # $sets is a list of --set arguments
  nice -n 5 "$bin" train --method sensor --env cheetah --view hard --preset small --threads 1 --steps "$steps" $sets \
    --out "$dir" --quiet "${resume[@]}" >"$dir.log" 2>&1 &
done
wait
for v in "${variants[@]}"; do
  label=${v%%|*}
  echo "$label: $(tail -n 1 "$out/$label/eval.csv")"
done
