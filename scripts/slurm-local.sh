#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, everything under one scratch folder.
#
#   scripts/slurm-local.sh start DIR    install (if missing) and start munged, slurmctld, slurmd
#   scripts/slurm-local.sh stop DIR     cancel its jobs, stop its daemons by PID (kill -9 fallback)
#   scripts/slurm-local.sh status DIR   sinfo and squeue of that cluster
#
# After `start`, use the cluster with `export SLURM_CONF=DIR/slurm.conf` (DIR/env says so):
# sbatch, squeue, scontrol and scancel then talk to it and to nothing else.
#
# Made for Debian 12 as root without systemd (a CI machine, a container, a workstation
# for trying `adcs-mc slurm` out); it is how tests/slurm/slurm_cluster.rs gets its cluster.
# Nothing outside DIR is changed (apart from installing the Debian packages): the munge
# key, munged's socket, Slurm's state, spool, PID and log files all live in DIR, and the
# daemons listen on free ports picked at start (SLURM_LOCAL_PORT=P forces P and P+1).
# `stop` also ends what its daemons left behind (job steps, job processes): the
# processes whose environment names DIR/slurm.conf, by PID.
set -euo pipefail

die() {
  echo "slurm-local: error: $*" >&2
  exit 1
}

usage() {
  sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

[ $# -eq 2 ] || usage
cmd=$1
dir=$2
case "$dir" in
  /*) ;;
  *) dir="$(pwd)/$dir" ;;
esac
conf="$dir/slurm.conf"

# Run a Slurm client of this cluster, bounded in time.
client() {
  SLURM_CONF="$conf" timeout 10 "$@"
}

install_if_missing() {
  local missing=()
  for b in munged slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
    command -v "$b" >/dev/null 2>&1 || [ -x "/usr/sbin/$b" ] || missing+=("$b")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "slurm-local: missing ${missing[*]}: installing slurmctld slurmd slurm-client munge (Debian packages)"
  [ "$(id -u)" -eq 0 ] || die "installing Slurm needs root (apt-get); run as root or install slurmctld slurmd slurm-client munge first"
  command -v apt-get >/dev/null 2>&1 || die "no apt-get: install Slurm (slurmctld, slurmd, the clients) and munge by hand"
  export DEBIAN_FRONTEND=noninteractive
  timeout 900 apt-get update -qq || die "apt-get update failed"
  timeout 1800 apt-get install -y -qq slurmctld slurmd slurm-client munge || die "apt-get install slurmctld slurmd slurm-client munge failed"
}

port_in_use() {
  local hex
  hex=$(printf '%04X' "$1")
  awk -v h="$hex" 'FNR > 1 { n = split($2, a, ":"); if (a[n] == h) found = 1 } END { exit !found }' /proc/net/tcp /proc/net/tcp6 2>/dev/null
}

pick_port() {
  if [ -n "${SLURM_LOCAL_PORT:-}" ]; then
    echo "$SLURM_LOCAL_PORT"
    return
  fi
  local p
  for p in $(seq 16817 10 17807); do
    if ! port_in_use "$p" && ! port_in_use $((p + 1)); then
      echo "$p"
      return
    fi
  done
  die "no free pair of TCP ports in 16817-17808"
}

# PID from a pid file if that process is alive and is the named program.
live_pid() {
  local file=$1 name=$2 pid
  [ -f "$file" ] || return 1
  pid=$(tr -dc '0-9' <"$file")
  [ -n "$pid" ] && [ -d "/proc/$pid" ] || return 1
  tr '\0' ' ' 2>/dev/null <"/proc/$pid/cmdline" | grep -q "$name" || return 1
  echo "$pid"
}

# Stops the process of a pid file: SIGTERM, up to 10 s, then SIGKILL.
stop_pid() {
  local file=$1 name=$2 pid i
  pid=$(live_pid "$file" "$name") || return 0
  kill -TERM "$pid" 2>/dev/null || true
  for i in $(seq 1 100); do
    [ -d "/proc/$pid" ] || break
    # A zombie is gone for our purposes.
    grep -q '^State:.*Z' "/proc/$pid/status" 2>/dev/null && break
    sleep 0.1
  done
  if [ -d "/proc/$pid" ] && ! grep -q '^State:.*Z' "/proc/$pid/status" 2>/dev/null; then
    echo "slurm-local: $name (PID $pid) did not stop on SIGTERM in 10 s: SIGKILL"
    kill -KILL "$pid" 2>/dev/null || true
  fi
  echo "slurm-local: stopped $name (PID $pid)"
}

# PIDs of the processes (other than this script and its parent) whose environment holds
# SLURM_CONF=$conf: job steps and job processes of this cluster.
leftover_pids() {
  local p e
  for p in /proc/[0-9]*; do
    p=${p#/proc/}
    [ "$p" = "$$" ] || [ "$p" = "$PPID" ] || [ "$p" = "${BASHPID:-}" ] && continue
    e=$(tr '\0' '\n' 2>/dev/null <"/proc/$p/environ") || continue
    if printf '%s\n' "$e" | grep -qxF "SLURM_CONF=$conf"; then
      echo "$p"
    fi
  done
}

stop_all() {
  if [ -f "$conf" ] && live_pid "$dir/slurmctld.pid" slurmctld >/dev/null; then
    client scancel --quiet --user=root 2>/dev/null || true
    client scancel --quiet --user="$(id -un)" 2>/dev/null || true
  fi
  stop_pid "$dir/slurmd.pid" slurmd
  stop_pid "$dir/slurmctld.pid" slurmctld
  local p
  for p in $(leftover_pids); do
    echo "slurm-local: ending leftover process $p ($(tr '\0' ' ' 2>/dev/null <"/proc/$p/cmdline" | cut -c1-80))"
    kill -KILL "$p" 2>/dev/null || true
  done
  stop_pid "$dir/munge/munged.pid" munged
}

show_logs() {
  local f
  for f in "$dir/munge/munged.log" "$dir/log/slurmctld.log" "$dir/log/slurmd.log"; do
    [ -f "$f" ] || continue
    echo "----- last lines of $f" >&2
    tail -n 25 "$f" >&2
  done
}

start() {
  [ "$(id -u)" -eq 0 ] || die "this script runs the daemons as root (SlurmUser=root) and munged as user munge: run it as root"
  install_if_missing
  id munge >/dev/null 2>&1 || die "no user munge (the munge package creates it)"
  local munged slurmctld slurmd
  munged=$(command -v munged || echo /usr/sbin/munged)
  slurmctld=$(command -v slurmctld || echo /usr/sbin/slurmctld)
  slurmd=$(command -v slurmd || echo /usr/sbin/slurmd)
  if live_pid "$dir/slurmctld.pid" slurmctld >/dev/null || live_pid "$dir/munge/munged.pid" munged >/dev/null; then
    die "a cluster from $dir is already running (stop it first: $0 stop $dir)"
  fi
  # From here on, a failure stops whatever was started.
  trap 'rc=$?; if [ $rc -ne 0 ]; then show_logs; stop_all >&2 || true; fi' EXIT

  mkdir -p "$dir"
  rm -rf "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
  mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
  chmod 0755 "$dir"

  # munge: a key of its own (owner munge, 0600) and a socket in DIR/munge.
  local sock="$dir/munge/munge.socket.2"
  [ ${#sock} -lt 100 ] || die "$dir is too long a path for a Unix socket; choose a shorter scratch folder"
  head -c 1024 /dev/urandom >"$dir/munge/munge.key"
  chown -R munge:munge "$dir/munge"
  chmod 0700 "$dir/munge"
  chmod 0600 "$dir/munge/munge.key"
  runuser -u munge -- "$munged" --force --socket="$sock" --key-file="$dir/munge/munge.key" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" --seed-file="$dir/munge/munged.seed" ||
    die "munged did not start"
  local i
  for i in $(seq 1 100); do
    [ -S "$sock" ] && live_pid "$dir/munge/munged.pid" munged >/dev/null && break
    sleep 0.1
  done
  [ -S "$sock" ] || die "munged started but made no socket $sock in 10 s"
  if command -v munge >/dev/null && command -v unmunge >/dev/null; then
    munge --socket="$sock" -n | unmunge --socket="$sock" >/dev/null || die "munge credentials do not round-trip through $sock"
  fi

  # slurm.conf: the real short hostname as controller (a made-up name makes slurmctld
  # exit), the node line from `slurmd -C`, no accounting, no cgroups.
  local host node_line port mem
  host=$(hostname -s)
  node_line=$("$slurmd" -C | head -n 1)
  case "$node_line" in
    NodeName=*) ;;
    *) die "slurmd -C printed no node line: $node_line" ;;
  esac
  # RealMemory at or below the real memory: take 95 % of what slurmd -C reports.
  mem=$(printf '%s\n' "$node_line" | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p')
  if [ -n "$mem" ]; then
    node_line=$(printf '%s\n' "$node_line" | sed "s/RealMemory=[0-9]*/RealMemory=$((mem * 95 / 100))/")
  fi
  port=$(pick_port)
  cat >"$conf" <<EOF
# Written by scripts/slurm-local.sh start $dir
ClusterName=adcsmc
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
KillWait=5
MinJobAge=3600
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
$node_line NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  printf 'export SLURM_CONF=%q\n' "$conf" >"$dir/env"

  SLURM_CONF="$conf" "$slurmctld" -i -f "$conf" || die "slurmctld did not start"
  for i in $(seq 1 100); do
    if live_pid "$dir/slurmctld.pid" slurmctld >/dev/null; then
      client scontrol ping >/dev/null 2>&1 && break
    elif [ "$i" -gt 10 ]; then
      die "slurmctld exited at start (see its log below)"
    fi
    sleep 0.2
  done
  client scontrol ping 2>/dev/null | grep -q UP || die "slurmctld is not answering (scontrol ping) after 20 s"
  SLURM_CONF="$conf" "$slurmd" -N "$host" -f "$conf" || die "slurmd did not start"
  local state=""
  for i in $(seq 1 150); do
    if [ "$i" -gt 10 ] && ! live_pid "$dir/slurmd.pid" slurmd >/dev/null; then
      die "slurmd exited at start (see its log below)"
    fi
    state=$(client sinfo -h -N -n "$host" -o '%T' 2>/dev/null | head -n 1 || true)
    [ "$state" = "idle" ] && break
    sleep 0.2
  done
  [ "$state" = "idle" ] || die "node $host is '${state:-unknown}' after 30 s, not idle"
  trap - EXIT
  echo "slurm-local: cluster up: node $host idle (partition local, $(printf '%s\n' "$node_line" | sed -n 's/.*CPUs=\([0-9]*\).*/\1/p') CPUs), ports $port-$((port + 1))"
  echo "slurm-local: PIDs munged $(live_pid "$dir/munge/munged.pid" munged) slurmctld $(live_pid "$dir/slurmctld.pid" slurmctld) slurmd $(live_pid "$dir/slurmd.pid" slurmd)"
  echo "slurm-local: use it with: export SLURM_CONF=$conf"
}

case "$cmd" in
  start) start ;;
  stop) stop_all ;;
  status)
    client sinfo
    client squeue
    ;;
  *) usage ;;
esac
