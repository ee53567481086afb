#!/usr/bin/env bash
# Sets up (or stops) a Slurm test cluster on this machine for tests/slurm, from Debian's
# packages: munge, slurmctld, slurmd, slurm-client.
#
#   scripts/slurm-test-cluster.sh                 a one-node cluster: install what is missing,
#                                                 configure, start, wait idle
#   scripts/slurm-test-cluster.sh --stop          stop the daemons this script started
#   scripts/slurm-test-cluster.sh --nodes N       a cluster of N (2..9) nodes, each a slurmd in
#                                                 its own network namespace (below)
#   scripts/slurm-test-cluster.sh --nodes N --stop               stop it and remove its network
#   scripts/slurm-test-cluster.sh --nodes N --kill-node NAME     power loss of a node
#   scripts/slurm-test-cluster.sh --nodes N --start-node NAME    bring a killed node back
#
# One node: idempotent; when the cluster is already up with this configuration it only checks
# that the node is idle (well under a second); with the packages installed and no daemon
# running it takes about 2 s (plus apt-get when they are missing).
#
# Several nodes: a second cluster, independent of the one-node one (its own slurm.conf, ports,
# state and pid files, so both can run at once). Its config is /etc/slurm-dca-nodes/slurm.conf:
# commands reach it with SLURM_CONF set to that file (the script prints the line). Node i is
# named dca-ni, a slurmd in network namespace dca-ni and its own UTS namespace (host name
# dca-ni), with address 10.99.30.i on a bridge dcabr0 that the script makes; the nodes have no
# route but to that subnet, so their traffic stays on this machine. slurmctld runs on the host
# at 10.99.30.254. Every node sees this machine's file system: any directory is the cluster's
# shared file system. Idempotent too: about 2 s from nothing once the packages are installed,
# 1.5 s when it is up. --kill-node takes the node off the bridge and SIGKILLs everything in its
# namespace (slurmd, job steps, workers) at once, as a power loss would; Slurm marks it down
# about 25 s later (SlurmdTimeout 5 s plus its pings' timeouts). --start-node starts its slurmd
# again, and the node returns to service when it registers. --stop also removes the
# namespaces and the bridge.
#
# Needs root (it writes the config and runs the daemons as root). The daemons are
# started directly, not through systemd (CI and containers have none). The configuration is for
# a test machine only: SlurmUser=root, no cgroups (they fail in this sandbox, so
# proctrack/linuxproc and task/none: no limits are enforced), no accounting.
#
# Exit codes: 0 the cluster is up and its nodes idle; 1 it could not be set up (the message
# says why; tests/slurm then skips with that reason); 2 a bad command line.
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

usage() {
  echo "usage: slurm-test-cluster.sh [--nodes N] [--stop | --kill-node NAME | --start-node NAME]" >&2
  exit 2
}
nodes=0 # 0: the one-node cluster
action=start
target=""
while [ $# -gt 0 ]; do
  case "$1" in
    --stop) action=stop ;;
    --nodes) [ $# -ge 2 ] || usage; nodes=$2; shift ;;
    --kill-node) [ $# -ge 2 ] || usage; action=kill-node; target=$2; shift ;;
    --start-node) [ $# -ge 2 ] || usage; action=start-node; target=$2; shift ;;
    *) usage ;;
  esac
  shift
done
case "$nodes" in
  0 | [2-9]) ;;
  *) echo "slurm-test-cluster: --nodes must be 2 to 9, not '$nodes'" >&2; exit 2 ;;
esac
if [ "$nodes" -eq 0 ] && [ "$action" != start ] && [ "$action" != stop ]; then
  echo "slurm-test-cluster: --$action needs --nodes N (the one-node cluster has no node to kill)" >&2
  exit 2
fi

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

if [ "$action" = stop ] && [ "$nodes" -eq 0 ]; then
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

# --- several nodes (--nodes N). Everything of this cluster is named here; --stop removes it.
mn_dir=/etc/slurm-dca-nodes
mn_conf=$mn_dir/slurm.conf
mn_marker="# Written by dca scripts/slurm-test-cluster.sh --nodes"
mn_run=/run/dca-nodes           # pid files: slurmctld.pid, slurmd-dca-nI.pid
mn_state=/var/lib/dca-nodes     # slurmctld's state, a spool directory per node
mn_log=$log_dir/dca-nodes
mn_bridge=dcabr0
mn_net=10.99.30                 # node i is .i, slurmctld .254
mn_ctld_addr=$mn_net.254
# Ports of its own, so that the one-node cluster's daemons (6817, 6818) may run beside it.
mn_ctld_port=6827
mn_slurmd_port=6828
# A node is declared dead after this many seconds without an answer (Slurm's default is 300).
mn_slurmd_timeout=5

mn_name() { echo "dca-n$1"; }
mn_index() {
  case "$1" in
    dca-n[1-9]) echo "${1#dca-n}" ;;
    *) die "no node '$1' in this cluster (its nodes are dca-n1 to dca-n$nodes)" ;;
  esac
}
mn_running() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }
mn_sinfo() { SLURM_CONF=$mn_conf sinfo "$@"; }

# Kills every process in network namespace $1 with SIGKILL, until none is left (a dying slurmd
# may still fork). All of them were started in it by this script's slurmd.
mn_kill_namespace() {
  local ns=$1 pids
  for _ in $(seq 50); do
    pids=$(ip netns pids "$ns" 2>/dev/null || true)
    [ -n "$pids" ] || return 0
    # shellcheck disable=SC2086  # one pid a word
    kill -KILL $pids 2>/dev/null || true
    sleep 0.1
  done
  die "processes left in network namespace $ns after SIGKILL: $(ip netns pids "$ns" | tr '\n' ' ')"
}

# The network of node $1: namespace, a veth pair (dcavI on the bridge, eth0 inside), address.
mn_network_up() {
  local i=$1 ns veth
  ns=$(mn_name "$i")
  veth=dcav$i
  [ -e "/run/netns/$ns" ] || ip netns add "$ns" || die "ip netns add $ns failed (network namespaces unavailable here?)"
  ip -n "$ns" link set lo up
  if ! ip link show "$veth" >/dev/null 2>&1; then
    ip link add "$veth" type veth peer name eth0 netns "$ns" || die "could not make veth pair $veth"
    ip -n "$ns" addr add "$mn_net.$i/24" dev eth0
  fi
  ip link set "$veth" master "$mn_bridge"
  ip link set "$veth" up
  ip -n "$ns" link set eth0 up
}

# Starts slurmd of node $1 in its namespaces (network; UTS for its host name), in the
# foreground of a background process, so that its pid is known.
mn_start_slurmd() {
  local i=$1 ns pidfile
  ns=$(mn_name "$i")
  pidfile=$mn_run/slurmd-$ns.pid
  mn_running "$pidfile" && return 0
  mkdir -p "$mn_state/$ns"
  # shellcheck disable=SC2016  # $1.. expand in that shell, not this one
  # nsenter, not `ip netns exec`: that mounts a new /sys, without the cgroup file system slurmd
  # reads. exec all the way down: the pid of the background process is slurmd's.
  setsid nsenter --net="/run/netns/$ns" unshare --uts sh -c \
    'hostname "$1" && exec slurmd -D -f "$2" -N "$1" >>"$3" 2>&1' sh "$ns" "$mn_conf" "$mn_log/slurmd-$ns.out" \
    </dev/null >/dev/null 2>&1 &
  echo $! >"$pidfile"
}

mn_write_conf() {
  local node_line node_lines rest new
  node_line=$(slurmd -C | head -n 1)
  case "$node_line" in
    NodeName=*) ;;
    *) die "slurmd -C printed no node line: $node_line" ;;
  esac
  # Every node claims this machine's CPUs and memory: they share them (a test cluster).
  rest=$(sed -E 's/^NodeName=[^ ]+ //; s/ UpTime=.*//' <<<"$node_line")
  node_lines=""
  for i in $(seq "$nodes"); do
    node_lines+="NodeName=$(mn_name "$i") NodeAddr=$mn_net.$i NodeHostname=$(mn_name "$i") $rest State=UNKNOWN"$'\n'
  done
  new=$(
    cat <<CONF
$mn_marker: a test cluster of $nodes nodes in network namespaces, not for production.
ClusterName=dcanodes
SlurmctldHost=$(hostname -s)($mn_ctld_addr)
SlurmctldPort=$mn_ctld_port
SlurmdPort=$mn_slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# A requeued job may start again only after cred_expire seconds (default 120).
AuthInfo=cred_expire=10
StateSaveLocation=$mn_state/slurmctld
SlurmdSpoolDir=$mn_state/%n
SlurmctldPidFile=$mn_run/slurmctld.pid
SlurmdPidFile=$mn_run/slurmd-%n.pid
SlurmctldLogFile=$mn_log/slurmctld.log
SlurmdLogFile=$mn_log/slurmd-%n.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0,sched_interval=1,bf_interval=1
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
# A node that failed is down until its slurmd registers again; then it is back in service.
ReturnToService=2
SlurmdTimeout=$mn_slurmd_timeout
KillWait=10
MinJobAge=600
${node_lines}PartitionName=debug Nodes=dca-n[1-$nodes] Default=YES MaxTime=INFINITE State=UP
CONF
  )
  if [ ! -f "$mn_conf" ] || [ "$(cat "$mn_conf")" != "$new" ]; then
    mn_stop_daemons
    mkdir -p "$mn_dir"
    printf '%s\n' "$new" >"$mn_conf"
    say "wrote $mn_conf for nodes dca-n[1-$nodes]"
  fi
}

mn_stop_daemons() {
  local pidfile ns
  if [ -f "$mn_conf" ] && mn_running "$mn_run/slurmctld.pid"; then
    SLURM_CONF=$mn_conf scancel --full --quiet 2>/dev/null || true
  fi
  for pidfile in "$mn_run"/slurmd-*.pid; do
    [ -e "$pidfile" ] || continue
    stop_by_pidfile "$pidfile"
  done
  for ns in /run/netns/dca-n[1-9]; do
    [ -e "$ns" ] || continue
    mn_kill_namespace "$(basename "$ns")"
  done
  stop_by_pidfile "$mn_run/slurmctld.pid"
}

# Waits until every node is up (idle or busy), resuming one an earlier life left down.
mn_wait_nodes() {
  local want=$1 state="" deadline=$((SECONDS + 30)) name
  while [ "$SECONDS" -lt "$deadline" ]; do
    state=$(mn_sinfo -h -N -o '%N %t' 2>/dev/null | sort -u || true)
    local up=0
    while read -r name st; do
      case "$st" in
        idle | mix | alloc | comp) up=$((up + 1)) ;;
        down* | drain* | drng*) SLURM_CONF=$mn_conf scontrol update nodename="$name" state=resume 2>/dev/null || true ;;
      esac
    done <<<"$state"
    [ "$up" -ge "$want" ] && return 0
    sleep 0.2
  done
  die "nodes not up after 30 s: $(tr '\n' ' ' <<<"$state") (see $mn_log)"
}

mn_start() {
  mkdir -p "$mn_run" "$mn_state/slurmctld" "$mn_log"
  mn_write_conf
  if ! ip link show "$mn_bridge" >/dev/null 2>&1; then
    ip link add "$mn_bridge" type bridge || die "could not make bridge $mn_bridge"
    ip addr add "$mn_ctld_addr/24" dev "$mn_bridge"
  fi
  ip link set "$mn_bridge" up
  for i in $(seq "$nodes"); do mn_network_up "$i"; done
  if ! mn_running "$mn_run/slurmctld.pid"; then
    say "starting slurmctld for dca-n[1-$nodes]"
    slurmctld -c -f "$mn_conf" || die "slurmctld did not start (see $mn_log/slurmctld.log)"
  fi
  for _ in $(seq 100); do
    SLURM_CONF=$mn_conf scontrol ping 2>/dev/null | grep -q "is UP" && break
    sleep 0.1
  done
  SLURM_CONF=$mn_conf scontrol ping 2>/dev/null | grep -q "is UP" ||
    die "slurmctld does not answer (see $mn_log/slurmctld.log)"
  for i in $(seq "$nodes"); do mn_start_slurmd "$i"; done
  mn_wait_nodes "$nodes"
  say "ready: nodes dca-n[1-$nodes] at $mn_net.1-$nodes; use it with: export SLURM_CONF=$mn_conf"
}

mn_stop() {
  if [ -f "$mn_conf" ] && ! grep -qF "$mn_marker" "$mn_conf"; then
    die "$mn_conf was not written by this script; not stopping anything"
  fi
  mn_stop_daemons
  local ns
  for ns in /run/netns/dca-n[1-9]; do
    [ -e "$ns" ] || continue
    ip link del "dcav$(mn_index "$(basename "$ns")")" 2>/dev/null || true
    ip netns del "$(basename "$ns")"
  done
  if ip link show "$mn_bridge" >/dev/null 2>&1; then ip link del "$mn_bridge"; fi
  say "stopped the nodes and slurmctld of $mn_conf and removed their network"
}

mn_kill_node() {
  local i ns
  i=$(mn_index "$target")
  ns=$(mn_name "$i")
  [ -e "/run/netns/$ns" ] || die "node $ns is not set up (run --nodes $nodes first)"
  # Off the network first, so that nobody hears its sockets close: a power loss is silence.
  ip link set "dcav$i" down
  mn_kill_namespace "$ns"
  rm -f "$mn_run/slurmd-$ns.pid"
  say "killed node $ns (off the bridge, every process in its namespace SIGKILLed)"
}

mn_start_node() {
  local i ns
  i=$(mn_index "$target")
  ns=$(mn_name "$i")
  mn_network_up "$i"
  mn_start_slurmd "$i"
  local deadline=$((SECONDS + 30)) st=""
  while [ "$SECONDS" -lt "$deadline" ]; do
    st=$(mn_sinfo -h -n "$ns" -o %t 2>/dev/null | head -n 1 || true)
    case "$st" in
      idle | mix | alloc | comp) say "node $ns is back ($st)"; return 0 ;;
    esac
    sleep 0.2
  done
  die "node $ns is '${st:-unknown}' 30 s after its slurmd started (see $mn_log/slurmd-$ns.log)"
}

if [ "$nodes" -gt 0 ]; then
  case "$action" in
    stop) mn_stop; exit 0 ;;
    kill-node) mn_kill_node; exit 0 ;;
    start-node) mn_start_node; exit 0 ;;
  esac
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

if [ "$nodes" -gt 0 ]; then
  mn_start
  exit 0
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
