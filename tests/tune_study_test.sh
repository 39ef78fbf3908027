#!/usr/bin/env bash
# scripts/tune-study.sh with a stand-in binary: what runs and what ships.
#   - nothing shipped: the search runs (budget 8), then the two seed-1 checks, the best one with
#     best.txt's --set lines; each result lands in OUT;
#   - all shipped: nothing runs again and the shipped files stay as they were;
#   - two studies started at once: each part runs once, one tune at a time.
# Exit 0 when all hold, 1 with the first failed check named.
source "$(dirname "${BASH_SOURCE[0]}")/script_test_lib.sh"
mkdir -p "$t/scripts" && cp "$src/scripts/tune-study.sh" "$t/scripts/"
# The stand-in tune: logs its arguments, writes RUNS/tune/<study>/tune.csv (and tune.png) naming
# its seed, and ends with best.txt-like lines; it logs its start and end and takes 0.2 s.
cat >"$t/fake" <<'FAKE'
#!/usr/bin/env bash
echo "$*" >>"$(dirname "$0")/calls"
echo "start $$" >>"$(dirname "$0")/events"; sleep 0.2; echo "end $$" >>"$(dirname "$0")/events"
runs=runs seed=0
while (($#)); do case $1 in --runs) runs=$2; shift ;; --seed) seed=$2; shift ;; esac; shift; done
d=$runs/tune/sensor-cheetah-d1a120e-30 && mkdir -p "$d"
echo "trial,objective,seed" >"$d/tune.csv" && echo "1,42,$seed" >>"$d/tune.csv" && echo png >"$d/tune.png"
printf 'stopped: MAXEVAL_REACHED\nbest: trial 3, objective 112.16: --set agent.eps0=0.3761 --set agent.ensemble=[7,4]\n  run dir x\nwrote y\n'
FAKE
chmod +x "$t/fake"
cd "$t"
scripts/tune-study.sh "$t/fake" small out >log 2>&1 || { cat log >&2; fail "the first run exited non-zero"; }
[[ $(wc -l <calls) -eq 3 ]] || fail "expected 3 tune calls, got $(wc -l <calls)"
grep -q -- "--budget 8 --runs runs$" <(sed -n 1p calls) || fail "the search call was: $(sed -n 1p calls)"
grep -q -- "--budget 1 --seed 1 --runs runs/tune-seed1$" <(sed -n 2p calls) || fail "the defaults check was: $(sed -n 2p calls)"
grep -q -- "--set agent.eps0=0.3761 --set agent.ensemble=\[7,4\] --budget 1 --seed 1 --runs runs/tune-best-seed1$" <(sed -n 3p calls) ||
  fail "the best-point check was: $(sed -n 3p calls)"
for f in tune.csv tune.png best.txt defaults-seed1.csv best-seed1.csv; do [[ -s out/$f ]] || fail "out/$f was not shipped"; done
grep -q "^1,42,1$" out/best-seed1.csv || fail "best-seed1.csv is not the seed-1 table"
grep -q "^best: trial 3" out/best.txt || fail "best.txt lacks the best line"
[[ -z $(find . -name '*.tmp') ]] || fail "a temporary file was left behind"
cp out/tune.csv shipped.csv
: >calls
scripts/tune-study.sh "$t/fake" small out >log 2>&1 || { cat log >&2; fail "the second run exited non-zero"; }
[[ ! -s calls ]] || fail "a shipped study ran again: $(cat calls)"
cmp -s out/tune.csv shipped.csv || fail "the shipped tune.csv changed"
# Two at once into a new OUT: the second waits for the first, then finds every part shipped.
: >calls && : >events
scripts/tune-study.sh "$t/fake" small out2 >log2a 2>&1 & first=$!
scripts/tune-study.sh "$t/fake" small out2 >log2b 2>&1 || { cat log2b >&2; fail "the second of two studies at once exited non-zero"; }
wait $first || { cat log2a >&2; fail "the first of two studies at once exited non-zero"; }
overlap=$(first_overlap events)
[[ $(wc -l <calls) -eq 3 && -z $overlap ]] || fail "two studies at once made $(wc -l <calls) tune calls, not 3 (overlap at line ${overlap:-none})"
echo "tune_study_test: all checks hold"
