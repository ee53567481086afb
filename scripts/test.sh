#!/usr/bin/env bash
# Fresh machine to a tested build: installs what is missing, builds and runs the whole suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --test
scripts/build.sh
ctest --test-dir build --output-on-failure -j "$(nproc)"
