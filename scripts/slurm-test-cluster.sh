#!/usr/bin/env bash
# Sets up (or stops) a one-node Slurm cluster on this machine for tests/slurm, from Debian's
# packages: munge, slurmctld, slurmd, slurm-client. Idempotent: when the cluster is already up
# with this configuration it only checks that the node is idle (well under a second); with the
# packages installed and no daemon running it takes about 2 s (plus apt-get when they are missing).
#
#   scripts/slurm-test-cluster.sh          install what is missing, configure, start, wait idle
#   scripts/slurm-test-cluster.sh --stop   stop the daemons this script started
#
# Needs root (it writes /etc/slurm/slurm.conf and runs the daemons as root). The daemons are
# started directly, not through systemd (CI and containers have none). The configuration is for
# a test machine only: SlurmUser=root, everything on 127.0.0.1, no cgroups (they fail in this
# sandbox, so proctrack/linuxproc and task/none: no limits are enforced), no accounting.
#
# Exit codes: 0 the cluster is up and its node idle; 1 it could not be set up (the message
# says why; tests/slurm then skips with that reason).
set -euo pipefail

conf=/etc/slurm/slurm.conf
marker="# Written by dca scripts/slurm-test-cluster.sh"
ctld_pid=/run/slurmctld.pid
slurmd_pid=/run/slurmd.pid
log_dir=/var/log/slurm

die() {
  echo "slurm-test-cluster: $*" >&2
  exit 1
}
say() { echo "slurm-test-cluster: $*"; }

[ "$(id -u)" -eq 0 ] || die "must run as root (it writes $conf and starts the Slurm daemons)"

# Stops a daemon by the pid in its pid file: only what this script started, never by name.
stop_by_pidfile() {
  local file=$1 pid
  [ -s "$file" ] || return 0
  pid=$(cat "$file")
  if kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 50); do
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.1
    done
  fi
  rm -f "$file"
}

if [ "${1:-}" = "--stop" ]; then
  if [ -f "$conf" ] && ! grep -qF "$marker" "$conf"; then
    die "$conf was not written by this script; not stopping anything"
  fi
  # Cancel what is left so that no test job outlives the cluster.
  scancel --full --quiet --state=PENDING 2>/dev/null || true
  scancel --full --quiet 2>/dev/null || true
  stop_by_pidfile "$slurmd_pid"
  stop_by_pidfile "$ctld_pid"
  say "stopped slurmd and slurmctld (munged keeps running)"
  exit 0
fi

# 1. Packages. --no-install-recommends keeps out mailutils, a second MTA and the like.
packages=(munge slurmctld slurmd slurm-client)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  command -v apt-get >/dev/null || die "missing packages ${missing[*]} and no apt-get to install them"
  say "installing: ${missing[*]}"
  apt-get update -qq || die "apt-get update failed"
  # The packages' postinst scripts try to start their services; on a machine without systemd
  # policy-rc.d refuses that, which is fine: the daemons are started below.
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" \
    >/dev/null || die "apt-get install ${missing[*]} failed"
fi

# 2. munge: Slurm authenticates every message with it. The package makes the key; a machine
# that lost it gets a new one (one node: no other machine needs the same key).
if [ ! -s /etc/munge/munge.key ]; then
  runuser -u munge -- mungekey --create --keyfile=/etc/munge/munge.key ||
    die "could not create /etc/munge/munge.key"
fi
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
chmod 0755 /run/munge
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  say "starting munged"
  # munged refuses to run as root; it daemonizes itself.
  runuser -u munge -- /usr/sbin/munged || die "munged did not start (see /var/log/munge/munged.log)"
  for _ in $(seq 50); do
    munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break
    sleep 0.1
  done
  munge -n | unmunge >/dev/null 2>&1 || die "munge does not answer (see /var/log/munge/munged.log)"
fi

# 3. slurm.conf for this host. `slurmd -C` prints the node's real CPUs, sockets, cores, threads
# and memory; a node line that claims more than that would be drained.
node_line=$(slurmd -C | head -n 1)
case "$node_line" in
  NodeName=*) ;;
  *) die "slurmd -C printed no node line: $node_line" ;;
esac
node=$(sed -E 's/^NodeName=([^ ]+).*/\1/' <<<"$node_line")
[ -n "$node" ] || die "no node name in: $node_line"

if [ -f "$conf" ] && ! grep -qF "$marker" "$conf"; then
  die "$conf exists and was not written by this script; not overwriting a real cluster's config"
fi
mkdir -p /etc/slurm /var/lib/slurm/slurmctld /var/lib/slurm/slurmd "$log_dir"
new_conf=$(
  cat <<EOF
$marker: a one-node test cluster, not for production.
ClusterName=dcatest
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# A requeued job may start again only after cred_expire seconds (default 120); 10 s keeps the
# requeue test short.
AuthInfo=cred_expire=10
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmdSpoolDir=/var/lib/slurm/slurmd
SlurmctldPidFile=$ctld_pid
SlurmdPidFile=$slurmd_pid
SlurmctldLogFile=$log_dir/slurmctld.log
SlurmdLogFile=$log_dir/slurmd.log
# cgroups do not work here: track processes by parent pid, bind nothing.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
# Start a submitted job at once instead of every few seconds, and look at the queue every
# second (not every 60 s), so that a requeued job starts as soon as it may.
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0,sched_interval=1,bf_interval=1
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
# No mail on this machine; the default /bin/mail is missing.
MailProg=/bin/true
ReturnToService=2
KillWait=10
# Finished jobs stay visible to scontrol for 10 minutes (there is no sacct).
MinJobAge=600
$node_line NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
)

running() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

if [ ! -f "$conf" ] || [ "$(cat "$conf")" != "$new_conf" ]; then
  # A changed config needs fresh daemons (only those this script started, by pid file).
  stop_by_pidfile "$slurmd_pid"
  stop_by_pidfile "$ctld_pid"
  printf '%s\n' "$new_conf" >"$conf"
  say "wrote $conf for node $node"
fi

# 4. Daemons, started directly. -c: a cold start without old job state, so a test cluster
# never resumes jobs from a previous machine life.
if ! running "$ctld_pid"; then
  say "starting slurmctld"
  slurmctld -c || die "slurmctld did not start (see $log_dir/slurmctld.log)"
fi
for _ in $(seq 100); do
  scontrol ping 2>/dev/null | grep -q "is UP" && break
  sleep 0.1
done
scontrol ping 2>/dev/null | grep -q "is UP" || die "slurmctld does not answer (see $log_dir/slurmctld.log)"
if ! running "$slurmd_pid"; then
  say "starting slurmd"
  slurmd || die "slurmd did not start (see $log_dir/slurmd.log)"
fi

# 5. Wait until the node is idle (it registers within a few seconds), or busy with jobs when
# the cluster was up already. A node left down or drained by an earlier life of the daemons is
# resumed.
state=""
deadline=$((SECONDS + 30))
while [ "$SECONDS" -lt "$deadline" ]; do
  state=$(sinfo -h -n "$node" -o %t 2>/dev/null | head -n 1 || true)
  case "$state" in
    idle | mix | alloc | comp) break ;;
    down* | drain* | drng*) scontrol update nodename="$node" state=resume 2>/dev/null || true ;;
  esac
  sleep 0.1
done
case "$state" in
  idle | mix | alloc | comp) ;;
  *) die "node $node is '${state:-unknown}' after 30 s, not idle (see $log_dir/slurmd.log)" ;;
esac
say "ready: node $node $state ($(sinfo -h -n "$node" -o '%c CPUs'), partition debug)"
