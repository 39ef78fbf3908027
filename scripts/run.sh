#!/usr/bin/env bash
# Installs what is missing, builds, then runs `sensorbench ARGS`. With no ARGS it runs the
# default main job.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh >&2
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
if (($# == 0)); then
  # Default main job: the paper's seven views of both robots.
  mkdir -p results/figures
  build/sensorbench views --env walker --out results/figures/views-walker.png
  build/sensorbench views --env cheetah --out results/figures/views-cheetah.png
  echo "wrote results/figures/views-walker.png and results/figures/views-cheetah.png"
  exit 0
fi
exec build/sensorbench "$@"
