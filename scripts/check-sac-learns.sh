#!/usr/bin/env bash
# The SAC core learns on states: a 50k-step walker run of `sac-state` (the learner behind the
# state experts) must end above 80 and above twice its untrained return (random walker policies
# score about 36). It was the ctest `SacLearning` test until session 18; it left the test suite
# because real learning is checked by runs, not by a timed test (about 4.5 minutes on one core).
#   scripts/check-sac-learns.sh [BINARY]     default: build/sensorbench
# Exit 0 when it learns, 1 when it does not, 2 on bad input.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build/sensorbench}
[[ -x $bin ]] || { echo "check-sac-learns: no executable binary at $bin" >&2; exit 2; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
OMP_NUM_THREADS=1 "$bin" train --method sac-state --env walker --view d3a90e-45 --preset small --threads 1 --quiet \
  --set run.env_steps=50000 --set run.eval_every=25000 --set run.eval_episodes=3 \
  --set agent.random_steps=2000 --set agent.update_after=2000 --out "$dir/run"
# eval.csv: a header, then rows at 0, 25k and 50k env steps.
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "return_mean") c = i }
  NR == 2 { untrained = $c } NR == 4 { trained = $c }
  END {
    if (!c) { print "check-sac-learns: eval.csv has no return_mean column"; exit 1 }
    if (NR != 4) { print "check-sac-learns: eval.csv has " NR - 1 " rows, not 3"; exit 1 }
    floor = untrained > 36 ? untrained : 36
    printf "check-sac-learns: walker return %.1f untrained, %.1f at 50k env steps\n", untrained, trained
    if (trained > 80 && trained > 2 * floor) { print "check-sac-learns: learns"; exit 0 }
    print "check-sac-learns: does NOT learn (needs > 80 and > " 2 * floor ")"; exit 1
  }' "$dir/run/eval.csv"
