#!/usr/bin/env bash
# The background work in flight, started with one command at the start of a session (a session's
# processes die with it): every piece is resumable and skips what has finished, so it goes on from
# the newest checkpoints. One thread per run, the calibration lanes niced 10 below the camera
# studies (issue 15 comes first: its walker and V-MAIL-AS studies are what it waits on; session
# 14). Logs in /tmp/lanes/. Never start it twice at once: two processes on one run directory
# would corrupt it (the camera study's matrix cells are locked; the lanes' runs are not).
#   scripts/session-lanes.sh            start everything below in the background
#   scripts/session-lanes.sh --list     print what it would start
# In flight (after session 14):
#   issue 15's next candidate: the 100k cheetah camera study of combo2-camhead1-D4 (D's
#                    learning rate 5x; started in session 14)
#   issue 16 item 5: calibration lanes a (disentangail-pixels), b (finished) and c (walker dreamer 300k)
# Finished and off the list (rerunning them re-evaluates only): round 10's 30k screens
# (scripts/issue15-screen.sh 10 camhead3|camhead3-seed1); the 100k studies of combo2-camhead1 on
# walker and of V-MAIL-AS on cheetah (scripts/issue15-study.sh 5395550 combo2-camhead1 walker
# 100000, ... cheetah 100000 vmail-as).
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=(
  "study-d4|NICE=15 scripts/issue15-study.sh 5395550 combo2-camhead1-D4 cheetah 100000"
  "cal-a|nice -n 10 scripts/issue16-runs.sh 40990f6 calibration-a"
  "cal-b|nice -n 10 scripts/issue16-runs.sh 40990f6 calibration-b"
  "cal-c|nice -n 10 scripts/issue16-runs.sh 40990f6 calibration-c"
)
mkdir -p /tmp/lanes
for j in "${jobs[@]}"; do
  name=${j%%|*} cmd=${j#*|}
  if [[ ${1:-} == --list ]]; then echo "$name: $cmd"; continue; fi
  nohup bash -c "$cmd" >"/tmp/lanes/$name.log" 2>&1 &
  echo "session-lanes: started $name (pid $!, log /tmp/lanes/$name.log)"
done
