#!/usr/bin/env bash
# The background work in flight, started with one command at the start of a session (a session's
# processes die with it): every piece is resumable and skips what has finished, so it goes on from
# the newest checkpoints. One thread per run, every run at nice 15 (the scripts' own nice -n 5
# under this file's nice -n 10). Logs in /tmp/lanes/. Never start it twice at once: two
# processes on one run directory would corrupt it (matrix cells are locked; the lanes' runs are
# not).
#   scripts/session-lanes.sh [--until TIME]   start everything below in the background; with
#                                             --until, the campaign starts only the cells that
#                                             can end before TIME (the session's end less ~10
#                                             minutes for the last report and commit)
#   scripts/session-lanes.sh --list           print what it would start
# In flight (after session 32):
#   issue 18: the campaign (scripts/campaign.sh ae41b3d --lanes 2; cells niced 15 from here, 5
#                    when campaign.sh is started directly). On a fresh machine (no runs/,
#                    build/ or /work/bin/, as in sessions 17, 22, 25, 27, 30 and 32) the campaign
#                    restores its finished cells (and robustness evaluations) from results/,
#                    rebuilds its pin in /work/pin/ae41b3d (about 8 minutes on 2 cores) and builds
#                    this tree for the reports. ae41b3d's training code is 45375a6's but for
#                    agent.disc_input (off by default). Finished: cheetah's Table 1 at three
#                    seeds, sensor and vmail-as from d1a120e-30 with their robustness
#                    evaluations, the tune study and both its seed-1 checks (results/tune);
#                    cheetah's main-figure block from Hard at seeds 0-2 but tpil at seeds 1-2;
#                    walker's block a at seed 0 but for the cells named below. Left: walker's
#                    block a at seed 0 (sensor from Medium, sensor from Expert for the
#                    consistency row; sensor and vmail from Easy unless session 32 finished them,
#                    results/main/progress.md says), then walker's block b, then walker's seeds
#                    1-2. Cheetah's tpil at seeds 1-2 come first in the lanes' order, but take
#                    about 3.6 core-hours each at one thread, more than a session: holding their
#                    claims (flock -n runs/main/cheetah/tpil/d5a60e-20/seedK.claim sleep 30000 &,
#                    before starting the campaign) lets the lanes run walker's cells instead
#                    (sessions 30-32); on a machine that outlives a session, or with a session
#                    of its own, `scripts/campaign.sh ae41b3d --lanes 1 --threads 2` runs one of
#                    them on both cores (about 2.3 hours by session 30's 10k-step stretch).
#                    Claims held the same way steer the lanes past cells that cannot finish in
#                    the time left (session 32 held walker's sensor from Medium and Expert and
#                    its dadac-as, tpil and disentangail, so that the lanes ran the cells that
#                    fit); since session 32, campaign.sh --until TIME (the session's end less
#                    the shipping) does that from the finished cells' pace.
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
fi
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
