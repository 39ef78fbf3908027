#!/usr/bin/env bash
# scripts/trace-summary.py on a made-up two-episode trace: the near, leave and flip steps it
# must find, an episode that never leaves, and bad input (exit 2, one line, nothing on stdout).
source "$(dirname "${BASH_SOURCE[0]}")/script_test_lib.sh"
{
  echo "episode,t,reward,camera_d,camera_a,camera_e,view_error,proprio_0,proprio_1"
  # episode 0: near from step 2, flips at step 4, leaves at step 5; episode 1: near, never leaves
  for e in 0.4 0.2 0.1 0.1 0.1 0.5; do echo "0,x,1.0,3,90,-45,$e,0,0.1"; done | awk -F, -v OFS=, '{ $2 = NR - 1; if (NR - 1 >= 4) $9 = -2.0; print }'
  for e in 0.3 0.1 0.12; do echo "1,x,0.5,3,90,-45,$e,0,0.1"; done | awk -F, -v OFS=, '{ $2 = NR - 1; print }'
} >"$t/trace.csv"
out=$("$src/scripts/trace-summary.py" "$t/trace.csv")
expected="trace,episode,steps,return,first_near,median_error,first_leave,first_flip,final_error
trace.csv,0,6,6.0000,2,0.1500,5,4,0.5000
trace.csv,1,3,1.5000,1,0.1200,,,0.1200"
[[ $out == "$expected" ]] || fail "unexpected summary:
$out"
set +e
bad=$("$src/scripts/trace-summary.py" "$t/trace.csv" "$t/missing.csv" 2>"$t/err"); rc=$?
set -e
[[ $rc == 2 && -z $bad && $(wc -l <"$t/err") == 1 ]] || fail "a missing file gave exit $rc, stdout '$bad', stderr '$(cat "$t/err")'"
echo "trace_summary_test: all checks hold"
