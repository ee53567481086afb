#!/usr/bin/env bash
# slurm/dca.sbatch on a real one-node Slurm cluster (scripts/slurm-test-cluster.sh sets it up):
#
#  1. resubmit mode: submit, send the time-limit signal (USR1 to the batch shell) once a few
#     tests are stored, check that the job stopped the master cleanly and submitted its
#     successor, and that the successor finished the run; the first job runs the dashboard
#     (DCA_SERVE), which prints its ssh tunnel and answers the run's status;
#  2. requeue mode with the database staged to node-local storage and the link of a multi-node
#     allocation (every interface, CURVE keys): the same, with `scontrol requeue` and the file
#     copied back and forth;
#  3. a finished run submitted again says so, exits 0 and submits nothing;
#  4. workers that cannot play make the job stop the master and fail, submitting nothing;
#
# and that both runs give exactly the per-test table (`dca-master tests --format csv`) of an
# uninterrupted --in-process run of the same config.
#
# With IMAGE, the container variant: 1 and 2 with master and workers in that image
# (DCA_CONTAINER="podman run IMAGE"; podman configured by tests/docker/containers-conf.sh), and
# no container left afterwards.
#
# Usage: slurm_cluster_test.sh DCA_MASTER DCA_WORKER SOURCE_DIR WORK_DIR [IMAGE]
# Exit codes: 0 passed, 1 failed, 77 skipped (no usable Slurm or podman here; the reason is printed).
set -euo pipefail

master=$(realpath "$1")
worker=$(realpath "$2")
src=$(realpath "$3")
image=${5:-}
work=$(realpath "$4")/slurm-cluster-test${image:+-container}
config=$src/tests/slurm/slurm-demo.json
script=$src/slurm/dca.sbatch
name="dca-test-$$"
t0=$(date +%s)

skip() {
  echo "SKIP: $*"
  exit 77
}
say() { echo "[slurm test +$(($(date +%s) - t0))s] $*"; }

# --- is there a cluster? A root run with the packages installed brings it up (idempotent, about
# a second when it is up already); anything else is a skip with the reason.
for tool in sbatch squeue scontrol scancel sinfo; do
  command -v "$tool" >/dev/null || skip "no $tool: run scripts/slurm-test-cluster.sh as root to install and start a test cluster"
done
# A node that is up: idle, or running jobs (of another run of this test, say).
node_up() { sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc|comp)'; }
if ! node_up; then
  if [ "$(id -u)" -eq 0 ] && command -v slurmctld >/dev/null && [ -x "$src/scripts/slurm-test-cluster.sh" ]; then
    setup_log=$("$src/scripts/slurm-test-cluster.sh" 2>&1) || skip "the test cluster could not be set up: $setup_log"
  fi
fi
node_up || skip "no Slurm node up (sinfo: $(sinfo -h -o '%P %t' 2>&1 | tr '\n' ' ')); run scripts/slurm-test-cluster.sh as root"
if [ ! -x "$master" ] || [ ! -x "$worker" ]; then skip "dca binaries not built: $master $worker"; fi
container=()
if [ -n "$image" ]; then
  command -v podman >/dev/null || skip "no podman: scripts/install-deps.sh --test installs it (as root)"
  mkdir -p "$work.conf"
  "$src/tests/docker/containers-conf.sh" >"$work.conf/containers.conf"
  # The jobs get it with the rest of the environment (sbatch passes it on).
  export CONTAINERS_CONF=$work.conf/containers.conf
  podman image exists "$image" || skip "no image $image: Container.Images makes it (it was skipped or not run)"
  container=(DCA_CONTAINER="podman run $image")
fi

# One run of this test at a time on a machine (two build trees, say): the jobs ask for a whole
# node, so a second run would only queue behind the first and its waits would run out.
exec 9>"/tmp/dca-slurm-cluster-test.lock"
if ! flock -n 9; then
  say "waiting for another run of this test to finish"
  flock -w 400 9 || skip "another run of this test held the cluster for 400 s"
fi

rm -rf "$work"
mkdir -p "$work"
build_dir=$(dirname "$(dirname "$master")")

# No job of this test may outlive it, whatever happens.
cleanup() {
  local rc=$?
  scancel --name="$name" 2>/dev/null || true
  for _ in $(seq 60); do
    [ -z "$(squeue -h -n "$name" -o %i 2>/dev/null)" ] && break
    sleep 0.5
  done
  if [ -n "$(squeue -h -n "$name" -o %i 2>/dev/null)" ]; then
    echo "FAIL: jobs of $name still in the queue after scancel"
    rc=1
  fi
  exit "$rc"
}
trap cleanup EXIT

# shellcheck disable=SC1091  # slurm_jobs.sh beside it, linted on its own
source "$(dirname "${BASH_SOURCE[0]}")/slurm_jobs.sh"

# A free TCP port on loopback for the master (other tests may run at the same time).
port=""
for _ in $(seq 50); do
  candidate=$((15000 + RANDOM % 5000))
  if ! (: </dev/tcp/127.0.0.1/"$candidate") 2>/dev/null; then
    port=$candidate
    break
  fi
done
[ -n "$port" ] || fail "no free port found"
serve_port=$((port + 1))

# Submits the script as a user would, with the variables in the environment (sbatch passes them
# on). Prints the job id.
submit() {
  (cd "$work" && env DCA_CONFIG="$config" DCA_BIN="$build_dir" DCA_SLOTS=32 DCA_PORT="$port" "${container[@]}" "$@" \
    sbatch --parsable --job-name="$name" --time=10 --output="$work/slurm-%j.out" "$script")
}

# Waits until job $1 has left the queue (at most $2 seconds).

# Waits until database $1 holds at least $2 tests, while job $3 runs (after it started: it may
# queue behind jobs that are not this test's).
wait_tests() {
  local db=$1 want=$2 id=$3
  for _ in $(seq 240); do
    [ "$(field "$id" JobState)" = PENDING ] || break
    sleep 0.5
  done
  [ "$(field "$id" JobState)" != PENDING ] || fail "job $id still pending after 120 s: $(field "$id" Reason)"
  for _ in $(seq 120); do
    if [ -e "$db" ] && [ "$(tests_in "$db")" -ge "$want" ]; then return 0; fi
    in_queue "$id" || fail "job $id ended before $want tests were stored"
    sleep 0.5
  done
  fail "fewer than $want tests in $db after 60 s"
}

# --- the reference: the same config, uninterrupted, without workers.
"$master" run --config "$config" --db "$work/reference.db" --in-process >/dev/null 2>&1 ||
  fail "the --in-process reference run failed"
"$master" tests --db "$work/reference.db" --format csv >"$work/reference.csv"
say "reference: $(($(wc -l <"$work/reference.csv") - 1)) tests (--in-process)"

# --- 1. resubmit mode.
db1=$work/resubmit.db
job1=$(submit DCA_DB="$db1" DCA_ON_TIME_LIMIT=resubmit DCA_SERVE="$serve_port" DCA_SERVE_TOKEN="$work/serve.token")
say "resubmit mode: job $job1 submitted"
wait_tests "$db1" 5 "$job1"
expect_in_output "$job1" "-L $serve_port:127.0.0.1:$serve_port"
# One node: the workers' link is the job's private ipc socket, not TCP.
expect_in_output "$job1" "--connect ipc://"
# The printed URL carries the token; without it the dashboard answers 401.
token=$(sed -n 's/.*then open http:[^ ]*?token=\([0-9a-f]*\).*/\1/p' "$work/slurm-$job1.out" | head -n 1)
[ -n "$token" ] || fail "job $job1 printed no dashboard URL with a token"
[ "$(stat -c %a "$work/slurm-$job1.out")" = 600 ] ||
  fail "the output of job $job1, which holds the token, has mode $(stat -c %a "$work/slurm-$job1.out")"
[ "$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$serve_port/api/runs/resubmit")" = 401 ] ||
  fail "the dashboard of job $job1 answered without the token"
run_json=$(curl -sf -H "Authorization: Bearer $token" "http://127.0.0.1:$serve_port/api/runs/resubmit") ||
  fail "the dashboard of job $job1 did not answer on port $serve_port"
grep -Eq '"state": ?"running"' <<<"$run_json" ||
  fail "the dashboard's status of the running run: $(head -c 600 <<<"$run_json")"
say "resubmit mode: the dashboard answers on port $serve_port"
stored=$(tests_in "$db1")
scancel --signal=USR1 --batch "$job1"
say "resubmit mode: USR1 sent to job $job1 with $stored tests stored"
wait_gone "$job1" 60
expect_completed "$job1"
expect_in_output "$job1" "SIGUSR1: stopping the master cleanly"
expect_in_output "$job1" "stopped after"
successor=$(sed -n 's/.*submitted successor job \([0-9]*\).*/\1/p' "$work/slurm-$job1.out" | head -n 1)
[ -n "$successor" ] || fail "job $job1 submitted no successor"
interrupted=$(tests_in "$db1")
[ "$interrupted" -lt "$(($(wc -l <"$work/reference.csv") - 1))" ] ||
  fail "job $job1 was interrupted only after the search had ended ($interrupted tests)"
say "resubmit mode: job $job1 stopped after $interrupted tests, successor $successor"
wait_gone "$successor" 240
expect_completed "$successor"
expect_in_output "$successor" "resuming"
expect_in_output "$successor" "the search has ended; not continuing"
[ -z "$(squeue -h -n "$name" -o %i)" ] || fail "a job is queued after the run finished: $(squeue -h -n "$name")"
same_as_reference "$db1" resubmit
say "resubmit mode: finished by job $successor, per-test table identical to the reference"

# --- 2. requeue mode, database staged to node-local storage and copied back.
db2=$work/kept/requeue.db
local_dir=$work/node-local
mkdir -p "$local_dir"
# DCA_LINK=network takes the path of a multi-node allocation: bind every interface, CURVE keys
# made on first use.
keys=$work/keys
job2=$(submit DCA_DB="$db2" DCA_ON_TIME_LIMIT=requeue DCA_DB_STAGE=yes DCA_LOCAL_DIR="$local_dir" \
  DCA_LINK=network DCA_KEYS="$keys")
say "requeue mode: job $job2 submitted (staged database, network link with CURVE keys)"
staged="$local_dir/dca-$job2/requeue.db"
wait_tests "$staged" 5 "$job2"
scancel --signal=USR1 --batch "$job2"
say "requeue mode: USR1 sent to job $job2 with $(tests_in "$staged") tests stored"
for _ in $(seq 120); do
  [ "$(field "$job2" Restarts)" = 1 ] && break
  sleep 0.5
done
[ "$(field "$job2" Restarts)" = 1 ] || fail "job $job2 was not requeued (state $(field "$job2" JobState))"
kept=$(tests_in "$db2")
[ "$kept" -ge 5 ] || fail "the copied-back database holds $kept tests, fewer than were stored"
say "requeue mode: job $job2 requeued, $kept tests copied back to $db2"
wait_gone "$job2" 240
expect_completed "$job2"
expect_in_output "$job2" "requeueing job $job2"
expect_in_output "$job2" "(number 2 of this chain)"
expect_in_output "$job2" "the search has ended; not continuing"
expect_in_output "$job2" "--bind tcp://*:$port --keys $keys"
expect_in_output "$job2" "--connect tcp://127.0.0.1:$port --slots 32 --keys $keys"
[ "$(grep -c "made CURVE keys in $keys" "$work/slurm-$job2.out")" = 1 ] ||
  fail "job $job2 did not make the keys exactly once"
[ "$(stat -c %a "$keys")" = 700 ] || fail "key directory $keys has mode $(stat -c %a "$keys"), not 700"
[ "$(field "$job2" Restarts)" = 1 ] || fail "job $job2 was requeued more than once"
[ ! -e "$local_dir/dca-$job2" ] || fail "the node-local copy $local_dir/dca-$job2 was left behind"
same_as_reference "$db2" requeue
say "requeue mode: finished after one requeue, per-test table identical to the reference"

if [ -n "$image" ]; then
  for job in "$job1" "$successor" "$job2"; do
    expect_in_output "$job" "$image dca-master run --config $config"
    expect_in_output "$job" "$image dca-worker --connect"
  done
  left=$(podman ps -a --filter "ancestor=$image" --format '{{.Names}}')
  [ -z "$left" ] || fail "containers of $image left after the jobs: $left"
  say "container variant: master and workers ran in $image; no container left"
  say "passed"
  exit 0
fi

# --- 3. a finished run, submitted again.
job3=$(submit DCA_DB="$db1" DCA_ON_TIME_LIMIT=resubmit)
wait_gone "$job3" 60
expect_completed "$job3"
expect_in_output "$job3" "run already finished"
expect_in_output "$job3" "the search has ended; not continuing"
if grep -q "submitted successor" "$work/slurm-$job3.out"; then fail "job $job3 submitted a successor"; fi
[ -z "$(squeue -h -n "$name" -o %i)" ] || fail "a job is queued after resubmitting a finished run"
same_as_reference "$db1" finished-again
say "finished run: job $job3 said so and exited 0"

# --- 4. workers that cannot play (here: exit 3 at once, as one refused by the master would):
# the job stops the master instead of waiting for games until the time limit, fails, and
# submits nothing.
mkdir -p "$work/broken-bin"
ln -sf "$master" "$work/broken-bin/dca-master"
printf '#!/bin/sh\necho "fake dca-worker: cannot play here" >&2\nexit 3\n' >"$work/broken-bin/dca-worker"
chmod +x "$work/broken-bin/dca-worker"
job4=$(submit DCA_DB="$work/broken.db" DCA_ON_TIME_LIMIT=resubmit DCA_BIN="$work/broken-bin")
wait_gone "$job4" 60
[ "$(field "$job4" ExitCode)" = 1:0 ] || fail "job $job4: exit code $(field "$job4" ExitCode), want 1:0"
expect_in_output "$job4" "the workers ended (srun exit 3) while the master still runs: stopping it"
expect_in_output "$job4" "the workers failed"
if grep -q "submitted successor" "$work/slurm-$job4.out"; then fail "job $job4 submitted a successor"; fi
[ -z "$(squeue -h -n "$name" -o %i)" ] || fail "a job is queued after the workers failed"
say "failing workers: job $job4 stopped the master and failed without a successor"

# --- 5. drain: games that last a second each, the time-limit signal while 32 are in progress.
# Without a drain (DCA_DRAIN_S=0) the stop abandons them; with the default drain the master
# leases nothing more, lets them end and stores them. Both chains end with the in-process table.
config5=$work/drain.json
cat >"$config5" <<'JSON'
{
  "run": {"name": "slurm-drain", "seed": 2019},
  "design": {"initial": [11, 2, 3, 10, 9, 6, 4, 5, 7, 8]},
  "opponents": [{"name": "A", "weight": 1.0, "surrogate": {"goals_for": [0.0, 0.4], "goals_against": [4.3, 0.0]}}],
  "evaluation": {"kind": "surrogate"},
  "surrogate": {"game_seconds": 1.0},
  "search": {"phase1": {"initial_games": 64, "games": 64, "threshold_se": 1.0}, "phase2": {"enabled": false}}
}
JSON
"$master" run --config "$config5" --db "$work/drain-reference.db" --in-process >/dev/null 2>&1 ||
  fail "the --in-process reference run of the drain config failed"
"$master" tests --db "$work/drain-reference.db" --format csv >"$work/drain-reference.csv"
# Leases a stop threw away: abandoned by the workers, or ended as lost when the master stopped.
thrown_away() {
  "$master" status --db "$1" --format json | tr -d ' \n' |
    sed -nE 's/.*"failures":\{([^}]*)\}.*/\1/p' | tr ',' '\n' |
    sed -nE 's/"(abandoned|lost)":([0-9]+)/\2/p' | awk '{ n += $1 } END { print n + 0 }'
}
declare -A thrown
for drain in 0 default; do
  db5=$work/drain-$drain.db
  if [ "$drain" = 0 ]; then extra=(DCA_DRAIN_S=0); else extra=(); fi
  job5=$(submit DCA_CONFIG="$config5" DCA_DB="$db5" DCA_ON_TIME_LIMIT=resubmit "${extra[@]}")
  wait_tests "$db5" 3 "$job5"
  scancel --signal=USR1 --batch "$job5"
  wait_gone "$job5" 120
  expect_completed "$job5"
  successor=$(sed -n 's/.*submitted successor job \([0-9]*\).*/\1/p' "$work/slurm-$job5.out" | head -n 1)
  [ -n "$successor" ] || fail "job $job5 (drain $drain) submitted no successor"
  wait_gone "$successor" 240
  expect_completed "$successor"
  "$master" tests --db "$db5" --format csv >"$work/drain-$drain.csv"
  diff -u "$work/drain-reference.csv" "$work/drain-$drain.csv" >"$work/drain-$drain.diff" ||
    fail "drain $drain: the per-test table differs from the uninterrupted run: $(head -c 2000 "$work/drain-$drain.diff")"
  thrown[$drain]=$(thrown_away "$db5")
  say "drain $drain: job $job5 stopped, $successor finished; ${thrown[$drain]} games thrown away"
done
expect_in_output "$job5" "--drain-s 150"
[ "${thrown[default]}" -lt "${thrown[0]}" ] ||
  fail "the drain threw away ${thrown[default]} games, not fewer than the ${thrown[0]} without it"

say "passed"
