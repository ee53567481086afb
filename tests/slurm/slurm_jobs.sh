# shellcheck shell=bash
# shellcheck disable=SC2154  # $master and $work are the sourcing script's
# The Slurm tests' shared helpers for jobs and their run databases, sourced by
# slurm_cluster_test.sh and slurm_nodes_test.sh after they set $master (dca-master) and $work
# (the test's folder, with reference.csv).

# Ends the test as failed (its EXIT trap cleans up), with the jobs' last output and the queue.
fail() {
  echo "FAIL: $*"
  for out in "$work"/slurm-*.out; do
    [ -e "$out" ] || continue
    echo "----- $out (last 60 lines)"
    tail -n 60 "$out"
  done
  squeue -a 2>/dev/null || true
  sinfo -N 2>/dev/null || true
  exit 1
}

field() { scontrol show job "$1" -o 2>/dev/null | tr ' ' '\n' | sed -n "s/^$2=//p" | head -n 1; }

in_queue() { squeue -h -j "$1" -o %i 2>/dev/null | grep -q .; }

tests_in() { "$master" tests --db "$1" --format csv 2>/dev/null | tail -n +2 | wc -l; }

# Waits until job $1 has left the queue (at most $2 seconds).
wait_gone() {
  local id=$1 limit=$2
  for _ in $(seq $((limit * 2))); do
    in_queue "$id" || return 0
    sleep 0.5
  done
  fail "job $id still in the queue after ${limit}s (state $(field "$id" JobState))"
}

expect_completed() {
  local id=$1 state code
  state=$(field "$id" JobState)
  code=$(field "$id" ExitCode)
  if [ "$state" != COMPLETED ] || [ "$code" != 0:0 ]; then
    fail "job $id: state $state, exit code $code (want COMPLETED 0:0)"
  fi
}

expect_in_output() {
  grep -qF -- "$2" "$work/slurm-$1.out" || fail "job $1's output lacks: $2"
}

same_as_reference() {
  "$master" tests --db "$1" --format csv >"$work/$2.csv"
  diff -u "$work/reference.csv" "$work/$2.csv" >"$work/$2.diff" ||
    fail "$2: the per-test table differs from the uninterrupted run: $(head -c 3000 "$work/$2.diff")"
}
