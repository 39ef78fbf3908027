#!/usr/bin/env bash
# Copies a finished run's config.json and policy.pt (what `sensorbench eval --run DIR --view V`
# needs) to DEST, policy first under a temporary name, so an interrupted copy leaves no half file.
# An existing DEST/policy.pt is kept (a shipped policy is never overwritten by a rerun).
#   scripts/ship-policy.sh RUN_DIR DEST   e.g. runs/main/cheetah/sensor/d5a60e-20/seed0 results/main/policies/cheetah/sensor/d5a60e-20/seed0
set -euo pipefail
cd "$(dirname "$0")/.."
(($# == 2)) || { echo "usage: $0 RUN_DIR DEST" >&2; exit 2; }
run=${1%/} dest=${2%/}
[[ -f $run/status.json ]] && grep -q '"finished"' "$run/status.json" || { echo "ship-policy: '$run' is not a finished run" >&2; exit 2; }
[[ -f $run/policy.pt && -f $run/config.json ]] || { echo "ship-policy: '$run' has no policy.pt or config.json" >&2; exit 2; }
if [[ -f $dest/policy.pt ]]; then echo "ship-policy: $dest already holds a policy; kept"; exit 0; fi
mkdir -p "$dest"
cp "$run/config.json" "$dest/config.json.tmp" && mv "$dest/config.json.tmp" "$dest/config.json"
cp "$run/policy.pt" "$dest/policy.pt.tmp" && mv "$dest/policy.pt.tmp" "$dest/policy.pt"
echo "ship-policy: $run -> $dest"
