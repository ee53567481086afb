#!/usr/bin/env bash
# slurm/dca.sbatch across the three nodes of `scripts/slurm-test-cluster.sh --nodes 3`: real
# slurmctld and slurmds, each node in its own network namespace with its own host name and
# address, the test's work directory as the shared file system (database, keys, binaries).
# One case a run:
#
#   run          --nodes=3: the master on dca-n1, a worker per node through srun reaching it at
#                10.99.30.1 (not loopback) with CURVE keys; the per-test table of an
#                --in-process run; status lists three workers on three hosts; every attempt
#                names the node that played it
#   node-loss    dca-n3 dies mid-run (off the network, everything in it SIGKILLed): the run
#                ends on dca-n1 and dca-n2 with the reference table, dca-n3's leases are back
#                within the liveness, no game counts twice, Slurm marks dca-n3 down and does
#                not kill the job; once its slurmd is back, the next job uses dca-n3 again
#   master-loss  dca-n1, the master's node, dies mid-run: the workers left requeue the job, it starts
#                on dca-n2 and dca-n3 and resumes from the database, and ends with the table
#   unreachable  the workers are given an address dca-n3 has no route to: its worker exits
#                naming that address and port, the job's output says so, the run ends on the
#                other two nodes
#   charliecloud IMAGE (this tree's worker image) converted with ch-convert, and the run of
#                `run` submitted as the unprivileged user nobody with master and workers
#                through ch-run (DCA_CONTAINER="ch-run DIR"): the table of the reference
#
# Usage: slurm_nodes_test.sh CASE DCA_MASTER DCA_WORKER SOURCE_DIR WORK_DIR [IMAGE]
# Exit codes: 0 passed, 1 failed, 77 skipped (no cluster of three nodes here; the reason is
# printed).
set -euo pipefail

case_name=$1
master=$(realpath "$2")
worker=$(realpath "$3")
src=$(realpath "$4")
work=$(realpath "$5")/slurm-nodes-$case_name
image=${6:-}
config=$src/tests/slurm/slurm-demo.json
script=$src/slurm/dca.sbatch
cluster=$src/scripts/slurm-test-cluster.sh
name="dca-nodes-test-$$"
t0=$(date +%s)
liveness_s=5 # the demo config's transport: heartbeat 1000 ms x liveness 5

skip() {
  echo "SKIP: $*"
  exit 77
}
say() { echo "[slurm nodes $case_name +$(($(date +%s) - t0))s] $*"; }

case "$case_name" in
  run | node-loss | master-loss | unreachable | charliecloud) ;;
  *)
    echo "unknown case '$case_name' (run, node-loss, master-loss, unreachable or charliecloud)" >&2
    exit 2
    ;;
esac
if [ ! -x "$master" ] || [ ! -x "$worker" ]; then skip "dca binaries not built: $master $worker"; fi
[ "$(id -u)" -eq 0 ] || skip "needs root: the cluster's nodes are network namespaces"
for tool in sbatch squeue scontrol scancel sinfo slurmctld slurmd ip nsenter unshare; do
  command -v "$tool" >/dev/null || skip "no $tool: scripts/slurm-test-cluster.sh --nodes 3 installs Slurm (as root)"
done

if [ "$case_name" = charliecloud ]; then
  [ -n "$image" ] || skip "no image given"
  for tool in ch-run ch-convert podman runuser; do
    command -v "$tool" >/dev/null || skip "no $tool: apt-get install charliecloud podman"
  done
  mkdir -p "$work.conf"
  "$src/tests/docker/containers-conf.sh" >"$work.conf/containers.conf"
  export CONTAINERS_CONF=$work.conf/containers.conf
  podman image exists "$image" || skip "no image $image: Container.Images makes it (it was skipped or not run)"
  runuser -u nobody -- unshare -U true 2>/dev/null ||
    skip "the user nobody cannot make a user namespace here, which ch-run needs"
fi

# One run of these tests at a time on a machine: they kill and restart the cluster's nodes.
exec 9>"/tmp/dca-slurm-nodes-test.lock"
if ! flock -n 9; then
  say "waiting for another run of these tests to finish"
  flock -w 600 9 || skip "another run of these tests held the cluster for 600 s"
fi
# Up, or brought up (idempotent; a node an earlier test killed is started again).
setup_log=$("$cluster" --nodes 3 2>&1) || skip "the three-node cluster could not be set up: $setup_log"
export SLURM_CONF=/etc/slurm-dca-nodes/slurm.conf

rm -rf "$work"
mkdir -p "$work"
if [ "$case_name" = node-loss ]; then
  # Games of 60 ms instead of 15: the run outlasts the ~25 s Slurm takes to declare a node down,
  # so the job is seen to live on without the node.
  sed 's/"game_seconds": 0.015/"game_seconds": 0.06/' "$config" >"$work/slow-demo.json"
  config=$work/slow-demo.json
fi
build_dir=$(dirname "$(dirname "$master")")

node_state() { sinfo -h -n "$1" -o %t 2>/dev/null | head -n 1; }

# No job of this test may outlive it, and no node stays dead or cut off for the next test.
added_address=no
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
  if [ "$added_address" = yes ]; then
    ip -n dca-n3 route del unreachable "$unreachable_address/32" 2>/dev/null || true
    ip -n dca-n1 addr del "$unreachable_address/24" dev eth0 2>/dev/null || true
  fi
  for n in dca-n1 dca-n2 dca-n3; do
    case "$(node_state "$n")" in
      idle | mix | alloc | comp) ;;
      *) "$cluster" --nodes 3 --start-node "$n" >/dev/null 2>&1 || echo "could not restart node $n" ;;
    esac
  done
  exit "$rc"
}
trap cleanup EXIT

# shellcheck disable=SC1091  # slurm_jobs.sh beside it, linted on its own
source "$(dirname "${BASH_SOURCE[0]}")/slurm_jobs.sh"

now_ms() { date +%s%3N; }

# The master's port: any, since each node has its own network; a random one all the same, so
# that a master left by an earlier failed run cannot answer.
port=$((15000 + RANDOM % 5000))

# Submits the script as a user would, on $1 nodes (sbatch's --nodes), with the variables
# $2... in the environment (sbatch passes them on). Prints the job id.
submit() {
  local nodes=$1
  shift
  (cd "$work" && env DCA_CONFIG="$config" DCA_BIN="$build_dir" DCA_SLOTS=32 DCA_PORT="$port" \
    DCA_KEYS="$work/keys" "$@" \
    sbatch --parsable --nodes="$nodes" --job-name="$name" --time=10 --output="$work/slurm-%j.out" "$script")
}

# Waits until database $1 holds at least $2 tests and $3 workers have said hello.
wait_playing() {
  local db=$1 want=$2 workers=$3 deadline=$((SECONDS + 60))
  while [ "$SECONDS" -lt "$deadline" ]; do
    if [ -e "$db" ] && [ "$(tests_in "$db")" -ge "$want" ] &&
      [ "$("$master" workers --db "$db" --format csv 2>/dev/null | tail -n +2 | wc -l)" -ge "$workers" ]; then
      return 0
    fi
    sleep 0.25
  done
  fail "$db: not $want tests and $workers workers after 60 s"
}

# Every node idle before a job: a node still completing the last test's job would make a job
# that asks for 2-3 nodes start on two.
wait_idle() {
  local deadline=$((SECONDS + 60))
  while [ "$SECONDS" -lt "$deadline" ]; do
    [ "$(sinfo -h -N -o %t | grep -cx idle)" = 3 ] && return 0
    sleep 0.25
  done
  fail "the nodes are not all idle after 60 s: $(sinfo -h -N -o '%N %t' | tr '\n' ' ')"
}
wait_idle

# --- the reference: the same config, uninterrupted, without workers.
"$master" run --config "$config" --db "$work/reference.db" --in-process >/dev/null 2>&1 ||
  fail "the --in-process reference run failed"
"$master" tests --db "$work/reference.db" --format csv >"$work/reference.csv"

# The attempts of database $1 as "job attempt worker result ended_at" lines (the export's CSV;
# no field of these holds a comma).
attempts() {
  rm -rf "$work/export"
  "$master" export --db "$1" --out "$work/export" >/dev/null
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
    { print $col["job"], $col["attempt"], $col["worker"], $col["result"], $col["ended_at"] }' \
    "$work/export/attempts.csv"
}

# Nothing counted twice: every job of database $1 is done, by exactly one attempt that ended ok.
expect_each_game_once() {
  local db=$1 doubled jobs done_jobs
  attempts "$db" >"$work/attempts.txt"
  doubled=$(awk '$4 == "ok" { n[$1]++ } END { for (j in n) if (n[j] > 1) c++; print c + 0 }' "$work/attempts.txt")
  [ "$doubled" = 0 ] || fail "$doubled games of $db have more than one result that counted"
  jobs=$(awk -F, 'NR > 1' "$work/export/jobs.csv" | wc -l)
  done_jobs=$(awk '$4 == "ok" { n[$1] = 1 } END { print length(n) }' "$work/attempts.txt")
  [ "$jobs" = "$done_jobs" ] || fail "$db: $done_jobs of $jobs games have a result"
}

case "$case_name" in
  run)
    db=$work/run.db
    job=$(submit 3 DCA_DB="$db")
    say "job $job submitted on three nodes"
    wait_gone "$job" 240
    expect_completed "$job"
    expect_in_output "$job" "on 3 node(s): dca-n[1-3]"
    # The workers reach the master at its node's address, with keys from the shared directory.
    expect_in_output "$job" "--bind tcp://*:$port --keys $work/keys"
    expect_in_output "$job" "--connect tcp://10.99.30.1:$port --slots 32 --keys $work/keys"
    grep -qx "host dca-n1" "$db.lock" || fail "the master did not run on dca-n1: $db.lock says $(cat "$db.lock")"
    same_as_reference "$db" run
    # status: three workers on three hosts.
    "$master" status --db "$db" >"$work/status.txt"
    hosts=$("$master" workers --db "$db" --format csv | tail -n +2 | cut -d, -f1 | sed 's/:.*//' | sort -u | tr '\n' ' ')
    [ "$hosts" = "dca-n1 dca-n2 dca-n3 " ] || fail "the run's workers are on '$hosts', not dca-n1 dca-n2 dca-n3"
    for n in dca-n1 dca-n2 dca-n3; do
      grep -q "$n:" "$work/status.txt" || fail "status does not list a worker on $n: $(cat "$work/status.txt")"
    done
    grep -q "link      tcp://0.0.0.0:$port (CURVE: only workers with an authorized key can join)" "$work/status.txt" ||
      fail "the link was not TCP with CURVE keys: $(grep link "$work/status.txt")"
    # Every attempt names its node, and every node played.
    expect_each_game_once "$db"
    bad=$(awk '$3 !~ /^dca-n[123]:[0-9]+$/' "$work/attempts.txt" | head -n 3)
    [ -z "$bad" ] || fail "attempts that name no node of the cluster: $bad"
    per_node=$(awk '$4 == "ok" { split($3, w, ":"); n[w[1]]++ } END { for (h in n) printf "%s %d, ", h, n[h] }' "$work/attempts.txt")
    [ "$(awk '{ split($3, w, ":"); print w[1] }' "$work/attempts.txt" | sort -u | wc -l)" = 3 ] ||
      fail "not every node played: $per_node"
    say "passed: per-test table identical to the reference; games per node: $per_node"
    ;;

  node-loss)
    db=$work/node-loss.db
    job=$(submit 3 DCA_DB="$db")
    say "job $job submitted on three nodes"
    wait_playing "$db" 3 3
    killed_ms=$(now_ms)
    "$cluster" --nodes 3 --kill-node dca-n3 >/dev/null
    say "killed dca-n3 with $(tests_in "$db") tests stored"
    # Slurm notices the silence and marks the node down; the job goes on.
    down_ms=""
    for _ in $(seq 240); do
      case "$(node_state dca-n3)" in down*) down_ms=$(now_ms) && break ;; esac
      sleep 0.25
    done
    [ -n "$down_ms" ] || fail "Slurm did not mark dca-n3 down within 60 s (state $(node_state dca-n3))"
    if [ "$(field "$job" JobState)" != RUNNING ] || [ "$(tests_in "$db")" -ge "$(($(wc -l <"$work/reference.csv") - 1))" ]; then
      fail "the run was no longer playing when Slurm marked dca-n3 down (job $job $(field "$job" JobState))"
    fi
    say "Slurm marked dca-n3 down after $(((down_ms - killed_ms) / 1000)) s; job $job is $(field "$job" JobState)"
    wait_gone "$job" 240
    expect_completed "$job"
    [ "$(field "$job" NodeList)" = "dca-n[1-2]" ] ||
      fail "job $job ended on $(field "$job" NodeList), not on the two nodes left"
    same_as_reference "$db" node-loss
    expect_each_game_once "$db"
    # dca-n3's leases that were out went back to the queue (lost) within the liveness, counted
    # from the kill, and another node played them.
    lost=$(awk '$4 == "lost" && $3 ~ /^dca-n3:/' "$work/attempts.txt" | wc -l)
    [ "$lost" -gt 0 ] || fail "no lease of dca-n3 was out when it died (the kill came too late)"
    latest=$(awk '$4 == "lost" && $3 ~ /^dca-n3:/ { print $5 }' "$work/attempts.txt" | sort | tail -n 1)
    latest_ms=$(($(date -d "$latest" +%s%3N)))
    detect_ms=$((latest_ms - killed_ms))
    [ "$detect_ms" -le $(((liveness_s + 3) * 1000)) ] ||
      fail "dca-n3's leases went back $detect_ms ms after the kill, more than the liveness of $liveness_s s (+3 s)"
    later=$(awk -v ms="$killed_ms" '$3 ~ /^dca-n3:/ && $4 == "ok"' "$work/attempts.txt" | wc -l)
    say "dca-n3's $lost leases back $detect_ms ms after the kill; $later results of dca-n3 counted, no game counted twice"
    # The node comes back and the next job uses it: a finished run, submitted again, starts its
    # workers on all three nodes.
    "$cluster" --nodes 3 --start-node dca-n3 >/dev/null
    wait_idle
    again=$(submit 3 DCA_DB="$db")
    wait_gone "$again" 120
    expect_completed "$again"
    expect_in_output "$again" "on 3 node(s): dca-n[1-3]"
    expect_in_output "$again" "run already finished"
    say "passed: detect $((detect_ms)) ms (Slurm: $(((down_ms - killed_ms) / 1000)) s), games lost 0, played twice 0; dca-n3 back in job $again"
    ;;

  master-loss)
    db=$work/master-loss.db
    # --nodes=2-3: a job requeued after its first node died may start on the two left. The
    # workers left give up on the dead master after 15 s, and requeue the job once Slurm has
    # marked its node down.
    job=$(submit 2-3 DCA_DB="$db" DCA_ON_TIME_LIMIT=requeue DCA_CONNECT_TIMEOUT_S=15)
    say "job $job submitted on two to three nodes"
    wait_playing "$db" 3 3
    [ "$(field "$job" NodeList)" = "dca-n[1-3]" ] || fail "job $job runs on $(field "$job" NodeList), not dca-n[1-3]"
    killed_ms=$(now_ms)
    stored=$(tests_in "$db")
    "$cluster" --nodes 3 --kill-node dca-n1 >/dev/null
    say "killed dca-n1, the master's node, with $stored tests stored"
    for _ in $(seq 360); do
      [ "$(field "$job" Restarts)" -ge 1 ] && [ "$(field "$job" JobState)" = RUNNING ] && break
      sleep 0.5
    done
    [ "$(field "$job" Restarts)" -ge 1 ] || fail "job $job was not requeued (state $(field "$job" JobState))"
    restart_s=$((($(now_ms) - killed_ms) / 1000))
    say "job $job running again on $(field "$job" NodeList) $restart_s s after the kill"
    wait_gone "$job" 240
    expect_completed "$job"
    [ "$(field "$job" Restarts)" = 1 ] || fail "job $job was requeued $(field "$job" Restarts) times, not once"
    [ "$(field "$job" NodeList)" = "dca-n[2-3]" ] ||
      fail "the requeued job $job ran on $(field "$job" NodeList), not dca-n[2-3]"
    expect_in_output "$job" "the master's node dca-n1 is down: requeueing job $job, which resumes from the database"
    expect_in_output "$job" "(number 2 of this chain)"
    expect_in_output "$job" "resuming"
    expect_in_output "$job" "--connect tcp://10.99.30.2:$port"
    grep -qx "host dca-n2" "$db.lock" || fail "the second master did not run on dca-n2: $(cat "$db.lock")"
    same_as_reference "$db" master-loss
    expect_each_game_once "$db"
    "$cluster" --nodes 3 --start-node dca-n1 >/dev/null
    say "passed: requeued and running again after $restart_s s, resumed from $stored+ tests, reference table"
    ;;

  unreachable)
    db=$work/unreachable.db
    # A second address of dca-n1 that dca-n3 has no route to; dca-n1 and dca-n2 reach it.
    unreachable_address=10.99.30.101
    added_address=yes
    ip -n dca-n1 addr add "$unreachable_address/24" dev eth0
    ip -n dca-n3 route add unreachable "$unreachable_address/32"
    job=$(submit 3 DCA_DB="$db" DCA_MASTER_HOST="$unreachable_address" DCA_CONNECT_TIMEOUT_S=10)
    say "job $job submitted, its workers told to connect to $unreachable_address"
    wait_gone "$job" 240
    expect_completed "$job"
    expect_in_output "$job" "cannot reach the master at address $unreachable_address port $port (tcp://$unreachable_address:$port) from dca-n3: no answer in 10 s"
    expect_in_output "$job" "srun: error: dca-n3: task 2: Exited with exit code 4"
    same_as_reference "$db" unreachable
    hosts=$("$master" workers --db "$db" --format csv | tail -n +2 | cut -d, -f1 | sed 's/:.*//' | sort -u | tr '\n' ' ')
    [ "$hosts" = "dca-n1 dca-n2 " ] || fail "the run's workers are on '$hosts', not dca-n1 dca-n2"
    say "passed: dca-n3's worker named $unreachable_address port $port and exited; the run ended on dca-n1 and dca-n2"
    ;;

  charliecloud)
    # The image as a directory, as a user would unpack it into their home: converted once per
    # image id (by root, who holds the podman storage; an older conversion goes) and given to
    # the user.
    image_id=$(podman image inspect --format '{{.Id}}' "$image" | cut -c1-12)
    ch_image=$(dirname "$work")/charliecloud-$image_id
    if [ ! -x "$ch_image/usr/local/bin/dca-worker" ]; then
      rm -rf "$(dirname "$work")"/charliecloud-*
      ch-convert -i podman "$image" "$ch_image" >"$work/ch-convert.log" 2>&1 ||
        fail "ch-convert of $image failed: $(tail -n 5 "$work/ch-convert.log")"
    fi
    chown -R nobody:nogroup "$ch_image" "$work"
    db=$work/charliecloud.db
    # As nobody (sbatch --uid, which root may use): its HOME and USER are set, ch-run needs them.
    job=$(cd "$work" && env DCA_CONFIG="$config" DCA_CONTAINER="ch-run $ch_image" DCA_SLOTS=32 \
      DCA_PORT="$port" DCA_KEYS="$work/keys" DCA_DB="$db" USER=nobody HOME="$work" \
      sbatch --parsable --uid=nobody --gid=nogroup --nodes=3 --job-name="$name" --time=10 \
      --output="$work/slurm-%j.out" "$script")
    say "job $job submitted as nobody, master and workers through ch-run $ch_image"
    wait_gone "$job" 240
    expect_completed "$job"
    expect_in_output "$job" "master: ch-run --cd $work"
    expect_in_output "$job" "$ch_image -- dca-master run --config $config"
    expect_in_output "$job" "$ch_image -- dca-worker --connect tcp://10.99.30.1:$port"
    [ "$(stat -c %U "$db")" = nobody ] || fail "$db belongs to $(stat -c %U "$db"), not to the job's user nobody"
    [ "$(stat -c %U "$work/keys")" = nobody ] || fail "the keys were not made by nobody"
    grep -qx "host dca-n1" "$db.lock" || fail "the master did not run on dca-n1: $(cat "$db.lock")"
    same_as_reference "$db" charliecloud
    hosts=$("$master" workers --db "$db" --format csv | tail -n +2 | cut -d, -f1 | sed 's/:.*//' | sort -u | tr '\n' ' ')
    [ "$hosts" = "dca-n1 dca-n2 dca-n3 " ] || fail "the run's workers are on '$hosts', not dca-n1 dca-n2 dca-n3"
    say "passed: as nobody through ch-run on three nodes, the table of the reference"
    ;;
esac
