#!/usr/bin/env bash
# Fresh machine to a finished demo search: installs what is missing, builds, runs the two-phase
# DCA search on the surrogate (configs/demo.json) and prints its per-test table.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh dca-master dca-worker  # the demo needs nothing else; tests build it all
mkdir -p runs
db=runs/demo.db
rm -f "$db" "$db-wal" "$db-shm"
build/master/dca-master run --config configs/demo.json --db "$db"
build/master/dca-master tests --db "$db"
build/master/dca-master constraints --db "$db"
