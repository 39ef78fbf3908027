#!/usr/bin/env bash
# Issue 18 item 6 again: the six `mi` sweeps (d, a, e on cheetah and walker) with a given number
# of MINE steps, two at a time, each into OUT/mi-<env>-<vary>.csv (+ figures). Resumable: a sweep
# whose CSV is in OUT is skipped, and mi reuses the finished DisentanGAIL runs under runs/mi (the
# campaign restores the shipped ones there), so only the MI is estimated again.
#   scripts/mi-sweeps.sh BIN MINE_STEPS OUT     e.g. /work/bin/sensorbench-ae41b3d 4000 runs/mi-s4000
set -euo pipefail
cd "$(dirname "$0")/.."
(($# == 3)) || { echo "usage: $0 BIN MINE_STEPS OUT" >&2; exit 2; }
bin=$1 steps=$2 out=$3
[[ -x $bin ]] || { echo "mi-sweeps: '$bin' is not an executable" >&2; exit 2; }
[[ $steps =~ ^[1-9][0-9]*$ ]] || { echo "mi-sweeps: MINE_STEPS must be a positive integer" >&2; exit 2; }
mkdir -p "$out" runs
# One set of sweeps at a time: two campaigns started at once would train the same DisentanGAIL
# runs. The second waits, then skips the sweeps shipped meanwhile.
exec 9>runs/.mi-sweeps.lock && flock 9
export OMP_WAIT_POLICY=PASSIVE
sweep() {  # ENV VARY
  [[ -f $out/mi-$1-$2.csv ]] && return 0
  echo "mi-sweeps: $(date -u +%FT%TZ) $1 --vary $2" >&2
  nice -n 5 "$bin" mi --env "$1" --vary "$2" --train-steps 10000 --mine-steps "$steps" --runs runs --out "$out" --threads 1 --quiet ||
    echo "mi-sweeps: $1 --vary $2 failed" >&2
}
for pair in "cheetah e:cheetah d" "cheetah a:walker d" "walker a:walker e"; do
  sweep ${pair%%:*} & p=$!
  sweep ${pair##*:} || true
  wait $p || true
done
echo "mi-sweeps: $(date -u +%FT%TZ) done" >&2
