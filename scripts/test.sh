#!/usr/bin/env bash
# Fresh machine to a tested build: installs what is missing, builds and runs the whole suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --test
scripts/build.sh
# A one-node Slurm cluster for Slurm.ClusterRun (root only; without it that test skips with the
# reason).
if [ "$(id -u)" -eq 0 ]; then
  scripts/slurm-test-cluster.sh || echo "no Slurm test cluster: Slurm.ClusterRun will be skipped"
fi
ctest --test-dir build --output-on-failure -j "$(nproc)"
