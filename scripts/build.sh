#!/usr/bin/env bash
# Configures and builds dca into build/ (warnings are errors). Idempotent and incremental.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDCA_WERROR=ON >/dev/null
cmake --build build -j "$(nproc)"
