#!/usr/bin/env bash
# Installs what is missing, builds, runs every test (GoogleTest suites through ctest), then the
# smoke matrix with its report and schema checks.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
# One torch/render thread per test process; ctest runs two processes on the two cores.
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE
ctest --test-dir build --output-on-failure -j "${SENSORBENCH_TEST_JOBS:-2}" "$@"
# Then the smoke matrix end to end, in a scratch run tree (skipped when ctest got a filter).
if (($# == 0)); then
  scratch="$(mktemp -d)"
  trap 'rm -rf "$scratch"' EXIT
  scripts/smoke-matrix.sh "$scratch/runs" "$scratch/report"
fi
