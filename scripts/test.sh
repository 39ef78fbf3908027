#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test (GoogleTest suites through ctest).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
# One torch/render thread per test process; ctest runs two processes on the two cores.
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE
ctest --test-dir build --output-on-failure -j "${SENSORBENCH_TEST_JOBS:-2}" "$@"
