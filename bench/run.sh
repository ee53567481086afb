#!/usr/bin/env bash
# Runs the orchestration benchmarks of docs/benchmarks.md one after another and keeps their
# tables, CSV and JSON in OUT (default bench-results/). Build first (scripts/build.sh, or cmake
# and make with DCA_BUILD_BENCH=ON, the default).
#
#   bench/run.sh [OUT]            all six: throughput, scale, worker overhead, search, utilisation,
#                                 process (game programs)
#   BENCH_ONLY=scale bench/run.sh  one of them (throughput, scale, worker, search, utilisation,
#                                 process)
#   BENCH_ONLY=serve bench/run.sh  status and serve on the demo's database (BENCH_DEMO_DB)
#   BENCH_BUILD=DIR                the build directory (default build/)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-bench-results}"
build="${BENCH_BUILD:-build}"
only="${BENCH_ONLY:-}"
mkdir -p "$out"
echo "nproc $(nproc); load $(cut -d' ' -f1-3 /proc/loadavg)" | tee "$out/machine.txt"

if [ -z "$only" ] || [ "$only" = throughput ]; then
  "$build/bench/dca-bench-throughput" --workers 1 --slots 32 \
    --csv "$out/throughput.csv" --json "$out/throughput.json" | tee "$out/throughput.txt"
fi
if [ -z "$only" ] || [ "$only" = scale ]; then
  "$build/bench/dca-bench-scale" --workers 1000 --slots 4 --game-ms 1000 \
    --csv "$out/scale-curve.csv" --json "$out/scale.json" | tee "$out/scale.txt"
fi
if [ -z "$only" ] || [ "$only" = worker ]; then
  "$build/bench/dca-bench-worker-overhead" --games 50 \
    --csv "$out/worker-overhead.csv" --json "$out/worker-overhead.json" | tee "$out/worker-overhead.txt"
fi
if [ -z "$only" ] || [ "$only" = search ]; then
  "$build/bench/dca-bench-search" --landscapes 20 --seed 1 --threads "$(nproc)" \
    --csv "$out/search.csv" --json "$out/search.json" | tee "$out/search.txt"
fi
if [ -z "$only" ] || [ "$only" = utilisation ]; then
  "$build/bench/dca-bench-utilisation" --slots 100 --game-ms 20 \
    --csv "$out/utilisation.csv" --json "$out/utilisation.json" | tee "$out/utilisation.txt"
fi
if [ -z "$only" ] || [ "$only" = process ]; then
  "$build/bench/dca-bench-process" --slots 2 \
    --csv "$out/process.csv" --json "$out/process.json" | tee "$out/process.txt"
fi
# Needs the demo's database (./scripts/demo.sh, or BENCH_DEMO_DB), so it runs only when asked.
if [ "$only" = serve ]; then
  "$build/bench/dca-bench-serve" --db "${BENCH_DEMO_DB:-runs/demo.db}" --rounds 5 \
    --csv "$out/serve.csv" --json "$out/serve.json" | tee "$out/serve.txt"
fi
