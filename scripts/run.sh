#!/usr/bin/env bash
# Installs what is missing, builds, then runs `sensorbench ARGS`. With no ARGS it runs the
# default main job.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh >&2
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
if (($# == 0)); then
  # Default main job: the smoke matrix (every method, both envs, tiny horizons) and its report.
  exec scripts/smoke-matrix.sh runs results/smoke
fi
exec build/sensorbench "$@"
