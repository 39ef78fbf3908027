#!/usr/bin/env bash
# End-to-end test of `sensorbench slurm` against a real Slurm (no mock): installs Debian's
# slurm-wlm and munge when missing, starts a one-node cluster on localhost (munged, slurmctld,
# slurmd; keys, config, state and logs in a temp dir), checks that bad input is refused before
# anything is submitted, submits the smoke matrix as a job array plus its dependent report job,
# requeues one running task mid-training (it must resume from its checkpoint), waits, and checks
# that every cell finished and that the report's CSVs are byte-identical to a local
# `matrix --preset smoke` + `report`. The daemons are stopped on every exit path.
# Safe to rerun: each run has its own temp dir and free ports, and stops what a killed run left.
#
# Environment: SB_SLURM_TIMEOUT (seconds to wait for the array, default 1800), SB_SLURM_KEEP=1
# (keep the temp dir), SB_SLURM_SELECT (extra matrix options, e.g. "--envs cheetah", to narrow
# the matrix while developing; CI runs the whole smoke matrix), SB_SLURM_BIN (the sensorbench to
# test, default build/sensorbench).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
t0=$(date +%s)
bin="${SB_SLURM_BIN:-$root/build/sensorbench}"
timeout_s="${SB_SLURM_TIMEOUT:-1800}"
read -r -a select <<<"${SB_SLURM_SELECT:-}"
registry=/tmp/sb-test-slurm.pids  # "pid tmpdir" of the daemons of runs in progress

say() { echo "[test-slurm $(date +%T)] $*"; }
fail() {
  say "FAIL: $*"
  exit 1
}

# --- packages ------------------------------------------------------------------------------
missing=()
for cmd in munged mungekey slurmctld slurmd sbatch squeue sinfo scontrol scancel; do
  command -v "$cmd" >/dev/null 2>&1 || missing+=("$cmd")
done
if [ ${#missing[@]} -gt 0 ]; then
  [ "$(id -u)" -eq 0 ] || fail "missing ${missing[*]}; installing slurm-wlm and munge needs root"
  say "installing slurm-wlm and munge (missing: ${missing[*]})"
  # The packages' postinst would start the system daemons; this test runs its own instead.
  guard=""
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d && chmod 755 /usr/sbin/policy-rc.d && guard=/usr/sbin/policy-rc.d
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q --no-install-recommends slurm-wlm munge >/tmp/sb-test-slurm-apt.log 2>&1 ||
    { apt-get update -q >>/tmp/sb-test-slurm-apt.log 2>&1 && apt-get install -y -q --no-install-recommends slurm-wlm munge >>/tmp/sb-test-slurm-apt.log 2>&1; } ||
    { [ -z "$guard" ] || rm -f "$guard"; tail -20 /tmp/sb-test-slurm-apt.log; fail "apt-get install slurm-wlm munge failed"; }
  [ -z "$guard" ] || rm -f "$guard"
fi
say "$(slurmctld -V), $(munged -V 2>&1 | head -1)"
[ -x "$bin" ] || scripts/setup.sh
"$bin" slurm --help >/dev/null || fail "$bin has no slurm command"

# --- leftovers of a killed run ---------------------------------------------------------------
# Only processes this script started: the pid must still run a command line naming that run's dir.
if [ -f "$registry" ]; then
  while read -r pid dir; do
    if [ -n "$dir" ] && [ -r "/proc/$pid/cmdline" ] && tr '\0' ' ' <"/proc/$pid/cmdline" | grep -qF "$dir"; then
      say "stopping pid $pid left by an earlier run ($dir)"
      kill "$pid" 2>/dev/null || true
    fi
  done <"$registry"
  rm -f "$registry"
fi

# --- cluster ---------------------------------------------------------------------------------
tmp=$(mktemp -d /tmp/sb-slurm.XXXXXX)
chmod 755 "$tmp"  # munged wants its socket's folders executable by all
mkdir -p "$tmp"/{etc,state,spool,log,run} "$tmp"/munge/{key,run,lib,log}
chmod 755 "$tmp/munge" "$tmp/munge/run"
chmod 700 "$tmp/munge/key" "$tmp/munge/lib" "$tmp/munge/log"
export SLURM_CONF="$tmp/etc/slurm.conf"
daemons=()

cleanup() {
  local rc=$?
  set +e
  trap - EXIT INT TERM
  if [ ${#daemons[@]} -gt 0 ]; then
    # Cancel this cluster's jobs first, so that no task outlives its slurmd.
    if squeue -h >/dev/null 2>&1; then
      scancel --user=root 2>/dev/null
      for _ in $(seq 30); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 1; done
    fi
    for ((i = ${#daemons[@]} - 1; i >= 0; i--)); do kill "${daemons[i]}" 2>/dev/null; done
    for pid in "${daemons[@]}"; do
      for _ in $(seq 20); do kill -0 "$pid" 2>/dev/null || break; sleep 0.5; done
      kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null
    done
    say "daemons stopped"
  fi
  if [ -f "$registry" ]; then
    grep -vF "$tmp" "$registry" >"$registry.new"
    mv "$registry.new" "$registry"
    [ -s "$registry" ] || rm -f "$registry"
  fi
  if [ "$rc" -eq 0 ] && [ "${SB_SLURM_KEEP:-0}" != 1 ]; then
    rm -rf "$tmp"
  else
    say "kept $tmp (daemon logs in $tmp/log, task logs in $tmp/slurm-runs/smoke.slurm/logs)"
  fi
  say "wall time $(($(date +%s) - t0)) s"
  [ "$rc" -eq 0 ] && say "PASS" || say "FAILED (exit $rc)"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

start_daemon() {  # name, command...: runs in the background, records its pid
  local name=$1
  shift
  "$@" >"$tmp/log/$name.stdout" 2>&1 &
  daemons+=($!)
  echo "$! $tmp" >>"$registry"
}

port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
free_port() {
  local p=$(( $1 + RANDOM % 2000 ))
  while ! port_free "$p" || ! port_free "$((p + 1))"; do p=$((p + 2)); done
  echo "$p"
}
ctld_port=$(free_port 20000)
slurmd_port=$((ctld_port + 1))

mungekey --create --keyfile="$tmp/munge/key/munge.key"
start_daemon munged munged --foreground --key-file="$tmp/munge/key/munge.key" --socket="$tmp/munge/run/munge.socket" \
  --pid-file="$tmp/munge/run/munged.pid" --log-file="$tmp/munge/log/munged.log" --seed-file="$tmp/munge/lib/munged.seed"
for _ in $(seq 50); do [ -S "$tmp/munge/run/munge.socket" ] && break; sleep 0.1; done
munge -S "$tmp/munge/run/munge.socket" -n | unmunge -S "$tmp/munge/run/munge.socket" >/dev/null || fail "munged does not answer"

cpus=$(nproc)
mem_mb=$(awk '/^MemTotal:/ { print int($2 / 1024) }' /proc/meminfo)
cat >"$SLURM_CONF" <<EOF
# One-node test cluster of scripts/test-slurm.sh (generated).
ClusterName=sbtest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# cred_expire: a requeued job waits this long before it may start again (default 120 s).
AuthInfo=socket=$tmp/munge/run/munge.socket,cred_expire=10
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/run/slurmctld.pid
SlurmdPidFile=$tmp/run/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
# Keep finished jobs visible to scontrol (there is no accounting database to ask).
MinJobAge=3600
InactiveLimit=0
KillWait=10
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=sbtest Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
printf 'CgroupPlugin=autodetect\nIgnoreSystemd=yes\n' >"$tmp/etc/cgroup.conf"
start_daemon slurmctld slurmctld -D -c -f "$SLURM_CONF"
start_daemon slurmd slurmd -D -N localhost -f "$SLURM_CONF"
for i in $(seq 60); do
  [ "$(sinfo -h -n localhost -o %T 2>/dev/null)" = idle ] && break
  [ "$i" -eq 60 ] && { tail -5 "$tmp/log/slurmctld.log" "$tmp/log/slurmd.log"; fail "the node did not come up idle in 60 s"; }
  sleep 1
done
say "cluster up: node localhost, $cpus CPUs, $mem_mb MB, partition sbtest, ports $ctld_port/$slurmd_port, in $tmp"

# A plain array proves the cluster before the matrix is involved.
timeout 120 sbatch --wait --quiet --array=0-1 --output="$tmp/log/hello_%A_%a.out" --wrap 'echo "hello from task $SLURM_ARRAY_TASK_ID"' ||
  fail "a trivial array job did not complete"
[ "$(cat "$tmp"/log/hello_*_*.out | sort | tr '\n' ' ')" = "hello from task 0 hello from task 1 " ] || fail "trivial array output: $(cat "$tmp"/log/hello_*)"
say "trivial array job ran both tasks"

# --- bad input is refused before submitting --------------------------------------------------
expect_refusal() {  # pattern, args...: exit 2, one line on stderr matching pattern, nothing queued
  local pattern=$1 out rc=0
  shift
  out=$("$bin" slurm --preset smoke --runs "$tmp/bad-runs" "$@" 2>&1 >/dev/null) || rc=$?
  [ "$rc" -eq 2 ] || fail "slurm $* exited $rc, expected 2 ($out)"
  [ "$(printf '%s\n' "$out" | wc -l)" -eq 1 ] || fail "slurm $*: expected one line, got: $out"
  printf '%s\n' "$out" | grep -q -- "$pattern" || fail "slurm $*: '$out' does not say '$pattern'"
  [ -z "$(squeue -h)" ] || fail "slurm $* queued a job"
  say "refused as expected: $out"
}
expect_refusal "unknown partition 'nosuch' (sinfo lists: sbtest)" --partition nosuch --submit
expect_refusal "bad --time '25:61'" --time 25:61 --submit
expect_refusal "bad --mem '2GB'" --mem 2GB --submit
# Well-formed, but this cluster has no GPUs: sbatch itself rejects it and its message is shown.
expect_refusal "sbatch rejected the array job: .*gres" --gres gpu:1 --submit

# --- the smoke matrix as a job array ---------------------------------------------------------
export SENSORBENCH_DATA="${SENSORBENCH_DATA:-$tmp/data}"  # built by the first cells, shared with the local run
runs="$tmp/slurm-runs"
submitted=$("$bin" slurm --preset smoke "${select[@]}" --runs "$runs" --report-out "$tmp/slurm-results" --partition sbtest \
  --time 30:00 --cpus 1 --mem 2G --max-parallel "$cpus" --submit) || fail "slurm --submit failed: $submitted"
echo "$submitted"
array_id=$(sed -n 's/^submitted array job \([0-9]*\).*/\1/p' <<<"$submitted")
report_id=$(sed -n 's/^submitted report job \([0-9]*\).*/\1/p' <<<"$submitted")
[ -n "$array_id" ] && [ -n "$report_id" ] || fail "no job ids in: $submitted"
script="$runs/smoke.slurm/matrix.sbatch"
eval "$(awk '/^CELLS=\(/ { on = 1 } on { print } on && /\)$/ { exit }' "$script")"  # the script's CELLS: array task -> cell
plan=$("$bin" matrix --preset smoke "${select[@]}" --runs "$runs" --plan)
ncells=$(($(wc -l <<<"$plan") - 1))
[ "${#CELLS[@]}" -eq "$ncells" ] || fail "the array has ${#CELLS[@]} tasks for $ncells unfinished cells"
cell_dir() { awk -F'\t' -v k="$1" '$1 == k { print $7 }' <<<"$plan"; }

# Requeue the first task seen running with a checkpoint on disk: Slurm kills it and starts it
# again, and the cell must continue from that checkpoint (its config.json records where).
requeued_task="" requeued_dir=""
deadline=$(($(date +%s) + timeout_s))
last_report=0
squeue_errors=0
while :; do
  [ "$(date +%s)" -lt "$deadline" ] || fail "the jobs did not finish in $timeout_s s: $(squeue -h)"
  if ! queued=$(squeue -h -j "$array_id,$report_id" 2>&1); then
    squeue_errors=$((squeue_errors + 1))
    [ "$squeue_errors" -lt 30 ] || fail "squeue keeps failing: $queued"
    sleep 1
    continue
  fi
  [ -n "$queued" ] || break
  if [ -z "$requeued_task" ]; then
    for task in $(squeue -h -j "$array_id" -t RUNNING -o %K 2>/dev/null); do
      dir=$(cell_dir "${CELLS[$task]}")
      # A checkpoint at the budget is the cell's last act before it finishes: too late to requeue.
      ckpt_step=$(ls -d "$dir"/checkpoints/step* 2>/dev/null | sed 's/.*step//' | sort -n | tail -1 || true)
      budget=$(grep -o '"total_env_steps": *[0-9]*' "$dir/status.json" 2>/dev/null | grep -o '[0-9]*$' || true)
      if [ -n "$ckpt_step" ] && [ -n "$budget" ] && [ "$ckpt_step" -lt "$budget" ] && ! grep -q finished "$dir/status.json" 2>/dev/null; then
        scontrol requeue "${array_id}_${task}" && requeued_task=$task requeued_dir=$dir &&
          say "requeued array task $task (cell ${CELLS[$task]}, $dir) after step$ckpt_step of $budget"
        break
      fi
    done
  fi
  if [ $(($(date +%s) - last_report)) -ge 30 ]; then
    last_report=$(date +%s)
    say "queue: $(squeue -h -j "$array_id" -t PENDING -r | wc -l) pending, $(squeue -h -j "$array_id" -t RUNNING | wc -l) running," \
      "$("$bin" matrix --preset smoke "${select[@]}" --runs "$runs" --plan | awk -F'\t' '$6 == "done"' | wc -l)/$ncells cells done"
  fi
  sleep 0.5
done
say "array job $array_id and report job $report_id have left the queue"

# --- checks ----------------------------------------------------------------------------------
states=$(scontrol -o show job "$array_id" | grep -o 'JobState=[A-Z_]* .*ExitCode=[0-9:]*' | sed 's/ .*ExitCode=/ /' | sort | uniq -c)
completed=$(scontrol -o show job "$array_id" | grep -c 'JobState=COMPLETED .*ExitCode=0:0' || true)
[ "$completed" -eq "$ncells" ] || fail "$completed of $ncells array tasks completed with exit 0; states: $states"
scontrol -o show job "$report_id" | grep -q 'JobState=COMPLETED .*ExitCode=0:0' ||
  fail "report job: $(scontrol -o show job "$report_id" | grep -o 'JobState=[A-Z_]*'); log: $(cat "$runs"/smoke.slurm/logs/report_*.out)"
say "all $ncells array tasks and the report job COMPLETED with exit 0"
final_plan=$("$bin" matrix --preset smoke "${select[@]}" --runs "$runs" --plan)
not_done=$(awk -F'\t' 'NR > 1 && $6 != "done"' <<<"$final_plan")
[ -z "$not_done" ] || fail "cells not done after the array: $not_done"
say "matrix --plan: all $ncells cells done"
if [ -n "$requeued_task" ]; then
  log="$runs/smoke.slurm/logs/${array_id}_${requeued_task}.out"
  grep -q 'restart 1' "$log" || fail "requeued task $requeued_task did not run again: $(cat "$log")"
  resumed=$(grep -o '"resumed_from_env_step": *[0-9]*' "$requeued_dir/config.json" | grep -o '[0-9]*$' || true)
  # The cell may finish between the check above and Slurm's kill; its first run then exits 0 and
  # logs it, and the restart finds the cell done. Only a run that was killed must resume.
  first_run=$(sed '/restart 1)/q' "$log")
  if [ -z "$resumed" ] && grep -qE "\] cell ${CELLS[$requeued_task]} exited with 0$" <<<"$first_run"; then
    say "WARNING: the requeued cell finished before Slurm killed it; the resume was not exercised"
  else
    [ -n "$resumed" ] && [ "$resumed" -gt 0 ] || fail "requeued cell $requeued_dir did not resume from its checkpoint: $(cat "$log")"
    say "requeued task $requeued_task ran again (restart 1) and its cell resumed from env step $resumed"
  fi
else
  say "WARNING: no task was seen running with a checkpoint; the requeue was not exercised"
fi

# Resubmitting a finished matrix submits nothing.
again=$("$bin" slurm --preset smoke "${select[@]}" --runs "$runs" --partition sbtest --submit) || fail "resubmission failed: $again"
grep -q "$ncells done, 0 running elsewhere, 0 to run" <<<"$again" && grep -q "nothing to submit" <<<"$again" || fail "resubmission: $again"
[ -z "$(squeue -h)" ] || fail "resubmitting a finished matrix queued jobs"
say "resubmission skipped all $ncells finished cells"

# --- the same matrix locally, then the CSVs side by side -------------------------------------
local_start=$(date +%s)
export OMP_NUM_THREADS=1  # as in the array tasks (the scripts export OMP_NUM_THREADS=--threads)
"$bin" matrix --preset smoke "${select[@]}" --runs "$tmp/local-runs" --jobs "$cpus" --threads 1 >"$tmp/log/local-matrix.out" 2>&1 ||
  { tail -20 "$tmp/log/local-matrix.out"; fail "the local smoke matrix failed"; }
"$bin" report --name smoke --runs "$tmp/local-runs" --out "$tmp/local-results" >"$tmp/log/local-report.out" 2>&1 ||
  { tail -20 "$tmp/log/local-report.out"; fail "the local report failed"; }
say "local matrix + report took $(($(date +%s) - local_start)) s"
slurm_csvs=$(cd "$tmp/slurm-results" && find . -name '*.csv' | sort)
local_csvs=$(cd "$tmp/local-results" && find . -name '*.csv' | sort)
[ -n "$slurm_csvs" ] || fail "the report job wrote no CSVs into $tmp/slurm-results"
[ "$slurm_csvs" = "$local_csvs" ] || fail "different CSV files: slurm [$slurm_csvs] local [$local_csvs]"
differing=()
for f in $slurm_csvs; do
  cmp -s "$tmp/slurm-results/$f" "$tmp/local-results/$f" || differing+=("${f#./}")
done
if [ ${#differing[@]} -gt 0 ]; then
  for f in "${differing[@]}"; do
    echo "--- $f: slurm (<) vs local (>)"
    diff "$tmp/slurm-results/$f" "$tmp/local-results/$f" | head -10
  done
  # Which cells trained differently (eval.csv without its wall-clock column)?
  cells_differing=$(cd "$tmp/slurm-runs/smoke" && find . -name eval.csv | sort | while read -r e; do
    cmp -s <(cut -d, -f1,3- "$e") <(cut -d, -f1,3- "$tmp/local-runs/smoke/$e") || printf '%s ' "$(dirname "${e#./}")"
  done)
  fail "${differing[*]} differ between the Slurm and the local run; cells whose eval.csv differ: ${cells_differing:-none}"
fi
say "$(wc -w <<<"$slurm_csvs") CSVs byte-identical to the local run's: $(tr '\n' ' ' <<<"${slurm_csvs//.\//}")"
