#!/usr/bin/env bash
# Issue 18 item 3: the tune study of eps0 and the ensemble sizes (cheetah sensor from d1a120e-30,
# 8 evaluations of 50k env steps), then two seed checks of it, each a one-point tune at seed 1:
# the search's first point (the defaults) and its best point. Each part ships to OUT (tune.csv,
# tune.png, best.txt; defaults-seed1.csv; best-seed1.csv) through a temporary name, and is
# skipped once shipped: a rerun would find every trial cached and write tables that say so,
# losing which trials the search trained. tune reuses finished trials and resumes one in flight.
#   scripts/tune-study.sh BIN PRESET OUT     e.g. /work/bin/sensorbench-ae41b3d small results/tune
set -euo pipefail
cd "$(dirname "$0")/.."
(($# == 3)) || { echo "usage: $0 BIN PRESET OUT" >&2; exit 2; }
bin=$1 preset=$2 out=$3
[[ -x $bin ]] || { echo "tune-study: '$bin' is not an executable" >&2; exit 2; }
export OMP_WAIT_POLICY=PASSIVE
tune=(tune --method sensor --env cheetah --view d1a120e-30 --params eps0,ensemble --steps 50000 --preset "$preset" --threads 1 --quiet)
study=sensor-cheetah-d1a120e-30
mkdir -p "$out" runs
# One study at a time: two campaigns started at once would train the same trials in one directory.
# The second waits, then finds each part shipped.
exec 9>runs/.tune-study.lock && flock 9
ship() { cp "$1" "$2.tmp" && mv "$2.tmp" "$2"; }  # SRC DEST

if [[ -f $out/tune.csv && -f $out/best.txt ]]; then
  echo "tune-study: the search is shipped in $out" >&2
else
  mkdir -p runs/tune
  nice -n 5 "$bin" "${tune[@]}" --budget 8 --runs runs >"runs/tune/$study.log" 2>&1 ||
    { echo "tune-study: the search failed (see runs/tune/$study.log)" >&2; exit 1; }
  for f in tune.csv tune.png; do ship "runs/tune/$study/$f" "$out/$f"; done
  tail -n 4 "runs/tune/$study.log" >"$out/best.txt.tmp" && mv "$out/best.txt.tmp" "$out/best.txt"
fi

# check NAME RUNS [--set ...]: the search's start point, moved by the --set lines, at seed 1.
check() {
  local name=$1 runs=$2
  shift 2
  [[ -f $out/$name-seed1.csv ]] && return 0
  mkdir -p "$runs/tune"
  if nice -n 5 "$bin" "${tune[@]}" "$@" --budget 1 --seed 1 --runs "$runs" >"$runs/tune/$study.log" 2>&1; then
    ship "$runs/tune/$study/tune.csv" "$out/$name-seed1.csv"
  else
    echo "tune-study: the $name seed check failed (see $runs/tune/$study.log)" >&2
  fi
}
# How far a trial's objective moves with the seed alone, at the defaults and at the optimum
# (whose --set lines best.txt names), so that the optimum's gain can be read against it.
check defaults runs/tune-seed1
read -ra best < <(sed -n 's/^best: [^:]*: //p' "$out/best.txt")
((${#best[@]})) || { echo "tune-study: $out/best.txt names no best point" >&2; exit 1; }
check best runs/tune-best-seed1 "${best[@]}"
