#!/usr/bin/env bash
# Configures and builds dca into build/ (warnings are errors). Idempotent and incremental.
# Arguments, if any, are the targets to build (e.g. dca-master dca-worker); none: everything.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDCA_WERROR=ON >/dev/null
targets=()
for target in "$@"; do targets+=(--target "$target"); done
cmake --build build -j "$(nproc)" "${targets[@]}"
