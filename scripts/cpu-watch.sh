#!/usr/bin/env bash
# Usage: scripts/cpu-watch.sh PID OUT  (OUT holds "unix-time cpu-seconds", rewritten every 20 s)
# Records a process's CPU seconds (utime + stime) every 20 s until it exits.
pid=$1 out=$2
tck=$(getconf CLK_TCK)
while [[ -r /proc/$pid/stat ]]; do
  read -r -a f < /proc/$pid/stat
  echo "$(date +%s) $(( (f[13] + f[14]) / tck ))" > "$out.tmp" && mv "$out.tmp" "$out"
  sleep 20
done
