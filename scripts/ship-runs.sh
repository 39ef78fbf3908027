#!/usr/bin/env bash
# Copies the small files of finished runs (what `report` and `plot` read: config.json,
# status.json, eval.csv, eval_episodes.csv, camera.csv, train.csv) from the run tree into
# results/runs/, keeping the layout, so that every report in results/ regenerates from the
# repository alone: run directories under runs/ (checkpoints, replay) do not outlive a session
# here. camera.csv keeps only its last evaluation (what the report's camera figure reads; the
# whole file grows by ~60 KB per 10k env steps). Unfinished runs are skipped with a line saying so.
#   scripts/ship-runs.sh RUN_DIR...        e.g. runs/calibration/cheetah/drq/d3a90e-45/seed0
# A RUN_DIR must lie under runs/; it lands at results/runs/<the same path below runs/>.
set -euo pipefail
cd "$(dirname "$0")/.."
(($#)) || { echo "usage: $0 RUN_DIR..." >&2; exit 2; }
for run in "$@"; do
  run=${run%/}
  rel=${run#runs/}
  [[ $rel != "$run" && -n $rel ]] || { echo "ship-runs: '$run' is not under runs/" >&2; exit 2; }
  [[ -f $run/status.json ]] || { echo "ship-runs: '$run' has no status.json (not a run directory)" >&2; exit 2; }
  if ! grep -q '"finished"' "$run/status.json"; then echo "ship-runs: skipping unfinished $run" >&2; continue; fi
  dest=results/runs/$rel
  tmp=$dest.tmp.$$
  rm -rf "$tmp"; mkdir -p "$tmp"
  for f in config.json status.json eval.csv eval_episodes.csv train.csv variant.json; do
    [[ -f $run/$f ]] && cp "$run/$f" "$tmp/$f"
  done
  if [[ -f $run/camera.csv ]]; then
    last=$(tail -n 1 "$run/camera.csv" | cut -d, -f1)
    awk -F, -v last="$last" 'NR == 1 || $1 == last' "$run/camera.csv" >"$tmp/camera.csv"
  fi
  rm -rf "$dest"; mv "$tmp" "$dest"
  echo "ship-runs: $run -> $dest"
done
