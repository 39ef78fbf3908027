#!/usr/bin/env bash
# The background work in flight, started with one command at the start of a session (a session's
# processes die with it): every piece is resumable and skips what has finished, so it goes on from
# the newest checkpoints. One thread per run, every run at nice 15 (the scripts' own nice -n 5
# under this file's nice -n 10). Logs in /tmp/lanes/. Never start it twice at once: two
# processes on one run directory would corrupt it (matrix cells are locked; the lanes' runs are
# not).
#   scripts/session-lanes.sh [--until TIME [--fill]]
#                                             start everything below in the background; with
#                                             --until, the campaign starts only the cells that
#                                             can end before TIME (the session's end less ~10
#                                             minutes for the last report and commit); --fill
#                                             then lets a lane that has nothing left that fits
#                                             start the next cell anyway (it goes on next
#                                             session if the machine keeps runs/)
#   scripts/session-lanes.sh --list           print what it would start
# In flight (after session 38):
#   issue 18: the campaign (scripts/campaign.sh ae41b3d --lanes 2; cells niced 15 from here, 5
#                    when campaign.sh is started directly). On a fresh machine (no runs/,
#                    build/ or /work/bin/, as in sessions 17, 22, 25, 27, 30, 32 and 33) the
#                    campaign restores its finished cells (and robustness evaluations) from
#                    results/, rebuilds its pin in /work/pin/ae41b3d (8-13 minutes on 2 cores)
#                    and builds this tree for the reports. ae41b3d's training code is 45375a6's
#                    but for agent.disc_input (off by default). What is finished and what is
#                    left: results/main/progress.md and README's "The campaign". Left for "done
#                    when": walker's dadac-as at seed 0 (checkpointed at 240k-280k at session
#                    38's end; about an hour left), then walker's seeds 1-2 (vmail from Expert
#                    at seed 1 in flight). Where a machine keeps runs/,
#                    `scripts/campaign.sh ae41b3d --lanes 2` (no --until) resumes both;
#                    `... --lanes 1` beside `... --lanes 1 --until TIME --fill` (session 35)
#                    splits the lanes between a long cell and the cells that fit. On a fresh
#                    one `... --lanes 1 --threads 2 --until TIME --fill` estimates a cell at
#                    1.25x its one-thread pace (the lower of session 30's 1.4x on tpil and
#                    session 38's 1.22-1.26x on dadac-as): walker's dadac-as at about 2.4
#                    hours by cheetah's pace.
#                    Holding a cell's claim (flock -n runs/main/ENV/METHOD/VIEW/seedK.claim
#                    sleep 30000 &, before starting the campaign) steers the lanes past it.
# Finished and off the list (rerunning them re-evaluates only): issue 16's calibration lanes a,
# b and c (scripts/issue16-runs.sh 40990f6 calibration-a|b|c); round 10's 30k screens
# (scripts/issue15-screen.sh 10 camhead3|camhead3-seed1); the 100k studies of combo2-camhead1 on
# walker and of V-MAIL-AS on cheetah (scripts/issue15-study.sh 5395550 combo2-camhead1 walker
# 100000, ... cheetah 100000 vmail-as); the 100k cheetah study of
# combo2-camhead1-D4 (scripts/issue15-study.sh 5395550 combo2-camhead1-D4 cheetah 100000).
set -euo pipefail
cd "$(dirname "$0")/.."
until=()
if [[ ${1:-} == --until ]]; then
  [[ $# -ge 2 ]] && date -d "$2" >/dev/null 2>&1 || { echo "session-lanes: --until takes a time that date -d reads, not '${2:-}'" >&2; exit 2; }
  until=(--until "$(printf %q "$2")")
  shift 2
  [[ ${1:-} == --fill ]] && { until+=(--fill); shift; }
fi
[[ ${1:-} == --fill ]] && { echo "session-lanes: --fill goes after --until TIME" >&2; exit 2; }
jobs=(
  "campaign|nice -n 10 scripts/campaign.sh ae41b3d --lanes 2 ${until[*]}"
)
mkdir -p /tmp/lanes
for j in "${jobs[@]}"; do
  name=${j%%|*} cmd=${j#*|}
  if [[ ${1:-} == --list ]]; then echo "$name: $cmd"; continue; fi
  nohup bash -c "$cmd" >"/tmp/lanes/$name.log" 2>&1 &
  echo "session-lanes: started $name (pid $!, log /tmp/lanes/$name.log)"
done
