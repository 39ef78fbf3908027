#!/usr/bin/env bash
# The smoke matrix: every method of the paper on both envs for a tiny horizon, then the report,
# then checks that every cell finished and the CSVs have their schema. Numbers mean nothing.
# Usage: scripts/smoke-matrix.sh [RUNS_DIR [REPORT_DIR]]  (needs a built build/sensorbench)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
runs="${1:-runs}"
out="${2:-results/smoke}"
sb=build/sensorbench
start=$(date +%s)
"$sb" matrix --preset smoke --runs "$runs" --jobs "${SENSORBENCH_JOBS:-2}"
"$sb" report --name smoke --runs "$runs" --out "$out"

fail() { echo "smoke matrix: $*" >&2; exit 1; }
plan=$("$sb" matrix --preset smoke --runs "$runs" --plan)
cells=$(($(printf '%s\n' "$plan" | wc -l) - 1))
not_done=$(printf '%s\n' "$plan" | awk -F'\t' 'NR > 1 && $6 != "done"' | wc -l)
((cells > 0)) || fail "the plan lists no cells"
((not_done == 0)) || fail "$not_done of $cells cells did not finish: $(printf '%s\n' "$plan" | awk -F'\t' 'NR > 1 && $6 != "done" {print $7}' | tr '\n' ' ')"
want='env,method,view,seeds,env_steps,return_mean,return_std,normalized_mean,view_error_start,view_error_final'
head -1 "$out/final.csv" | grep -q "^$want" || fail "final.csv does not start with the columns $want"
rows=$(($(wc -l < "$out/final.csv") - 1))
((rows == cells)) || fail "final.csv has $rows rows for $cells cells"
head -1 "$out/curves.csv" | grep -q '^env,method,view,env_step,seeds,return_mean,return_std' || fail "curves.csv header"
head -1 "$out/consistency.csv" | grep -q '^env,initial_view,view,sensor_seeds' || fail "consistency.csv header"
for f in ablation.csv robustness.csv; do [[ -s "$out/$f" ]] || fail "$f missing"; done
awk -F, 'NR > 1 && ($6 == "" || $5 <= 0) {bad = 1} END {exit bad}' "$out/final.csv" || fail "final.csv has a row without a return"
ls "$out"/curves-*.png > /dev/null || fail "no learning-curve figures"
echo "smoke matrix: $cells cells finished, CSVs and figures in $out ($(($(date +%s) - start)) s)"
