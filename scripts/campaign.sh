#!/usr/bin/env bash
# The campaign of issue 18: the paper's comparison at 300k env steps, three seeds, as `matrix`
# blocks under runs/main (what `sensorbench report --name main` reads), in this order, each block
# first for seed 0, then for seeds 1-2:
#   a. cheetah: sensor and vmail from Expert, Easy, Medium, Hard (Table 1), the goal's cells
#      first: vmail from Expert and Hard, sensor from Hard, vmail from Medium, sensor from Easy,
#      vmail from Easy, sensor from Medium, then sensor from Expert (`table_blocks`)
#   b. cheetah from Hard (d5a60e-20): vmail-as, dadac-as, tpil, disentangail, bc (main figure)
#   c. walker: a. again;  d. walker: b. again
#   e. robustness: cheetah sensor and vmail-as trained from d1a120e-30, one seed, then
#      `robustness` evaluations from the four hard views
# Block e and the two items below run once cheetah's Table 1 has its first seed (about 10
# core-hours together, so they come early rather than after the 300k cells of every seed; the
# mi sweeps already after V-MAIL from Expert and Hard):
#   item 3: `tune` of eps0 and the ensemble sizes, cheetah sensor from d1a120e-30, 8 trials of
#      50k env steps (the first trial is the defaults, eps0 0.1 and DE-(5,3)), beside block e's
#      cells; results/tune/ gets tune.csv, tune.png and best.txt; then the defaults and the best
#      point once more at seed 1 (defaults-seed1.csv, best-seed1.csv), the objective's
#      seed-to-seed spread (scripts/tune-study.sh)
#   item 6: the `mi` sweeps, d, a and e on both envs (scripts/mi-sweeps.sh), two at a time
# Every block runs in lanes: each lane walks the blocks in this order one cell at a time, so no
# core idles at a block's end (`lane` below).
# Resumable: every cell goes on from its newest checkpoint and finished cells are skipped, so
# any session restarts the campaign with the same command (run it under nohup). One thread per
# cell (--threads), --lanes cells at once, niced so builds and tests keep the machine usable.
# `--lanes 1 --threads 2` runs one cell at a time on both cores, 1.2-1.4x faster than at one
# thread beside another lane (tpil 1.4x in session 30, dadac-as 1.22-1.26x in session 38, each
# over about 10k env steps): a tpil cell (280-315 minutes of wall clock at one thread) then takes
# 3.3-4.3 hours, still longer than a session.
# `--until TIME` (anything `date -d` reads: 23:30, '2 hours') starts a cell only when it can end
# before TIME at the pace of its env and method's finished cells (`fits` below), so that a
# session whose machine ends at TIME runs the cells that fit rather than ones it would lose.
# `--fill` (with --until): once no cell left fits, a lane goes on with the next unfinished cell
# in the order above anyway, rather than idle to the session's end; that cell goes on from its
# checkpoints in the next session if the machine keeps runs/ (and is lost with it otherwise).
#
# The binary is pinned to COMMIT: built once in a worktree (/work/pin/COMMIT; its presets are
# that commit's too) and copied to /work/bin/sensorbench-COMMIT (SENSORBENCH_BIN_DIR moves
# /work/bin), so rebuilding this tree never changes a running cell.
#
#   scripts/campaign.sh COMMIT [--lanes N] [--threads N] [--until TIME [--fill]] [--steps N] [--preset P] [--plan]
#   scripts/campaign.sh --progress      # the progress table (results/main/progress.md)
#   scripts/campaign.sh --report        # ship the finished cells and write results/main now
#
# After each cell a lane runs, and after block e's evaluations, the finished cells' small files go to
# results/runs/main (scripts/ship-runs.sh), their config.json and policy.pt to
# results/main/policies/<env>/<method>/<view>/seed<k>/, and
# `report --name main --runs runs --out results/main` rewrites results/main from the finished
# cells. The report trains nothing, so it runs with this tree's build (build/sensorbench, for
# the newest report code; made at the start when missing), never with the pinned binary: a pin's
# older report would rewrite results/main without the columns later commits added.
# Walker's order puts both blocks' seed 0 first (issue 18's "done when" needs walker at one seed).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

usage() { echo "usage: $0 COMMIT [--lanes N] [--threads N] [--until TIME [--fill]] [--steps N] [--preset P] [--plan] | $0 --progress" >&2; exit 2; }

# The progress table: one row per cell directory under runs/main (and shipped ones), from status.json.
progress() {
  local out=results/main/progress.md tmp
  mkdir -p results/main
  tmp=$(mktemp "$out.XXXX")
  {
    echo "# Campaign progress (written by \`scripts/campaign.sh --progress\`, $(date -u +%Y-%m-%dT%H:%MZ))"
    echo
    echo "| cell | seeds done | env steps (per seed) | core-hours (CPU seconds of the training loop; wall clock where a run has none) |"
    echo "|---|---|---|---|"
    python3 - <<'EOF'
import json, os, glob, collections
cells = collections.OrderedDict()
for base in ("runs/main", "results/runs/main"):
    for status in sorted(glob.glob(base + "/*/*/*/seed*/status.json")):
        d = os.path.dirname(status)
        env, method, view, seed = d.split("/")[-4:]
        try:
            s = json.load(open(status))
        except Exception:
            continue
        key = (env, method, view)
        cur = cells.setdefault(key, {})
        # a live run directory wins over its shipped copy
        if seed in cur and base == "results/runs/main":
            continue
        # CPU seconds where the run records them (status.json cpu_s), else its wall clock
        wall = s.get("cpu_s") or s.get("wall_s")
        if wall is None and os.path.exists(d + "/eval.csv"):
            rows = open(d + "/eval.csv").read().split("\n")[1:]
            rows = [r for r in rows if r]
            wall = float(rows[-1].split(",")[1]) if rows else 0.0
        cur[seed] = (s.get("state"), s.get("env_steps", 0), wall or 0.0)
for (env, method, view), seeds in cells.items():
    done = sorted(k for k, v in seeds.items() if v[0] == "finished")
    steps = ", ".join(f"{k}: {v[1]}" for k, v in sorted(seeds.items()))
    hours = sum(v[2] for v in seeds.values()) / 3600
    print(f"| {env} {method} {view} | {len(done)} ({', '.join(done) or '-'}) | {steps} | {hours:.2f} |")
# The totals README quotes, so that nobody adds the rows up by hand.
runs = [v for seeds in cells.values() for v in seeds.values()]
finished = [v for v in runs if v[0] == "finished"]
print(f"\nFinished: {len(finished)} runs (cell x seed), {sum(v[2] for v in finished) / 3600:.1f} core-hours; "
      f"unfinished: {len(runs) - len(finished)}, {sum(v[2] for v in runs if v[0] != 'finished') / 3600:.1f} core-hours so far.")
# item 3's tuning trials (runs/tune/<method>-<env>-<view>/trial-<hash>), one row per search
searches = collections.OrderedDict()
for status in sorted(glob.glob("runs/tune/*/trial-*/status.json") + glob.glob("runs/tune-*seed1/tune/*/trial-*/status.json")):
    try:
        s = json.load(open(status))
    except Exception:
        continue
    searches.setdefault(os.path.dirname(os.path.dirname(status)), []).append(s)
old_tune = []  # a new machine's runs/ has no trials: keep the table they gave (shipped with results/main)
if not searches and os.path.exists("results/main/progress.md"):
    lines = open("results/main/progress.md").read().split("\n")
    start = next((i for i, l in enumerate(lines) if l.startswith("| tune search")), None)
    if start is not None:
        old_tune = [l for l in lines[start:] if l.startswith("|")]
if old_tune:
    print("\n" + "\n".join(old_tune))
if searches:
    print("\n| tune search | trials finished | unfinished trials (env steps) | core-hours |\n|---|---|---|---|")
    for name, trials in searches.items():
        done = sum(t.get("state") == "finished" for t in trials)
        running = ", ".join(str(t.get("env_steps", 0)) for t in trials if t.get("state") != "finished") or "-"
        hours = sum(t.get("cpu_s") or t.get("wall_s") or 0.0 for t in trials) / 3600
        print(f"| {name} | {done} | {running} | {hours:.2f} |")
EOF
  } >"$tmp"
  mv "$tmp" "$out"
  cat "$out"
}

# Finished cells: small files to results/runs/main, config and policy to results/main/policies.
ship() {
  local s d
  for s in runs/main/*/*/*/seed*/status.json; do
    [[ -f $s ]] && grep -q '"finished"' "$s" || continue
    d=$(dirname "$s")
    scripts/ship-runs.sh "$d" >/dev/null
    [[ -f $d/policy.pt ]] && scripts/ship-policy.sh "$d" "results/main/policies/${d#runs/main/}" >/dev/null
  done
  # Block e's robustness evaluations, one directory per test view (what the report's
  # robustness.csv and figures read), so that a report from results/runs has them too.
  for s in runs/main/robustness/*/*/*/seed*/*/episodes.csv; do
    [[ -f $s ]] || continue
    d=$(dirname "$s")
    copy_dir_files "$d" "results/$d" episodes.csv camera.csv
  done
  progress >/dev/null
}

# SRC DEST FILE...: the files of SRC that exist into DEST, which is replaced whole through a
# temporary name.
copy_dir_files() {
  local src=$1 dest=$2 f
  shift 2
  rm -rf "$dest.tmp" && mkdir -p "$dest.tmp"
  for f in "$@"; do [[ -f $src/$f ]] && cp "$src/$f" "$dest.tmp/"; done
  rm -rf "$dest" && mv "$dest.tmp" "$dest"
}

# A fresh checkout has no runs/ (session 17 began on a new machine and lost two cells at ~95k):
# finished cells come back from what was shipped (small files and policy), so matrix skips them
# and the report sees them (mi's DisentanGAIL runs too, which mi then reuses, keeping the runs
# it shipped as they were). Only finished runs survive a lost machine; the rest start over.
restore() {
  local s d run policy
  for s in results/runs/main/*/*/*/seed*/status.json results/runs/mi/*/*/*/seed*/status.json; do
    [[ -f $s ]] || continue
    d=$(dirname "$s"); run=runs/${d#results/runs/}
    [[ -f $run/status.json ]] && continue
    policy=results/main/policies/${d#results/runs/main/}/policy.pt  # main cells only
    mkdir -p "$(dirname "$run")" && rm -rf "$run.tmp" && cp -r "$d" "$run.tmp"
    [[ -f $policy ]] && cp "$policy" "$run.tmp/"
    mv "$run.tmp" "$run"
    echo "campaign: restored finished $run from results/" >&2
  done
  # Shipped robustness evaluations, or the report from runs/ would write a robustness.csv
  # without them.
  for s in results/runs/main/robustness/*/*/*/seed*/*/episodes.csv; do
    [[ -f $s ]] || continue
    d=$(dirname "$s"); run=${d#results/}
    [[ -f $run/episodes.csv ]] && continue
    copy_dir_files "$d" "$run" episodes.csv camera.csv
    echo "campaign: restored $run from results/" >&2
  done
}

# The report of every finished cell so far, with this tree's build only, and only when that
# build is current: a build older than the checked-out sources would rewrite results/main with
# the report code they replaced. Current means its commit (`--version`) has HEAD's sim/,
# agents/, baselines/, benchmarks/ and CMakeLists.txt; a build with uncommitted changes counts
# as its commit.
report_main() {
  local with=$root/build/sensorbench built
  [[ -x $with ]] || { echo "campaign: no build/sensorbench: report skipped (results/main unchanged)" >&2; return 0; }
  built=$("$with" --version 2>/dev/null | head -n 1 | awk '{print $2}') built=${built%-dirty}
  if ! git -C "$root" diff --quiet "$built" HEAD -- sim agents baselines benchmarks CMakeLists.txt 2>/dev/null; then
    echo "campaign: build/sensorbench (${built:-no version}) is older than the sources at $(git -C "$root" rev-parse --short HEAD): report skipped (results/main unchanged); rebuild it with cmake --build build --target sensorbench" >&2
    return 0
  fi
  echo "campaign: $(date -u +%FT%TZ) report --name main with $with ($(git -C "$root" rev-parse --short HEAD) checked out)" >&2
  nice -n 5 "$with" report --name main --runs runs --out results/main || echo "campaign: the report failed" >&2
}

[[ ${1:-} == --progress ]] && { progress; exit 0; }
[[ ${1:-} == --report ]] && { restore; ship; report_main; exit 0; }
commit=${1:-}; [[ -n $commit && $commit != -* ]] || usage
shift
# Every 2,000 env steps (two episodes, about a minute of a cell; a world-model cell's checkpoint
# is 25-30 MB, 0.3 s): a session's end kills the cells, and they lose what they did since their
# last checkpoint. A block holding dadac-as or tpil, whose checkpoints hold their replay buffer
# (up to 1.9 and 0.65 GB), every 10,000 (about 5 minutes of such a cell): at 2,000, two dadac-as
# cells ran 1.5-2x slower per step (results/README, session 29).
lanes=2 threads=1 steps=300000 preset=small plan=0 checkpoint_every=2000 checkpoint_every_replay=10000 until_s= fill=0
# How much faster a cell runs at --threads 2 than at one thread beside another lane (fits): the
# lower of the two measures (tpil 1.4x, dadac-as 1.22-1.26x), so that --until rather skips a cell
# that would have fitted than starts one that a session's end cuts off.
threaded_speedup=1.25
while (($#)); do
  case $1 in
    --lanes) lanes=${2:?}; shift 2 ;;
    --threads) threads=${2:?}; shift 2 ;;
    --steps) steps=${2:?}; shift 2 ;;
    --preset) preset=${2:?}; shift 2 ;;
    --plan) plan=1; shift ;;
    --fill) fill=1; shift ;;
    --until)
      until_s=$(date -d "${2:?}" +%s 2>/dev/null) || { echo "campaign: --until takes a time that date -d reads (23:30, '2 hours'), not '$2'" >&2; exit 2; }
      shift 2 ;;
    *) usage ;;
  esac
done
[[ $lanes =~ ^[1-9][0-9]*$ && $threads =~ ^[1-9][0-9]*$ && $steps =~ ^[1-9][0-9]*$ ]] ||
  { echo "campaign: --lanes, --threads and --steps take positive integers" >&2; exit 2; }
((fill == 0)) || [[ -n $until_s ]] || { echo "campaign: --fill goes with --until (without it every cell starts anyway)" >&2; exit 2; }

bindir=${SENSORBENCH_BIN_DIR:-/work/bin}
bin=$bindir/sensorbench-$commit
# One builder at a time: a `--plan` started beside a campaign that is still building ran a second
# ninja in the same build directories (session 30). Held over both builds below.
mkdir -p "$bindir" && exec 8>"$bindir/.build.lock" && flock 8
if [[ ! -x $bin ]]; then
  git rev-parse --verify -q "$commit^{commit}" >/dev/null || { echo "campaign: '$commit' is not a commit of this repository" >&2; exit 2; }
  pin=/work/pin/$commit
  [[ -d $pin ]] || git worktree add --detach "$pin" "$commit"
  SENSORBENCH_SKIP_BUILD=1 scripts/setup.sh  # the packages only
  cmake -S "$pin" -B "$pin/build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  nice -n 5 cmake --build "$pin/build" -j 2 --target sensorbench
  cp "$pin/build/sensorbench" "$bin.tmp" && mv "$bin.tmp" "$bin"
fi
# This tree's build, which the reports need (see the header).
if [[ ! -x build/sensorbench ]]; then
  if ! { cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null && nice -n 5 cmake --build build -j 2 --target sensorbench; }; then
    echo "campaign: building this tree failed: no reports until build/sensorbench exists" >&2
  fi
fi
# Restored under the same lock: two campaigns started at once would both copy a run into its .tmp.
restore
exec 8>&-
export OMP_WAIT_POLICY=PASSIVE SENSORBENCH_DATA=${SENSORBENCH_DATA:-$root/data}

# BLOCK (ENVS|METHODS|VIEWS|SEEDS): the matrix arguments of one block, into the caller's array
# `args`.
block_args() {
  local envs methods views seeds every=$checkpoint_every
  IFS='|' read -r envs methods views seeds <<<"$1"
  [[ ,$methods, =~ ,(dadac-as|tpil), ]] && every=$checkpoint_every_replay
  args=(matrix --preset "$preset" --name main --runs runs --envs "$envs" --methods "$methods" --views "$views" --seeds "$seeds"
        --set "run.env_steps=$steps" --set "run.checkpoint_every=$every")
}

# Item 3: the tune study and its seed checks (scripts/tune-study.sh, resumable, each part
# skipped once results/tune has it).
tune_and_ship() {
  scripts/tune-study.sh "$bin" "$preset" results/tune || echo "campaign: the tune study failed" >&2
}

# Item 6: the mi sweeps (d, a and e on both envs; scripts/mi-sweeps.sh, two at a time, about
# 0.3 core-hours each; resumable: mi reuses its finished DisentanGAIL runs and a sweep whose CSV
# is in results/mi is skipped), their runs' small files shipped to results/runs/mi (those not
# shipped yet).
mi_sweeps() {
  if ((plan)); then
    echo "(mi) scripts/mi-sweeps.sh $bin 4000 results/mi"
    return
  fi
  echo "campaign: $(date -u +%FT%TZ) mi sweeps" >&2
  scripts/mi-sweeps.sh "$bin" 4000 results/mi || echo "campaign: the mi sweeps failed" >&2
  # Ship only what results/ lacks: a run shipped before (e.g. the expert view's, trained again
  # on a new machine with the same returns) keeps the files it was shipped with.
  for s in runs/mi/*/*/*/seed*/status.json; do
    [[ -f $s && ! -f results/$s ]] && scripts/ship-runs.sh "$(dirname "$s")" >/dev/null
  done
  return 0
}

# Items 2 and 3: tune beside block e's cells, then block e's evaluations (tune reuses finished
# trials and resumes the one in flight).
extras() {
  if ((plan)); then
    echo "(extras) $bin tune --method sensor --env cheetah --view d1a120e-30 --params eps0,ensemble --budget 8 --steps 50000 --preset $preset"
    echo "(extras) then the same with --budget 1 --seed 1 at the defaults and at the best point (scripts/tune-study.sh)"
    blocks "cheetah|sensor,vmail-as|d1a120e-30|1"
    return
  fi
  echo "campaign: $(date -u +%FT%TZ) extras: tune beside the robustness cells" >&2
  local m
  tune_and_ship &
  lanes=$((lanes > 1 ? lanes - 1 : 1)) blocks "cheetah|sensor,vmail-as|d1a120e-30|1"
  # Block e's evaluations from the four hard views, under the report's lock: a second campaign
  # started beside this one would rewrite the same episodes.csv files.
  { flock 9
    for m in sensor vmail-as; do
      nice -n 5 "$bin" robustness --train-view d1a120e-30 --test-views hard --env cheetah --method "$m" --name main --runs runs ||
        echo "campaign: robustness of $m failed" >&2
    done; } 9>runs/main/.ship.lock
  wait
  { flock 9; ship; report_main; } 9>runs/main/.ship.lock
}

# ENV METHOD (globs): the median wall seconds per env step of the finished cells under
# runs/main/ENV/METHOD (restored from results/ on a new machine); empty when there are none.
# status.json is written with two-space indents: "env_steps" at the top level.
pace_of() {
  local f
  # shellcheck disable=SC2231  # unquoted on purpose: ENV may be the glob '*'
  for f in runs/main/$1/$2/*/seed*/status.json; do
    if [[ -f $f ]] && grep -q '"state": "finished"' "$f"; then
      awk '/^  "env_steps":/ { s = $2 + 0 } /^  "wall_s":/ { w = $2 + 0 } END { if (s > 0) print w / s }' "$f"
    fi
  done | sort -g | awk '{ v[NR] = $1 } END { if (NR) print NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}

# DIR: the env steps of the cell's newest checkpoint ("env_steps" in status.json's
# "last_checkpoint", the one key at four-space indent); 0 when it has none.
checkpoint_steps() {
  [[ -f $1/status.json ]] || { echo 0; return; }
  awk '/^    "env_steps":/ { s = $2 + 0 } END { print s + 0 }' "$1/status.json"
}

# DIR ENV METHOD: whether the cell can end before --until (always, without it): its env steps
# past its checkpoint ("env_steps" in status.json's "last_checkpoint") at the pace of its env
# and method's finished cells, or of its method's on any env where its env has none (walker
# after cheetah). Those ran at one thread beside another lane; a cell at --threads 2 or more
# is taken to run threaded_speedup times faster (one cell on both cores against one thread
# beside another lane: session 30's tpil, 1.4x, and session 38's dadac-as, 1.22-1.26x, over about
# 10k env steps each). With no finished cell to go by it runs.
# A skipped cell gets a line in the log.
fits() {
  [[ -z $until_s ]] && return 0
  local dir=$1 pace past need left
  pace=$(pace_of "$2" "$3")
  [[ -n $pace ]] || pace=$(pace_of '*' "$3")
  [[ -n $pace ]] || return 0
  local speedup=1 at="its finished cells' pace"
  ((threads > 1)) && speedup=$threaded_speedup at="${threaded_speedup}x $at at --threads $threads"
  past=$(checkpoint_steps "$dir")
  need=$(awk -v p="$pace" -v x="$speedup" -v n="$((steps - past))" 'BEGIN { printf "%d", p / x * (n > 0 ? n : 0) }')
  left=$((until_s - $(date +%s)))
  ((need <= left)) && return 0
  echo "campaign: $(date -u +%FT%TZ) $dir skipped: about $((need / 60)) min at $at, $((left > 0 ? left / 60 : 0)) min left before --until" >&2
  return 1
}

# COMMAND...: the plan lines a `matrix ... --plan` prints (no header), those of cells with a
# checkpoint first, each group in the plan's order: a lane resumes work in flight before it starts
# a block's fresh cells (session 37: the lanes' order started walker's dadac-as from scratch, and
# the longer tpil, checkpointed at 60k, waited for it, until stopped by hand).
resumed_first() {
  local line dir later=()
  while IFS= read -r line; do
    dir=${line##*$'\t'}
    if (($(checkpoint_steps "$dir") > 0)); then
      printf '%s\n' "$line"
    else
      later+=("$line")
    fi
  done < <("$@" | tail -n +2)
  ((${#later[@]} == 0)) || printf '%s\n' "${later[@]}"
}

# One lane: walks the ordered list of blocks and runs their unfinished cells one at a time
# (`matrix ... --cell K`; in a block, those with a checkpoint first); a cell another lane holds
# is skipped (matrix's claim file: the cell exits with 3), and one that finished meanwhile
# returns at once. So no lane waits for the other to finish a block's last cell (with one
# `matrix --jobs 2` per block, a 2-core-hour cell at a block's end left a core idle for up to 2
# hours). After each cell: ship and report, one lane at a time. With --fill, a second walk once
# the first found nothing more that fits: the cells --until skipped, in order.
lane() {  # BLOCK...  (each ENVS|METHODS|VIEWS|SEEDS)
  local spec k env method state dir rc args walk
  for walk in fit fill; do
    [[ $walk == fill ]] && { ((fill)) || break; }
    for spec in "$@"; do
      block_args "$spec"
      # --plan: cell, env, method, view, seed, state, dir (one header line).
      while IFS=$'\t' read -r k env method _ _ state dir; do
        [[ $state == "done" || $state == running ]] && continue
        if [[ $walk == fit ]]; then
          fits "$dir" "$env" "$method" || continue
        else
          echo "campaign: $(date -u +%FT%TZ) $dir started by --fill (it goes on from its checkpoints next session)" >&2
        fi
        mkdir -p "$dir" && rc=0
        nice -n 5 "$bin" "${args[@]}" --cell "$k" --threads "$threads" --quiet >>"$dir/log.txt" 2>&1 || rc=$?
        if ((rc == 3)); then  # another lane has it
          # The fill line above went out before the claim: say it did not start after all.
          [[ $walk == fill ]] && echo "campaign: $(date -u +%FT%TZ) $dir held by another lane: --fill did not start it" >&2
          continue
        fi
        ((rc == 0)) || echo "campaign: $dir failed (its status.json says why); going on" >&2
        { flock 9; ship; report_main; } 9>runs/main/.ship.lock
      done < <(resumed_first "$bin" "${args[@]}" --plan)
    done
  done
}

# BLOCK... (each ENVS|METHODS|VIEWS|SEEDS: matrix over envs x methods x views, seeds 0..N-1):
# `lanes` lanes over them, until every cell has ended; with --plan, the blocks' cells.
blocks() {
  local spec args i
  if ((plan)); then
    for spec in "$@"; do
      block_args "$spec"
      "$bin" "${args[@]}" --plan
    done
    return
  fi
  echo "campaign: $(date -u +%FT%TZ) $lanes lane(s) over: $*" >&2
  mkdir -p runs/main
  for ((i = 0; i < lanes; ++i)); do lane "$@" & done
  wait
}

hard=d5a60e-20 figure=vmail-as,dadac-as,tpil,disentangail,bc
# ENV SEEDS: Table 1's cells as lane blocks in the goal's order (issue 18 item 7), so that its
# rows get their seeds first: V-MAIL from Expert (every return ratio divides by it) and Hard,
# SENSOR from Hard, V-MAIL from Medium, SENSOR and V-MAIL from Easy, SENSOR from Medium; then
# the rest (a block skips what an earlier one finished). V-MAIL's blocks come between SENSOR's:
# its cells (1.2-1.6 core-hours) are shorter than SENSOR's (1.7-2.2), so the pair that follows a
# pair of SENSOR cells more likely finishes inside the session (a new machine keeps only
# finished cells). V-MAIL from Easy right after SENSOR from Easy also gives the same-view
# contrast from Easy (goal.csv's sensor_over_vmail) its seeds together.
table_blocks() {
  echo "$1|vmail|d3a90e-45,$hard|$2" "$1|sensor|$hard|$2" "$1|vmail|d4a80e-30|$2" "$1|sensor|d3a80e-30|$2" "$1|vmail|d3a80e-30|$2" \
       "$1|sensor|d4a80e-30|$2" "$1|sensor,vmail|consistency|$2"
}
# Seed 0 of cheetah's blocks first, with the mi sweeps and the extras between them.
# V-MAIL from Expert first (every return ratio of the goal divides by it), Hard beside it (the
# <= 0.35 claim); then the rest of Table 1.
blocks "cheetah|vmail|d3a90e-45,$hard|1"
# The mi sweeps (1.5 core-hours, each done within a session) before the next 2-core-hour cells:
# on a machine that does not outlive the session only finished work survives.
mi_sweeps
blocks "cheetah|sensor,vmail|consistency|1"
extras
# shellcheck disable=SC2207  # the specs have no spaces
tail_blocks=($(table_blocks cheetah 3) "cheetah|$figure|$hard|1" "cheetah|$figure|$hard|3"
             $(table_blocks walker 1) "walker|$figure|$hard|1"
             $(table_blocks walker 3) "walker|$figure|$hard|3")
blocks "${tail_blocks[@]}"
((plan)) && exit 0
report_main
echo "campaign: $(date -u +%FT%TZ) done" >&2
