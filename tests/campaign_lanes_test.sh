#!/usr/bin/env bash
# scripts/campaign.sh from an empty runs/, with a stand-in binary whose cells take a moment: every
# one of the 80 cells runs exactly once, in lanes, both lanes work, seed 0 of cheetah's Table 1
# comes before its seeds 1-2, a lane goes on to the next block while the other still runs the last
# cell of the one before (no idle core at a block's end), Table 1's seeds 1-2 come in the goal's
# order, the main figure's block checkpoints every 10,000 env steps and the others every 2,000, each
# cell runs at --threads (1 unless told), --until skips the cells that cannot end in time and --fill
# runs them once nothing else fits (and says so when another lane claimed one first), two campaigns
# started at once take turns at the robustness evaluations and restore the shipped runs once, one
# copy at a time, a block's checkpointed cells resume before its fresh ones, the builds' lock is
# released before the cells run, and the pinned binary never writes the report (this tree has no
# build/ here: the pin's older report would drop results/main's newer columns). Exit 0 when all
# hold, 1 with the first failed check named.
source "$(dirname "${BASH_SOURCE[0]}")/script_test_lib.sh"
mkdir -p "$t/scripts" "$t/bin" "$t/results/tune" "$t/results/mi"
cp "$src/scripts/campaign.sh" "$src/scripts/ship-runs.sh" "$src/scripts/ship-policy.sh" "$src/scripts/mi-sweeps.sh" "$src/scripts/tune-study.sh" "$t/scripts/"
git -C "$t" init -q && git -C "$t" -c user.email=t@t -c user.name=t commit -q --allow-empty -m t
# Shipped already, so the campaign skips them: the tune study and the six mi sweeps.
for f in tune.csv defaults-seed1.csv best-seed1.csv; do echo shipped >"$t/results/tune/$f"; done
echo "best: trial 1, objective 1: --set agent.eps0=0.1" >"$t/results/tune/best.txt"
for e in cheetah walker; do for v in d a e; do echo shipped >"$t/results/mi/mi-$e-$v.csv"; done; done
# The stand-in: `matrix --plan` lists envs x methods x views x seeds (a view set stands for two
# views), a cell is done once its directory has `done`; `matrix ... --cell K` claims the cell as
# matrix does (exit 3 if held), logs start and end, and takes 0.1 s, but cheetah's V-MAIL from
# Expert at seed 1 (the first cell after seed 0) waits (up to 30 s) until a cell of the next
# block has started, which only a lane that moved on can do. A report is logged; anything else
# succeeds.
cat >"$t/bin/sensorbench-fake" <<'FAKE'
#!/usr/bin/env bash
[[ $1 == report ]] && echo "$*" >>pin-reports
# A robustness evaluation logs its start and end and takes half a second.
if [[ $1 == robustness ]]; then echo "start $$" >>robustness-events; sleep 0.5; echo "end $$" >>robustness-events; exit 0; fi
[[ $1 == matrix ]] || exit 0
shift
envs= methods= views= seeds=1 cell=-1 plan=0 every=none threads=none
while (($#)); do
  case $1 in
    --envs) envs=$2; shift ;; --methods) methods=$2; shift ;; --views) views=$2; shift ;;
    --seeds) seeds=$2; shift ;; --cell) cell=$2; shift ;; --threads) threads=$2; shift ;; --plan) plan=1 ;;
    --set) [[ $2 == run.checkpoint_every=* ]] && every=${2#*=}; shift ;;
  esac
  shift
done
[[ $views == consistency ]] && views=d3a90e-45,d3a80e-30,d4a80e-30,d5a60e-20
k=0 rows=()
for e in ${envs//,/ }; do for m in ${methods//,/ }; do for v in ${views//,/ }; do for ((s = 0; s < seeds; ++s)); do
  d=runs/main/$e/$m/$v/seed$s
  state=todo; [[ -f $d/done ]] && state=done
  [[ $state == todo && -f $d.claim ]] && ! flock -n "$d.claim" true && state=running
  rows+=("$k	$e	$m	$v	$s	$state	$d"); k=$((k + 1))
done; done; done; done
if ((plan)); then printf 'cell\tenv\tmethod\tview\tseed\tstate\tdir\n'; printf '%s\n' "${rows[@]}"; exit 0; fi
((cell >= 0)) || { echo "the campaign ran matrix without --cell" >&2; exit 1; }
IFS=$'\t' read -r _ _ _ _ _ _ d <<<"${rows[$cell]}"
mkdir -p "$(dirname "$d")"
# Shared: the campaign holds the builds' lock exclusively; the other lane's check does not.
flock -n -s "$SENSORBENCH_BIN_DIR/.build.lock" true || echo "$d" >>build-lock-held
exec 8>"$d.claim"; flock -n 8 || exit 3
# FAKE_CLAIMED_LATE: another lane claims this cell between the plan and the run (exit 3).
[[ $d == "${FAKE_CLAIMED_LATE:-}" ]] && exit 3
[[ -f $d/done ]] && exit 0
echo "start $d $PPID" >>events
echo "$d $every" >>cadences
echo "$d $threads" >>threads
if [[ $d == runs/main/cheetah/vmail/d3a90e-45/seed1 ]]; then
  for ((i = 0; i < 300; ++i)); do grep -q '^start runs/main/cheetah/sensor/.*/seed[12] ' events && break; sleep 0.1; done
else
  sleep 0.1
fi
touch "$d/done"
echo "end $d" >>events
FAKE
chmod +x "$t/bin/sensorbench-fake"
cd "$t"
SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --lanes 2 >log 2>&1 || { cat log >&2; fail "the campaign exited non-zero"; }
[[ -f events ]] || { cat log >&2; fail "no cell ran"; }
# The line number in events of the first or last start of a cell matching PATTERN (empty if none).
first() { grep -n "^start $1 " events | head -1 | cut -d: -f1 || true; }
last() { grep -n "^start $1 " events | tail -1 | cut -d: -f1 || true; }
# On each env, 3 seeds of sensor and vmail from the 4 consistency views (24) and of the 5 figure
# methods from Hard (15); and block e's sensor and vmail-as from d1a120e-30 at seed 0 (2).
expected=80
[[ $(grep '^start' events | awk '{print $2}' | sort -u | wc -l) -eq $expected ]] ||
  fail "$(grep '^start' events | awk '{print $2}' | sort -u | wc -l) distinct cells ran, not $expected"
[[ $(grep '^start' events | awk '{print $2}' | sort | uniq -d | wc -l) -eq 0 ]] || fail "a cell ran twice: $(grep '^start' events | awk '{print $2}' | sort | uniq -d | head -1)"
[[ $(grep -c '^end' events) -eq $expected ]] || fail "a started cell did not end"
# Seeds 1-2 run in one call of the lanes (seed 0 in three more: before the mi sweeps, then
# before and in the extras).
[[ $(grep '^start .*/seed[12] ' events | awk '{print $3}' | sort -u | wc -l) -eq 2 ]] || fail "seeds 1-2 did not run in two lanes"
# While the slow first cell (cheetah vmail d3a90e-45 seed 1) ran, the other lane finished its
# block's cells and went on into the next block (cheetah sensor from Hard, Easy and Medium).
slow_end=$(grep -n '^end runs/main/cheetah/vmail/d3a90e-45/seed1$' events | cut -d: -f1)
first_next=$(first 'runs/main/cheetah/sensor/.*/seed[12]')
[[ -n $slow_end && -n $first_next ]] || fail "the slow cell or the next block's cells did not run"
((first_next < slow_end)) || fail "no lane started the next block while the slow cell ran (an idle lane)"
# Cheetah's Table 1 at seed 0 before any cell of seeds 1-2.
last_seed0=$(last 'runs/main/cheetah/\(sensor\|vmail\)/d[0-9a-e-]*/seed0')
first_seed1=$(first 'runs/main/[a-z]*/[a-z-]*/d[0-9a-e-]*/seed[12]')
[[ -n $last_seed0 && -n $first_seed1 ]] && ((last_seed0 < first_seed1)) || fail "a cell of seeds 1-2 started before cheetah's Table 1 at seed 0"
# Table 1's seeds 1-2 in the goal's order: SENSOR from Expert only after SENSOR from Hard, Easy
# and Medium.
last_goal=$(last 'runs/main/cheetah/sensor/d\(5a60e-20\|3a80e-30\|4a80e-30\)/seed[12]')
first_expert=$(first 'runs/main/cheetah/sensor/d3a90e-45/seed[12]')
[[ -n $last_goal && -n $first_expert ]] && ((first_expert > last_goal)) || fail "SENSOR from Expert started before the goal's SENSOR cells"
# V-MAIL from Medium (shorter cells) before SENSOR from Easy, after SENSOR from Hard.
first_vmail_medium=$(first 'runs/main/cheetah/vmail/d4a80e-30/seed[12]')
first_sensor_easy=$(first 'runs/main/cheetah/sensor/d3a80e-30/seed[12]')
first_sensor_hard=$(first 'runs/main/cheetah/sensor/d5a60e-20/seed[12]')
[[ -n $first_vmail_medium && -n $first_sensor_easy && -n $first_sensor_hard ]] &&
  ((first_sensor_hard < first_vmail_medium && first_vmail_medium < first_sensor_easy)) ||
  fail "Table 1's seeds 1-2 did not start in the order SENSOR from Hard, V-MAIL from Medium, SENSOR from Easy"
# Then V-MAIL from Easy, between SENSOR from Easy and SENSOR from Medium.
last_sensor_easy=$(last 'runs/main/cheetah/sensor/d3a80e-30/seed[12]')
first_vmail_easy=$(first 'runs/main/cheetah/vmail/d3a80e-30/seed[12]')
last_vmail_easy=$(last 'runs/main/cheetah/vmail/d3a80e-30/seed[12]')
first_sensor_medium=$(first 'runs/main/cheetah/sensor/d4a80e-30/seed[12]')
[[ -n $last_sensor_easy && -n $first_vmail_easy && -n $last_vmail_easy && -n $first_sensor_medium ]] &&
  ((last_sensor_easy < first_vmail_easy && last_vmail_easy < first_sensor_medium)) ||
  fail "Table 1's seeds 1-2 did not start SENSOR from Easy, then V-MAIL from Easy, then SENSOR from Medium"
# Checkpoints every 10,000 env steps in the block holding dadac-as and tpil (the main figure's:
# their checkpoints hold their replay buffer), every 2,000 elsewhere.
bad=$(awk '{m = $1; sub("^runs/main/[a-z]*/", "", m); sub("/.*", "", m); want = m ~ /^(vmail-as|dadac-as|tpil|disentangail|bc)$/ && $1 ~ /d5a60e-20/ ? 10000 : 2000; if ($2 != want) print $1, $2, "not", want}' cadences)
[[ -z $bad ]] || fail "a cell checkpoints at the wrong cadence: $(head -1 <<<"$bad")"
bad=$(awk '$2 != 1' threads)
[[ -z $bad ]] || fail "a cell ran at other than one thread by default: $(head -1 <<<"$bad")"
# --threads reaches the cells: one cell undone, the campaign again at one lane of two threads.
rm runs/main/walker/bc/d5a60e-20/seed2/done
SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --lanes 1 --threads 2 >log2 2>&1 || { cat log2 >&2; fail "the campaign at --threads 2 exited non-zero"; }
[[ $(tail -1 threads) == "runs/main/walker/bc/d5a60e-20/seed2 2" ]] || fail "--threads 2 did not reach the rerun cell: $(tail -1 threads)"
# --until: a cell starts only if it can end in time at the pace of its env and method's finished
# cells. Walker tpil's here: 0.1 s an env step, 500 minutes a cell, so seed 1 is skipped and seed 2,
# resumed from a checkpoint at 290k (17 minutes), starts; walker dadac-as has no finished cell, so
# cheetah's pace (500 minutes) skips it; bc has none on either env, so it runs.
finished='{\n  "env_steps": 300000,\n  "state": "finished",\n  "wall_s": 30000.0\n}\n'
printf "$finished" >runs/main/walker/tpil/d5a60e-20/seed0/status.json
printf "$finished" >runs/main/cheetah/dadac-as/d5a60e-20/seed0/status.json
printf '{\n  "env_steps": 295000,\n  "last_checkpoint": {\n    "env_steps": 290000\n  },\n  "state": "running",\n  "wall_s": 29500.0\n}\n' \
  >runs/main/walker/tpil/d5a60e-20/seed2/status.json
rm runs/main/walker/{tpil/d5a60e-20/seed1,tpil/d5a60e-20/seed2,dadac-as/d5a60e-20/seed1,bc/d5a60e-20/seed1}/done
SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --until "60 min" >log3 2>&1 || { cat log3 >&2; fail "the campaign with --until exited non-zero"; }
started() { grep -c "^start runs/main/walker/$1 " events || true; }
[[ $(started tpil/d5a60e-20/seed1) == 1 && $(started dadac-as/d5a60e-20/seed1) == 1 ]] || fail "--until started a cell that cannot end in time"
grep -q 'walker/tpil/d5a60e-20/seed1 skipped: about 500 min' log3 || fail "--until did not say why it skipped walker tpil seed 1: $(grep skipped log3 | head -1)"
[[ $(started tpil/d5a60e-20/seed2) == 2 && $(started bc/d5a60e-20/seed1) == 2 ]] || fail "--until skipped a cell that can end in time, or one with no pace to go by"
# --fill: once nothing left fits, a lane starts the cells --until skipped, in order, after the
# ones that fit (bc seed 1, undone again; one lane, so the order is the lane's own).
rm runs/main/walker/bc/d5a60e-20/seed1/done
n=$(wc -l <events)
SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --lanes 1 --until "60 min" --fill >log4 2>&1 || { cat log4 >&2; fail "the campaign with --fill exited non-zero"; }
order=$(tail -n +$((n + 1)) events | awk '/^start/ { sub("runs/main/walker/", "", $2); printf "%s ", $2 }')
[[ $order == "bc/d5a60e-20/seed1 dadac-as/d5a60e-20/seed1 tpil/d5a60e-20/seed1 " ]] ||
  fail "--fill started '$order', not bc seed 1 (it fits), then dadac-as and tpil seed 1 (skipped by --until)"
grep -q 'walker/tpil/d5a60e-20/seed1 started by --fill' log4 || fail "--fill did not say which cell it started past --until"
# A fill cell another lane claims after the plan: the lane says it did not start it, and goes on.
rm runs/main/walker/{tpil,dadac-as}/d5a60e-20/seed1/done
FAKE_CLAIMED_LATE=runs/main/walker/dadac-as/d5a60e-20/seed1 SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --lanes 1 --until "60 min" --fill >log5 2>&1 || { cat log5 >&2; fail "the campaign with a late claim exited non-zero"; }
grep -q 'walker/dadac-as/d5a60e-20/seed1 held by another lane: --fill did not start it' log5 || fail "--fill did not say that another lane held dadac-as seed 1"
[[ -f runs/main/walker/tpil/d5a60e-20/seed1/done ]] || fail "--fill stopped at the cell another lane held"
# At --threads 2 the pace is taken 1.25x faster: tpil's 500 minutes become 400.
rm runs/main/walker/tpil/d5a60e-20/seed1/done
SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --lanes 1 --threads 2 --until "60 min" >log6 2>&1 || { cat log6 >&2; fail "the campaign at --threads 2 with --until exited non-zero"; }
grep -q 'walker/tpil/d5a60e-20/seed1 skipped: about 400 min' log6 || fail "--until at --threads 2 did not take the pace 1.25x faster: $(grep 'tpil/d5a60e-20/seed1 skipped' log6 | head -1)"
# Two campaigns started at once: their robustness evaluations take turns (the report's lock).
: >robustness-events
SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --lanes 1 >log7a 2>&1 & first_campaign=$!
SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --lanes 1 >log7b 2>&1 || { cat log7b >&2; fail "the second of two campaigns at once exited non-zero"; }
wait $first_campaign || { cat log7a >&2; fail "the first of two campaigns at once exited non-zero"; }
overlap=$(first_overlap robustness-events)
[[ $(grep -c '^start' robustness-events) == 4 && -z $overlap ]] ||
  fail "two campaigns' robustness evaluations overlapped (line ${overlap:-none} of $(grep -c '^start' robustness-events) starts)"
# Two campaigns started at once on a machine without the runs: the shipped runs are restored
# once, one copy at a time (under the builds' lock). A stand-in `cp` makes each copy of a shipped
# run take 0.3 s and logs it; two mi runs, outside the matrix's cells.
mkdir -p shim
printf '#!/usr/bin/env bash\nif [[ $1 == -r && $2 == results/runs/* ]]; then echo "start $$" >>%q; sleep 0.3; /bin/cp "$@"; rc=$?; echo "end $$" >>%q; exit $rc; fi\nexec /bin/cp "$@"\n' \
  "$t/restore-events" "$t/restore-events" >shim/cp
chmod +x shim/cp
for v in d3a90e-45 d5a60e-20; do
  mkdir -p results/runs/mi/cheetah/disentangail/$v/seed0
  printf "$finished" >results/runs/mi/cheetah/disentangail/$v/seed0/status.json
done
PATH=$t/shim:$PATH SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --lanes 1 >log8a 2>&1 & first_campaign=$!
PATH=$t/shim:$PATH SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --lanes 1 >log8b 2>&1 || { cat log8b >&2; fail "the second of two restoring campaigns exited non-zero"; }
wait $first_campaign || { cat log8a >&2; fail "the first of two restoring campaigns exited non-zero"; }
overlap=$(first_overlap restore-events)
[[ $(grep -c '^start' restore-events) == 2 && -z $overlap ]] ||
  fail "two campaigns restored at once or twice (line ${overlap:-none} of $(grep -c '^start' restore-events) copies)"
for v in d3a90e-45 d5a60e-20; do
  [[ -f runs/mi/cheetah/disentangail/$v/seed0/status.json && ! -e runs/mi/cheetah/disentangail/$v/seed0.tmp ]] ||
    fail "the mi run from $v was not restored whole"
done
# In a block, a cell with a checkpoint resumes before the block's fresh cells (cheetah's tpil seed
# 1 before its dadac-as seed 1, though the block lists dadac-as first).
rm runs/main/cheetah/{dadac-as,tpil}/d5a60e-20/seed1/done
printf '{\n  "env_steps": 150000,\n  "last_checkpoint": {\n    "env_steps": 150000\n  },\n  "state": "running"\n}\n' \
  >runs/main/cheetah/tpil/d5a60e-20/seed1/status.json
n=$(wc -l <events)
SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --lanes 1 >log9 2>&1 || { cat log9 >&2; fail "the campaign with a checkpointed cell exited non-zero"; }
order=$(tail -n +$((n + 1)) events | awk '/^start/ { sub("runs/main/cheetah/", "", $2); printf "%s ", $2 }')
[[ $order == "tpil/d5a60e-20/seed1 dadac-as/d5a60e-20/seed1 " ]] ||
  fail "the lane started '$order', not the checkpointed tpil seed 1 before the fresh dadac-as seed 1"
set +e
out=$(SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --until "not a time" 2>err); rc=$?
out2=$(SENSORBENCH_BIN_DIR=$t/bin scripts/campaign.sh fake --fill 2>err2); rc2=$?
set -e
[[ $rc == 2 && -z $out && $(wc -l <err) == 1 ]] || fail "--until 'not a time' gave exit $rc, stderr '$(cat err)'"
[[ $rc2 == 2 && -z $out2 && $(wc -l <err2) == 1 ]] || fail "--fill without --until gave exit $rc2, stderr '$(cat err2)'"
[[ ! -e build-lock-held ]] || fail "the build lock was still held while a cell ran: $(head -1 build-lock-held)"
[[ ! -e pin-reports ]] || fail "the pinned binary wrote the report: $(head -1 pin-reports)"
grep -q 'no build/sensorbench: report skipped' log || fail "the campaign did not say that it skipped the report"
echo "campaign_lanes_test: all checks hold ($expected cells)"
