#!/usr/bin/env bash
# scripts/campaign.sh --report on a made-up tree: what a new machine's campaign does first.
# Checks the parts that were only ever tested by hand (and once shipped over results/ by mistake):
#   - restore: a finished shipped cell comes back to runs/ with its policy; a cell that runs/
#     already has (unfinished, with its checkpoint) is left alone; shipped mi runs come back too;
#   - ship: a finished cell of runs/ reaches results/runs/main (camera.csv cut to its last
#     evaluation) and results/main/policies; an unfinished one does not; a shipped policy is
#     never overwritten;
#   - robustness evaluations: a shipped one comes back to runs/, a live one is shipped;
#   - the report runs with build/sensorbench and the progress table lists every cell; a build
#     older than the sources (sim/, agents/, baselines/, benchmarks/, CMakeLists.txt) is not used
#     for the report;
#   - the progress table's totals; its tune rows, read from runs/tune, survive a new machine
#     without it.
# Exit 0 when all hold, 1 with the first failed check named.
source "$(dirname "${BASH_SOURCE[0]}")/script_test_lib.sh"

mkdir -p "$t/scripts" "$t/build"
cp "$src/scripts/campaign.sh" "$src/scripts/ship-runs.sh" "$src/scripts/ship-policy.sh" "$t/scripts/"
commit() { git -C "$t" -c user.email=t@t -c user.name=t commit -q "$@"; }  # the test repo's commits
git -C "$t" init -q && commit --allow-empty -m t
# The report stands in for the real one: it records its arguments, and --version names the
# commit in build.commit (the build's commit: HEAD's, with a dirty tree).
printf '#!/usr/bin/env bash\n[[ $1 == --version ]] && { echo "sensorbench $(cat %s/build.commit)"; exit 0; }\necho "$@" >"%s/report.args"\n' "$t" "$t" >"$t/build/sensorbench"
echo "$(git -C "$t" rev-parse --short HEAD)-dirty" >"$t/build.commit"
chmod +x "$t/build/sensorbench"

cell() {  # DIR STATE STEPS: a run directory's small files
  mkdir -p "$1"
  printf '{"state": "%s", "env_steps": %s, "cpu_s": 3600}\n' "$2" "$3" >"$1/status.json"
  printf 'env_step,wall_s,return_mean\n%s,10,1.5\n' "$3" >"$1/eval.csv"
  echo '{}' >"$1/config.json"
  printf 'env_step,episode,t,d,a,e\n1000,0,0,3,90,-45\n%s,0,0,3,90,-45\n' "$3" >"$1/camera.csv"
}
cd "$t"
# Shipped earlier: a finished cell with its policy, and a finished mi run.
cell results/runs/main/cheetah/sensor/d3a90e-45/seed0 finished 300000
mkdir -p results/main/policies/cheetah/sensor/d3a90e-45/seed0
echo shipped-policy >results/main/policies/cheetah/sensor/d3a90e-45/seed0/policy.pt
cell results/runs/mi/cheetah/disentangail/d1a90e-45/seed0 finished 10000
# Shipped and also live in runs/ (unfinished there, with a checkpoint): runs/ must win.
cell results/runs/main/cheetah/vmail/d3a90e-45/seed0 finished 300000
cell runs/main/cheetah/vmail/d3a90e-45/seed0 running 42000
mkdir -p runs/main/cheetah/vmail/d3a90e-45/seed0/checkpoints && echo ckpt >runs/main/cheetah/vmail/d3a90e-45/seed0/checkpoints/latest
# Live only: one finished cell (to ship, policy included) and one unfinished (to leave).
cell runs/main/cheetah/sensor/d5a60e-20/seed0 finished 300000
echo new-policy >runs/main/cheetah/sensor/d5a60e-20/seed0/policy.pt
cell runs/main/cheetah/vmail/d5a60e-20/seed0 running 98000
# Shipped, then run again to the end in runs/ with another policy: the shipped policy stays.
cell results/runs/main/cheetah/bc/d5a60e-20/seed0 finished 300000
mkdir -p results/main/policies/cheetah/bc/d5a60e-20/seed0
echo shipped-bc-policy >results/main/policies/cheetah/bc/d5a60e-20/seed0/policy.pt
cell runs/main/cheetah/bc/d5a60e-20/seed0 finished 300000
echo rerun-bc-policy >runs/main/cheetah/bc/d5a60e-20/seed0/policy.pt
# Robustness evaluations (one directory per test view): one shipped, one only in runs/.
rob=main/robustness/cheetah
mkdir -p results/runs/$rob/sensor/d1a120e-30/seed0/d5a60e-20 runs/$rob/vmail-as/d1a120e-30/seed0/d1a120e-30
echo shipped-episodes >results/runs/$rob/sensor/d1a120e-30/seed0/d5a60e-20/episodes.csv
echo live-episodes >runs/$rob/vmail-as/d1a120e-30/seed0/d1a120e-30/episodes.csv
echo live-camera >runs/$rob/vmail-as/d1a120e-30/seed0/d1a120e-30/camera.csv

# The progress table a machine with runs/tune wrote before (this one has no tune trials).
mkdir -p results/main
printf '# old\n\n| cell | seeds done | env steps (per seed) | core-hours |\n|---|---|---|---|\n\n| tune search | trials finished | unfinished trials (env steps) | core-hours |\n|---|---|---|---|\n| runs/tune/sensor-cheetah-d1a120e-30 | 7 | - | 2.38 |\n' >results/main/progress.md

scripts/campaign.sh --report >"$t/out.log" 2>&1 || { cat "$t/out.log" >&2; fail "--report exited non-zero"; }

r=runs/main/cheetah/sensor/d3a90e-45/seed0
[[ -f $r/status.json && -f $r/eval.csv ]] || fail "the shipped finished cell was not restored to $r"
[[ $(cat "$r/policy.pt" 2>/dev/null) == shipped-policy ]] || fail "the restored cell lacks its shipped policy.pt"
[[ -f runs/mi/cheetah/disentangail/d1a90e-45/seed0/status.json ]] || fail "the shipped mi run was not restored"
r=runs/main/cheetah/vmail/d3a90e-45/seed0
grep -q '"running"' "$r/status.json" || fail "restore overwrote the live run $r"
[[ -f $r/checkpoints/latest ]] || fail "restore removed the live run's checkpoint"
left=$(find . -name '*.tmp*' | head -n 1)
[[ -z $left ]] || fail "a temporary copy was left behind: $left"
d=results/runs/main/cheetah/sensor/d5a60e-20/seed0
[[ -f $d/status.json && -f $d/eval.csv && -f $d/config.json ]] || fail "the finished live cell was not shipped to $d"
[[ ! -e $d/policy.pt ]] || fail "ship-runs copied policy.pt into results/runs (it belongs in results/main/policies)"
[[ $(wc -l <"$d/camera.csv") -eq 2 ]] || fail "the shipped camera.csv was not cut to its last evaluation"
[[ $(cat results/main/policies/cheetah/sensor/d5a60e-20/seed0/policy.pt 2>/dev/null) == new-policy ]] || fail "the finished cell's policy was not shipped"
[[ $(cat results/main/policies/cheetah/sensor/d3a90e-45/seed0/policy.pt) == shipped-policy ]] || fail "a shipped policy was overwritten"
[[ $(cat results/main/policies/cheetah/bc/d5a60e-20/seed0/policy.pt) == shipped-bc-policy ]] || fail "a shipped policy was overwritten"
[[ ! -e results/runs/main/cheetah/vmail/d5a60e-20 ]] || fail "an unfinished cell was shipped"
grep -q '"finished"' results/runs/main/cheetah/vmail/d3a90e-45/seed0/status.json || fail "shipping a live unfinished run replaced its shipped finished copy"
[[ $(cat runs/$rob/sensor/d1a120e-30/seed0/d5a60e-20/episodes.csv 2>/dev/null) == shipped-episodes ]] || fail "the shipped robustness evaluation was not restored"
[[ $(cat results/runs/$rob/vmail-as/d1a120e-30/seed0/d1a120e-30/episodes.csv 2>/dev/null) == live-episodes &&
   $(cat results/runs/$rob/vmail-as/d1a120e-30/seed0/d1a120e-30/camera.csv 2>/dev/null) == live-camera ]] || fail "the live robustness evaluation was not shipped"
[[ $(cat report.args 2>/dev/null) == "report --name main --runs runs --out results/main" ]] || fail "the report did not run as expected (args: $(cat report.args 2>/dev/null))"
p=results/main/progress.md
for c in "cheetah sensor d3a90e-45 | 1 (seed0)" "cheetah sensor d5a60e-20 | 1 (seed0)" "cheetah vmail d5a60e-20 | 0 (-) | seed0: 98000" "cheetah vmail d3a90e-45 | 0 (-) | seed0: 42000"; do
  grep -qF "| $c" "$p" || fail "progress.md lacks the row '$c'"
done
grep -qF '| runs/tune/sensor-cheetah-d1a120e-30 | 7 | - | 2.38 |' "$p" || fail "progress.md lost the tune rows that runs/ no longer has"
# Three finished runs and two unfinished, an hour of CPU each.
grep -qF 'Finished: 3 runs (cell x seed), 3.0 core-hours; unfinished: 2, 2.0 core-hours so far.' "$p" || fail "progress.md lacks the right totals: $(grep Finished "$p")"

# A build older than the sources would rewrite results/main with the report code they replaced:
# the report is skipped, and says why. A commit that changes only tests leaves the build current.
mkdir -p benchmarks/report tests && echo new-report-code >benchmarks/report/report.cpp && git add benchmarks/report/report.cpp && commit -m report
rm -f report.args
scripts/campaign.sh --report >"$t/stale.log" 2>&1 || { cat "$t/stale.log" >&2; fail "--report exited non-zero with a stale build"; }
[[ ! -e report.args ]] || fail "the report ran with a build older than the sources"
grep -q 'is older than the sources.*report skipped' "$t/stale.log" || fail "the campaign did not say that it skipped the stale build's report"
git rev-parse --short HEAD >"$t/build.commit"
echo new-test >tests/test_report.cpp && git add tests/test_report.cpp && commit -m test
scripts/campaign.sh --report >"$t/current.log" 2>&1 || fail "--report exited non-zero with a current build"
[[ -e report.args ]] || fail "the report did not run with a build whose sources match HEAD's (only tests changed)"
echo "campaign_script_test: all checks hold"
