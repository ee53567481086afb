#!/usr/bin/env bash
# dca on Slurm: one DCA search per job chain (docs/slurm.md).
#
#   sbatch slurm/dca.sbatch                         submit (from the directory the paths are relative to)
#   DCA_CONFIG=exp.json DCA_DB=runs/exp.db sbatch slurm/dca.sbatch     the same, other run
#   DCA_SERVE=8080 sbatch slurm/dca.sbatch          and a live dashboard (prints the ssh tunnel)
#
# The master runs on the first node of the allocation (where this script runs); srun starts one
# dca-worker on every node, the master's too. Before the time limit Slurm sends USR1
# (--signal below); the master then stops cleanly (every finished game is in the database) and
# the job requeues itself or submits its successor, which resumes from the database. When the
# search has ended the job ends and nothing is resubmitted; submitting a finished run again
# prints "run already finished" and exits 0.
#
# Edit only the #SBATCH lines and the variables of the next block (or set the DCA_* variables
# in the environment of sbatch, which passes them on).
#
#SBATCH --job-name=dca
#SBATCH --nodes=1
# Whole nodes. Not --ntasks-per-node=1: with it a job that asks for a range (--nodes=2-8, so
# that a requeued job can start on fewer nodes) is given only the smallest number; the workers'
# srun below asks for one task per node itself.
#SBATCH --exclusive
#SBATCH --time=1-00:00:00
# USR1 to this batch shell (B:) 300 s before the limit; Slurm may send it up to 60 s earlier.
# The margin must cover stopping the master, the workers and copying the database back.
#SBATCH --signal=B:USR1@300
# Allows `scontrol requeue` (DCA_ON_TIME_LIMIT=requeue) and a requeue after a node failure.
#SBATCH --requeue
# A requeued job keeps its id: append to its output instead of overwriting it.
#SBATCH --open-mode=append
# A node that fails (not the first) must not end the job: the master gives that node's games to
# the other workers, which play on. Without it Slurm kills the whole job (docs/slurm.md).
#SBATCH --no-kill

set -euo pipefail

# ---------------------------------------------------------------------------------------------
# The experiment. Relative paths are relative to the directory sbatch was run from.
: "${DCA_CONFIG:=configs/demo.json}"   # experiment config (docs/configuration.md)
: "${DCA_DB:=runs/demo.db}"            # run database: on a local or POSIX-locking file system, not NFS (below)
: "${DCA_PORT:=5555}"                  # TCP port of the master on its node; "auto": 20000 + job id % 20000
: "${DCA_SLOTS:=}"                     # games at once per node; empty: the worker's default (its CPUs / cores_per_game)
: "${DCA_ON_TIME_LIMIT:=resubmit}"     # before the limit: resubmit (sbatch a successor), requeue (scontrol requeue) or stop
# The database on NFS or another network file system is refused. yes: keep the file at DCA_DB
# (it may be on NFS then) and run on a copy in node-local storage (DCA_LOCAL_DIR), copied back
# when the master has stopped.
: "${DCA_DB_STAGE:=no}"
: "${DCA_LOCAL_DIR:=${TMPDIR:-/tmp}}"  # node-local directory for DCA_DB_STAGE=yes
# Across nodes the link is encrypted and authenticated with CURVE keys from this directory; it
# must be visible on every node (e.g. in your home) and is made once (mode 0700) if missing.
: "${DCA_KEYS:=${HOME:-.}/.dca/keys}"
: "${DCA_INSECURE:=no}"                # yes: no keys across nodes (anyone reaching the port can send results)
# auto: loopback on one node, the network on several; network: always the network, e.g. for
# workers started outside this job (dca-worker --connect tcp://NODE:PORT --keys DCA_KEYS).
: "${DCA_LINK:=auto}"
: "${DCA_BIN:=}"                       # dca-master and dca-worker: a directory holding both, or a build tree; empty: PATH, then ./build
# Run dca-master and dca-worker inside a container image instead (then DCA_BIN is not used): a
# command that runs a program in the image, ending in the image, e.g. "podman run IMAGE" or
# "apptainer exec dca-worker.sif". The directories the job uses are bound in (below).
: "${DCA_CONTAINER:=}"
: "${DCA_MAX_JOBS:=100}"               # a chain stops after this many jobs (a guard against a loop)
: "${DCA_WORKER_GRACE:=30}"            # seconds the workers get to end after the master stopped
# Seconds a worker tries to reach the master before it exits naming the address and port (a
# node that cannot reach the master's). It must cover the master's start, lock wait included.
: "${DCA_CONNECT_TIMEOUT_S:=}"          # empty: DCA_LOCK_WAIT_S + 300
# Seconds the master lets games in progress end after the time-limit signal, leasing nothing
# more, before it stops (0: abandon them at once). Empty: half of the --signal margin above.
: "${DCA_DRAIN_S:=}"
# Seconds a master waits for the lock of a predecessor on the same database that is still
# stopping (a requeued or resubmitted job that starts early); past it the job fails.
: "${DCA_LOCK_WAIT_S:=120}"
: "${DCA_SERVE:=}"                      # a port: dca-master serve on 127.0.0.1:PORT of the master's node
: "${DCA_SERVE_TOKEN:=${HOME:-.}/.dca/serve.token}" # the dashboard's token (made 0600 if missing)
# ---------------------------------------------------------------------------------------------

log() { echo "[dca.sbatch $(date +%H:%M:%S)] $*"; }
die() {
  echo "[dca.sbatch $(date +%H:%M:%S)] error: $*" >&2
  exit 2
}

[ -n "${SLURM_JOB_ID:-}" ] || die "submit this script with sbatch (it needs a Slurm allocation)"
case "$DCA_ON_TIME_LIMIT" in
  resubmit | requeue | stop) ;;
  *) die "DCA_ON_TIME_LIMIT must be resubmit, requeue or stop, not '$DCA_ON_TIME_LIMIT'" ;;
esac
case "$DCA_LINK" in
  auto | network) ;;
  *) die "DCA_LINK must be auto or network, not '$DCA_LINK'" ;;
esac
case "$DCA_INSECURE" in
  yes | no) ;;
  *) die "DCA_INSECURE must be yes or no, not '$DCA_INSECURE'" ;;
esac
case "$DCA_SERVE" in
  "") ;;
  *[!0-9]*) die "DCA_SERVE must be a port number (or empty for no dashboard), not '$DCA_SERVE'" ;;
esac
container=()
if [ -n "$DCA_CONTAINER" ]; then
  read -ra container <<<"$DCA_CONTAINER"
  # ch-run takes the image as its first argument; the others a subcommand first.
  words=3
  case "$(basename -- "${container[0]}")" in
    podman | docker | apptainer | singularity) ;;
    ch-run) words=2 ;;
    *) die "DCA_CONTAINER must start with podman, docker, apptainer, singularity or ch-run, not '${container[0]}'" ;;
  esac
  [ ${#container[@]} -ge "$words" ] ||
    die "DCA_CONTAINER must end in the image, e.g. \"podman run IMAGE\", \"apptainer exec dca.sif\" or \"ch-run DIR\", not '$DCA_CONTAINER'"
fi
case "$DCA_DRAIN_S" in
  *[!0-9]*) die "DCA_DRAIN_S must be whole seconds, not '$DCA_DRAIN_S'" ;;
esac
case "$DCA_LOCK_WAIT_S" in
  "" | *[!0-9]*) die "DCA_LOCK_WAIT_S must be whole seconds, not '$DCA_LOCK_WAIT_S'" ;;
esac
case "$DCA_CONNECT_TIMEOUT_S" in
  "") DCA_CONNECT_TIMEOUT_S=$((DCA_LOCK_WAIT_S + 300)) ;;
  0 | *[!0-9]*) die "DCA_CONNECT_TIMEOUT_S must be whole seconds above 0, not '$DCA_CONNECT_TIMEOUT_S'" ;;
esac

workdir=$PWD
# Which job of the chain this is: DCA_JOB_INDEX counts resubmissions, SLURM_RESTART_COUNT requeues.
job_index=$((${DCA_JOB_INDEX:-1} + ${SLURM_RESTART_COUNT:-0}))
nodes=${SLURM_JOB_NUM_NODES:-1}
master_node=${SLURMD_NODENAME:-$(hostname -s)}
log "job $SLURM_JOB_ID (number $job_index of this chain) on $nodes node(s): ${SLURM_JOB_NODELIST:-$master_node};" \
  "before the time limit: $DCA_ON_TIME_LIMIT"

# Per-job scratch on this node (made once the checks below have passed): the master's
# standard output, the staged database.
scratch="$DCA_LOCAL_DIR/dca-$SLURM_JOB_ID"
make_scratch() {
  mkdir -p -- "$scratch"
  chmod 0700 -- "$scratch"
}

# Whatever ends this script, no process of it stays behind. A staged copy the master never
# wrote to goes; one it wrote to and that was not copied back stays (it is the newest).
master_started=no
master_pid=""
worker_pid=""
tail_pid=""
serve_pid=""
run_db=""
# shellcheck disable=SC2317  # called by the trap
cleanup() {
  for pid in "$master_pid" "$worker_pid" "$tail_pid" "$serve_pid"; do
    if [ -n "$pid" ]; then kill -TERM "$pid" 2>/dev/null || true; fi
  done
  # The mount point ch-run needed for this job's scratch directory (dca_cmd), empty.
  if [ "$(basename -- "${container[0]:-}")" = ch-run ]; then rmdir -- "${container[-1]}$scratch" 2>/dev/null || true; fi
  if [ "$master_started" = no ]; then
    rm -rf -- "$scratch"
  elif [ "$DCA_DB_STAGE" = yes ] && [ -e "$run_db" ]; then
    log "the staged database was not copied back: it is $run_db on $master_node"
  fi
}
trap cleanup EXIT

# --- binaries: the same path must exist on every node (a shared file system or an install).
find_binary() {
  local name=$1 sub=$2
  if [ -n "$DCA_BIN" ]; then
    if [ -x "$DCA_BIN/$name" ]; then
      realpath "$DCA_BIN/$name"
    elif [ -x "$DCA_BIN/$sub/$name" ]; then
      realpath "$DCA_BIN/$sub/$name"
    else
      die "DCA_BIN=$DCA_BIN holds no executable $name (nor $sub/$name)"
    fi
  elif command -v "$name" >/dev/null; then
    command -v "$name"
  elif [ -x "build/$sub/$name" ]; then
    realpath "build/$sub/$name"
  else
    die "cannot find $name: set DCA_BIN, put it on PATH or build dca into build/"
  fi
}
if [ ${#container[@]} -eq 0 ]; then
  master_bin=$(find_binary dca-master master)
  worker_bin=$(find_binary dca-worker worker)
fi

# Sets the array `cmd` to the command that runs $1 (dca-master or dca-worker): the binary found
# above, or the one in the DCA_CONTAINER image. There the submit directory (the working
# directory) and the directories $2... are bound at their own paths, so that every path means
# what it means outside. podman and docker also get the host's network (the workers reach the
# master as without a container), the job's user (files in the bound directories stay yours)
# and no entry point (the image's would run before the command).
dca_cmd() {
  local name=$1 engine options=() seen=" " dir
  shift
  if [ ${#container[@]} -eq 0 ]; then
    if [ "$name" = dca-master ]; then cmd=("$master_bin"); else cmd=("$worker_bin"); fi
    return 0
  fi
  engine=$(basename -- "${container[0]}")
  case "$engine" in
    podman | docker)
      options=(--rm --entrypoint= --workdir "$workdir")
      # Unless DCA_CONTAINER names a network itself (podman refuses two).
      if [[ " ${container[*]} " != *" --net"* ]]; then options+=(--network=host); fi
      if [ "$engine" = podman ] && [ "$(id -u)" -ne 0 ]; then
        options+=(--userns=keep-id) # rootless podman: your uid inside is your uid outside
      else
        options+=(--user "$(id -u):$(id -g)")
      fi
      ;;
    ch-run) options=(--cd "$workdir") ;;
    *) options=(--pwd "$workdir") ;;
  esac
  for dir in "$workdir" "$@"; do
    if [[ "$seen" == *" $dir "* ]]; then continue; fi
    seen+="$dir "
    case "$engine" in
      podman | docker) options+=(--volume "$dir:$dir") ;;
      ch-run)
        # ch-run mounts only on a directory the image has, and its images are read-only: in an
        # image directory you may write, the mount points are made here (empty directories).
        if [ -d "${container[-1]}" ] && [ -w "${container[-1]}" ]; then mkdir -p -- "${container[-1]}$dir"; fi
        options+=(--bind "$dir")
        ;;
      *) options+=(--bind "$dir") ;;
    esac
  done
  if [ "$engine" = ch-run ]; then
    cmd=("${container[@]:0:${#container[@]}-1}" "${options[@]}" "${container[-1]}" -- "$name")
  else
    cmd=("${container[@]:0:${#container[@]}-1}" "${options[@]}" "${container[-1]}" "$name")
  fi
}

[ -f "$DCA_CONFIG" ] || die "config $DCA_CONFIG not found (relative to $workdir)"
config=$(realpath "$DCA_CONFIG")

# --- the database. SQLite in WAL mode relies on POSIX byte-range locks and on a shared-memory
# index (the -shm file) that every process using the database maps. On NFS and other network
# file systems locks are unreliable and the mapping is not shared between hosts, so a query
# from another machine can read a torn state or corrupt the file. Hence a local (or a
# POSIX-locking parallel) file system, or DCA_DB_STAGE=yes.
db_dir=$(dirname -- "$DCA_DB")
mkdir -p -- "$db_dir"
db=$(realpath -- "$db_dir")/$(basename -- "$DCA_DB")

network_fs() {
  case "$(stat -f -c %T "$1")" in
    nfs | nfs4 | cifs | smb | smb2 | smbfs | afs | 9p | v9fs | ceph | coda | ncpfs | fuse.sshfs) return 0 ;;
    *) return 1 ;;
  esac
}

run_db=$db
case "$DCA_DB_STAGE" in
  no)
    if network_fs "$db_dir"; then
      die "$db_dir is on $(stat -f -c %T "$db_dir"): SQLite's WAL mode needs POSIX locks and a" \
        "shared-memory index that network file systems do not provide, so the run database" \
        "could be corrupted. Put DCA_DB on a local or POSIX-locking file system, or set" \
        "DCA_DB_STAGE=yes to run on a node-local copy that is copied back at the end."
    fi
    ;;
  yes)
    [ -d "$DCA_LOCAL_DIR" ] || die "DCA_LOCAL_DIR=$DCA_LOCAL_DIR is not a directory"
    if network_fs "$DCA_LOCAL_DIR"; then
      die "DCA_LOCAL_DIR=$DCA_LOCAL_DIR is on $(stat -f -c %T "$DCA_LOCAL_DIR"), not node-local storage"
    fi
    make_scratch
    run_db="$scratch/$(basename -- "$db")"
    rm -f -- "$run_db" "$run_db-wal" "$run_db-shm"
    if [ -e "$db" ]; then
      cp -- "$db" "$run_db"
      # A -wal next to the kept file belongs to it (a master that was killed): take it along.
      if [ -e "$db-wal" ]; then cp -- "$db-wal" "$run_db-wal"; fi
      log "staged $db to $run_db"
    fi
    ;;
  *) die "DCA_DB_STAGE must be yes or no, not '$DCA_DB_STAGE'" ;;
esac

# Copies the staged database back, so that the kept file is always a whole database: a stale
# -wal goes first (it must never meet a newer main file), the main file arrives by rename.
copy_back() {
  [ "$DCA_DB_STAGE" = yes ] && [ -e "$run_db" ] || return 0
  rm -f -- "$db-wal" "$db-shm"
  cp -- "$run_db" "$db.dca-copy"
  mv -f -- "$db.dca-copy" "$db"
  if [ -e "$run_db-wal" ]; then
    cp -- "$run_db-wal" "$db-wal.dca-copy"
    mv -f -- "$db-wal.dca-copy" "$db-wal"
  fi
  log "copied the database back to $db"
}

# --- the link. One node: an ipc socket in this job's scratch directory (mode 0700), which no
# other user of the node can connect to (TCP on loopback, every user can). Several (or
# DCA_LINK=network): every interface, with CURVE keys unless DCA_INSECURE=yes.
if [ "$DCA_PORT" = auto ]; then
  DCA_PORT=$((20000 + SLURM_JOB_ID % 20000))
fi
key_args=()
link_dirs=()
if [ "$nodes" -eq 1 ] && [ "$DCA_LINK" = auto ]; then
  bind="ipc://$scratch/broker"
  connect="$bind"
  link_dirs=("$scratch")
else
  # The address Slurm itself reaches the master's node by; DCA_MASTER_HOST overrides it.
  master_host=${DCA_MASTER_HOST:-$(scontrol show node "$master_node" -o | sed -nE 's/.*NodeAddr=([^ ]+).*/\1/p')}
  master_host=${master_host:-$master_node}
  bind="tcp://*:$DCA_PORT"
  connect="tcp://$master_host:$DCA_PORT"
  if [ "$DCA_INSECURE" = yes ]; then
    key_args=(--insecure)
    log "warning: DCA_INSECURE=yes: anyone who can reach port $DCA_PORT (every user of every" \
      "node, too) can join the run and send it results"
  else
    if [ ! -d "$DCA_KEYS" ]; then
      mkdir -p -- "$(dirname -- "$DCA_KEYS")"
      dca_cmd dca-master "$(dirname -- "$DCA_KEYS")"
      "${cmd[@]}" keygen --out "$DCA_KEYS" >/dev/null
      log "made CURVE keys in $DCA_KEYS"
    fi
    [ "$(stat -c %a "$DCA_KEYS")" = 700 ] ||
      die "$DCA_KEYS holds secret keys and must be private: chmod 700 $DCA_KEYS"
    key_args=(--keys "$DCA_KEYS")
  fi
fi
slot_args=()
if [ -n "$DCA_SLOTS" ]; then slot_args=(--slots "$DCA_SLOTS"); fi

# --- stopping. The margin of the time-limit signal is read from this script's own #SBATCH
# line (Slurm runs a copy of it as $0); the drain takes half of it by default, the rest is for
# stopping the workers and copying the database back.
if [ -z "$DCA_DRAIN_S" ]; then
  margin=$(sed -nE 's/^#SBATCH[[:space:]]+--signal=[^@]*@([0-9]+).*/\1/p' "$0" | head -n 1)
  DCA_DRAIN_S=$((${margin:-300} / 2))
fi
stop_args=(--drain-s "$DCA_DRAIN_S" --lock-wait-s "$DCA_LOCK_WAIT_S")

# --- signals. Bash runs a trap only when its foreground command returns, so the master and
# the workers run in the background and this shell waits for them; `wait` returns at once when
# a trapped signal arrives.
time_limit=no # USR1: the time limit is near, continue in a new job
terminated=no # TERM/INT: scancel or the limit itself; stop, no successor
# shellcheck disable=SC2317  # called by the traps
on_signal() {
  if [ "$1" = USR1 ]; then time_limit=yes; else terminated=yes; fi
  if [ -n "$master_pid" ]; then
    log "SIG$1: stopping the master cleanly"
    kill -TERM "$master_pid" 2>/dev/null || true
  fi
}
trap 'on_signal USR1' USR1
trap 'on_signal TERM' TERM
trap 'on_signal INT' INT

# --- the master, in the background. Its standard output (one line per test, the final
# "finished" or "stopped after") goes to a file that is mirrored into the job's output, so
# that this script can tell a stopped run from a finished one.
make_scratch
master_out="$scratch/master.out"
: >"$master_out"
# The directories the master uses (and a worker, of those: the keys), for a container.
key_dirs=()
if [ "${key_args[0]:-}" = --keys ]; then key_dirs=("$DCA_KEYS"); fi
serve_dirs=()
if [ -n "$DCA_SERVE" ]; then
  serve_dirs=("$(dirname -- "$DCA_SERVE_TOKEN")")
  mkdir -p -- "${serve_dirs[0]}"
fi
dca_cmd dca-master "$(dirname -- "$config")" "$(dirname -- "$db")" "$scratch" "${key_dirs[@]}" "${serve_dirs[@]}"
log "master: ${cmd[*]} run --config $config --db $run_db --bind $bind ${key_args[*]} ${stop_args[*]}"
"${cmd[@]}" run --config "$config" --db "$run_db" --bind "$bind" "${key_args[@]}" "${stop_args[@]}" >"$master_out" &
master_pid=$!
master_started=yes
if [ "$time_limit" = yes ] || [ "$terminated" = yes ]; then kill -TERM "$master_pid"; fi
tail -n +1 -s 0.5 -f --pid="$master_pid" "$master_out" &
tail_pid=$!
if [ "$DCA_DB_STAGE" = yes ]; then
  log "watch: srun --jobid=$SLURM_JOB_ID --overlap -N1 -w $master_node ${cmd[*]} status --db $run_db"
else
  log "watch: ${cmd[*]} status --db $db"
fi

# --- the dashboard (DCA_SERVE): read-only, on loopback, so it is reached through ssh, and only
# with its token (every user of the node reaches 127.0.0.1). The token stays in
# DCA_SERVE_TOKEN (made 0600 on first use), the same for every job of the chain, and the file
# Prometheus can send (docs/serve.md). The URL printed with it goes to this job's output,
# which is therefore made private first; where that cannot be done, the token stays out of it.
if [ -n "$DCA_SERVE" ]; then
  "${cmd[@]}" serve --db "$run_db" --listen "127.0.0.1:$DCA_SERVE" --token-file "$DCA_SERVE_TOKEN" \
    >"$scratch/serve.out" 2>&1 &
  serve_pid=$!
  # serve makes a missing token file before it listens.
  for _ in $(seq 20); do
    if [ -s "$DCA_SERVE_TOKEN" ] || ! kill -0 "$serve_pid" 2>/dev/null; then break; fi
    sleep 0.5
  done
  sleep 1 # a port that is taken ends it by then
  if kill -0 "$serve_pid" 2>/dev/null && [ -s "$DCA_SERVE_TOKEN" ]; then
    job_out=$(scontrol show job "$SLURM_JOB_ID" -o 2>/dev/null | sed -nE 's/.*StdOut=([^ ]+).*/\1/p')
    query="?token=$(head -n 1 -- "$DCA_SERVE_TOKEN" || true)"
    if [ -n "$job_out" ] && [ -O "$job_out" ] && chmod go-rwx -- "$job_out"; then
      private=""
    else
      query=""
      private=" (add ?token= and the token in $DCA_SERVE_TOKEN: this output may be readable by others)"
    fi
    log "dashboard: http://127.0.0.1:$DCA_SERVE/$query on $master_node; from a laptop:" \
      "ssh -N -J ${USER:-you}@${SLURM_SUBMIT_HOST:-LOGIN-NODE} -L $DCA_SERVE:127.0.0.1:$DCA_SERVE" \
      "${USER:-you}@$master_node, then open http://localhost:$DCA_SERVE/$query$private"
  else
    log "the dashboard did not start (the run goes on without it): $(tail -n 1 "$scratch/serve.out")"
    kill -TERM "$serve_pid" 2>/dev/null || true
    serve_pid=""
  fi
fi

# --- one worker per node, all nodes. Workers wait and reconnect until the master is up; they
# leave when the master says stop. --on-term abandon: a SIGTERM reaches them only when the
# master is gone (or the job is ending), and then a game not yet started has no one to go to.
worker_key_args=()
if [ "${key_args[0]:-}" = --keys ]; then worker_key_args=("${key_args[@]}"); fi
dca_cmd dca-worker "${key_dirs[@]}" "${link_dirs[@]}"
log "workers: srun on $nodes node(s): ${cmd[*]} --connect $connect ${slot_args[*]} ${worker_key_args[*]}" \
  "--connect-timeout-s $DCA_CONNECT_TIMEOUT_S"
# Each node's task is the worker inside a small shell, for the case this script cannot handle:
# the death of its own node, the master's. Slurm 22.05 then keeps a --no-kill job running on
# the other nodes without its batch script (it removes the failed node from the job, batch host
# or not), until the time limit. The workers there lose the master and give up after
# DCA_CONNECT_TIMEOUT_S (exit code 4); the shell, once Slurm has marked the master's node down,
# does what this script would have done: requeue the job (DCA_ON_TIME_LIMIT resubmit or
# requeue; it keeps its id and resumes from the database), or cancel it (stop). A node that is
# up means the master is only unreachable from here: the worker's exit code stands.
job_out=$(scontrol show job "$SLURM_JOB_ID" -o 2>/dev/null | sed -nE 's/.*StdOut=([^ ]+).*/\1/p')
# shellcheck disable=SC2016  # expanded by the task's shell
worker_task='
master_node=$1 on_lost=$2 wait_s=$3 out=$4
shift 4
say() { echo "[dca.sbatch $(date +%H:%M:%S)] $(hostname -s): $*" | tee -a "$out" >&2 2>/dev/null; }
"$@" &
pid=$!
trap "kill -TERM $pid 2>/dev/null" TERM INT
while :; do
  if wait "$pid"; then rc=0; else rc=$?; fi
  kill -0 "$pid" 2>/dev/null || break
done
[ "$rc" -eq 4 ] || exit "$rc"
deadline=$((SECONDS + wait_s))
while :; do
  state=$(sinfo -h -n "$master_node" -o %t 2>/dev/null | head -n 1)
  case "$state" in
    down*) break ;;     # Slurm declared it dead
    *"*") ;;            # not responding: Slurm has not decided yet
    *) exit "$rc" ;;    # up: the master is only out of reach from here
  esac
  [ "$SECONDS" -lt "$deadline" ] || exit "$rc"
  sleep 2
done
restarts=$(scontrol show job -o "$SLURM_JOB_ID" 2>/dev/null | sed -nE "s/.* Restarts=([0-9]+).*/\1/p")
# Another node'"'"'s task may have requeued or cancelled the job already.
[ "$(squeue -h -j "$SLURM_JOB_ID" -o %T 2>/dev/null)" = RUNNING ] || exit "$rc"
[ "${restarts:-0}" = "${SLURM_RESTART_COUNT:-0}" ] || exit "$rc"
if [ "$on_lost" = stop ]; then
  say "the master'"'"'s node $master_node is down: cancelling job $SLURM_JOB_ID (DCA_ON_TIME_LIMIT=stop); submit again to resume"
  scancel "$SLURM_JOB_ID"
else
  say "the master'"'"'s node $master_node is down: requeueing job $SLURM_JOB_ID, which resumes from the database"
  scontrol requeue "$SLURM_JOB_ID"
fi
exit "$rc"
'
# --no-kill: the step, too, goes on without a node that failed.
srun --job-name=dca-workers --nodes="$nodes" --ntasks="$nodes" --ntasks-per-node=1 --kill-on-bad-exit=0 --no-kill \
  bash -c "$worker_task" dca-worker-task "$master_node" "$DCA_ON_TIME_LIMIT" "$DCA_CONNECT_TIMEOUT_S" "${job_out:-/dev/null}" \
  "${cmd[@]}" --connect "$connect" --connect-timeout-s "$DCA_CONNECT_TIMEOUT_S" --on-term abandon \
  "${slot_args[@]}" "${worker_key_args[@]}" &
worker_pid=$!

# Wait for the master. A `wait` returns early when a trapped signal arrives (the trap has run
# then) or when the workers end: wait again. Workers that end while the master still runs
# (all of them failed, e.g. a runner this build cannot play, exit code 3) would leave it
# waiting for games until the time limit, so it is stopped.
workers_failed=no
while kill -0 "$master_pid" 2>/dev/null; do
  if [ "$workers_failed" = no ]; then
    wait -n "$master_pid" "$worker_pid" 2>/dev/null || true
  else
    wait "$master_pid" 2>/dev/null || true
  fi
  if [ "$workers_failed" = no ] && ! kill -0 "$worker_pid" 2>/dev/null; then
    # After a finished search the master tells the workers to stop and then exits itself.
    for _ in $(seq 10); do
      kill -0 "$master_pid" 2>/dev/null || break
      sleep 0.5
    done
    if kill -0 "$master_pid" 2>/dev/null; then
      workers_failed=yes
      worker_rc=0
      wait "$worker_pid" 2>/dev/null || worker_rc=$?
      log "the workers ended (srun exit $worker_rc) while the master still runs: stopping it"
      kill -TERM "$master_pid" 2>/dev/null || true
    fi
  fi
done
master_rc=0
wait "$master_pid" || master_rc=$?
wait "$tail_pid" 2>/dev/null || true
master_pid=""
tail_pid=""
if [ -n "$serve_pid" ]; then
  kill -TERM "$serve_pid" 2>/dev/null || true
  wait "$serve_pid" 2>/dev/null || true
  serve_pid=""
fi

# The workers: those that got the master's stop are leaving; the rest (started after the
# master had gone, e.g. on a finished run) get SIGTERM, and after DCA_WORKER_GRACE seconds the
# job's end takes whatever still runs. scancel signals the step's tasks themselves; a SIGTERM
# to srun would make it kill the step.
for _ in 1 2 3 4; do
  kill -0 "$worker_pid" 2>/dev/null || break
  sleep 0.5
done
if kill -0 "$worker_pid" 2>/dev/null; then
  step=$(squeue -h -s -j "$SLURM_JOB_ID" -o '%i %j' 2>/dev/null | awk '$2 == "dca-workers" { print $1 }' | head -n 1)
  if [ -z "$step" ] || ! scancel --signal=TERM "$step" 2>/dev/null; then
    kill -TERM "$worker_pid" 2>/dev/null || true
  fi
  for _ in $(seq "$DCA_WORKER_GRACE"); do
    kill -0 "$worker_pid" 2>/dev/null || break
    sleep 1
  done
fi
if kill -0 "$worker_pid" 2>/dev/null; then
  log "workers still running after ${DCA_WORKER_GRACE}s; the end of the job stops them"
else
  wait "$worker_pid" 2>/dev/null || true
  worker_pid=""
fi

copy_back
stopped=no
if grep -q '^stopped after' "$master_out"; then stopped=yes; fi
rm -rf -- "$scratch"

if [ "$master_rc" -ne 0 ]; then
  log "the master failed (exit $master_rc); not continuing. Fix the cause, then submit again to resume."
  exit "$master_rc"
fi
if [ "$stopped" = no ]; then
  # "finished: ..." or "run already finished: ...": the search has ended.
  log "the search has ended; not continuing"
  exit 0
fi
if [ "$workers_failed" = yes ]; then
  log "the workers failed (their messages are above); not continuing. Fix the cause, then submit again to resume."
  exit 1
fi
if [ "$time_limit" != yes ]; then
  log "stopped by SIGTERM/SIGINT (scancel or the time limit); submit again to resume"
  exit 0
fi
if [ "$job_index" -ge "$DCA_MAX_JOBS" ]; then
  log "this is job $job_index of the chain, DCA_MAX_JOBS=$DCA_MAX_JOBS: not continuing; submit again to resume"
  exit 0
fi

case "$DCA_ON_TIME_LIMIT" in
  stop)
    log "stopped before the time limit; submit again to resume"
    ;;
  requeue)
    # The job goes back to the queue with the same id; Slurm lets it start again only after
    # AuthInfo=cred_expire seconds (120 by default).
    log "requeueing job $SLURM_JOB_ID"
    scontrol requeue "$SLURM_JOB_ID"
    ;;
  resubmit)
    # The successor is this same script (Slurm's copy of it, $0) with this job's node count,
    # time limit, partition and name; it starts once this job has ended (afterany). The
    # SLURM_* variables of this job must not leak into it (srun reads several of them).
    submit=(--parsable --chdir="$workdir" --dependency="afterany:$SLURM_JOB_ID"
      --nodes="$nodes" --job-name="${SLURM_JOB_NAME:-dca}")
    limit=$(squeue -h -j "$SLURM_JOB_ID" -o %l 2>/dev/null || true)
    case "$limit" in "" | UNLIMITED | NOT_SET) ;; *) submit+=(--time="$limit") ;; esac
    if [ -n "${SLURM_JOB_PARTITION:-}" ]; then submit+=(--partition="$SLURM_JOB_PARTITION"); fi
    if [ -n "${SLURM_JOB_ACCOUNT:-}" ]; then submit+=(--account="$SLURM_JOB_ACCOUNT"); fi
    if [ -n "${SLURM_JOB_QOS:-}" ]; then submit+=(--qos="$SLURM_JOB_QOS"); fi
    clean_env=()
    while IFS= read -r name; do
      if [ "$name" != SLURM_CONF ]; then clean_env+=(-u "$name"); fi
    done < <(compgen -e | grep '^SLURM_' || true)
    successor=$(env "${clean_env[@]}" DCA_JOB_INDEX=$((job_index + 1)) sbatch "${submit[@]}" "$0")
    log "submitted successor job $successor; it resumes from $db"
    ;;
esac
exit 0
