#!/usr/bin/env bash
# A single-node Slurm for tests and trials, in a temporary folder.
#   tools/local_slurm.sh start [DIR]   install slurm-wlm + munge when missing, write DIR/slurm.conf,
#                                      start munged, slurmctld, slurmd; wait until the node is idle.
#                                      Prints "export SLURM_CONF=DIR/slurm.conf" (eval it).
#   tools/local_slurm.sh stop DIR      stop the daemons it started, by their pid files.
#   tools/local_slurm.sh status DIR    sinfo of the local cluster.
# DIR defaults to a new mktemp folder. Needs root (SlurmUser=root, munged's key).
# Exit codes: 0 ok, 3 Slurm cannot be installed or started here (callers may skip on 3).
set -uo pipefail

cmd="${1:-}"
dir="${2:-}"

die() { echo "local_slurm: $*" >&2; exit 3; }

start() {
  if [ -z "$dir" ]; then dir="$(mktemp -d /tmp/terracut_slurm.XXXXXX)"; fi
  mkdir -p "$dir" || die "cannot create $dir"
  dir="$(cd "$dir" && pwd)"
  if [ "$(id -u)" != 0 ]; then die "needs root (SlurmUser=root and munged's key)"; fi
  if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null \
      || ! command -v sbatch >/dev/null; then
    echo "local_slurm: installing slurm-wlm and munge" >&2
    if ! (DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >"$dir/apt.log" 2>&1 \
          || (apt-get update >>"$dir/apt.log" 2>&1 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >>"$dir/apt.log" 2>&1)); then
      die "apt-get install slurm-wlm munge failed (see $dir/apt.log)"
    fi
  fi
  local host cpus
  host="$(hostname -s)"
  cpus="$(nproc)"
  mkdir -p "$dir/state" "$dir/spool" "$dir/log"
  # Free ports, so that a second local cluster (another test, another user) does not answer
  # for this one: the first pair from 6817 up that nothing listens on.
  local used ctld_port slurmd_port
  used="$(ss -ltnH 2>/dev/null | awk '{print $4}' | sed 's/.*://' | sort -u)"
  ctld_port="${TERRACUT_SLURMCTLD_PORT:-}"
  if [ -z "$ctld_port" ]; then
    for ctld_port in $(seq 6817 2 6999); do
      if ! grep -qx "$ctld_port" <<<"$used" && ! grep -qx "$((ctld_port + 1))" <<<"$used"; then break; fi
    done
  fi
  slurmd_port=$((ctld_port + 1))
  cat >"$dir/slurm.conf" <<CONF
ClusterName=local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
ReturnToService=2
MpiDefault=none
NodeName=$host CPUs=$cpus RealMemory=8000 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF="$dir/slurm.conf"
  # munged: one per host, shared; started only when not running (and then stopped by us).
  if ! pgrep -x munged >/dev/null 2>&1; then
    mkdir -p /run/munge && chown munge:munge /run/munge 2>/dev/null
    munged --force >"$dir/log/munged.out" 2>&1 || die "munged would not start (see $dir/log/munged.out)"
    cp /run/munge/munged.pid "$dir/munged.pid" 2>/dev/null || true
  fi
  slurmctld -f "$dir/slurm.conf" >"$dir/log/slurmctld.out" 2>&1 || die "slurmctld would not start (see $dir/log)"
  slurmd -f "$dir/slurm.conf" >"$dir/log/slurmd.out" 2>&1 || { stop; die "slurmd would not start (see $dir/log)"; }
  local i state=""
  for i in $(seq 1 60); do
    state="$(sinfo -h -o %t 2>/dev/null | head -1)"
    [ "$state" = "idle" ] && break
    sleep 0.5
  done
  # Idle, and answered by the daemons started here (not by another cluster's).
  local alive=1
  for f in slurmctld slurmd; do
    if [ ! -f "$dir/$f.pid" ] || ! kill -0 "$(cat "$dir/$f.pid")" 2>/dev/null; then alive=0; fi
  done
  if [ "$state" != "idle" ] || [ "$alive" != 1 ]; then
    stop
    die "the node did not become idle within 30 s or a daemon died (sinfo says '$state'; see $dir/log)"
  fi
  echo "local_slurm: up in $dir (node $host, $cpus CPUs)" >&2
  echo "export SLURM_CONF=$dir/slurm.conf"
}

stop() {
  [ -n "$dir" ] || die "stop needs the folder given to start"
  local f pid
  for f in slurmd slurmctld munged; do
    if [ -f "$dir/$f.pid" ]; then
      pid="$(cat "$dir/$f.pid" 2>/dev/null)"
      if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
        kill "$pid" 2>/dev/null
        for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      fi
      rm -f "$dir/$f.pid"
    fi
  done
  echo "local_slurm: stopped ($dir)" >&2
}

case "$cmd" in
  start) start ;;
  stop) stop ;;
  status) SLURM_CONF="$dir/slurm.conf" sinfo ;;
  *) echo "usage: $0 start [DIR] | stop DIR | status DIR" >&2; exit 2 ;;
esac
