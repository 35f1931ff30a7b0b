#!/usr/bin/env bash
# A single-node Slurm cluster on this machine for the HPC tests: munged, slurmctld and slurmd
# started directly as root (no systemd, no cgroups), stopped again by the PIDs this script wrote.
#
#   tests/slurm/cluster.sh up       install the Debian packages if missing, then start the cluster
#   tests/slurm/cluster.sh down     cancel its jobs and stop the daemons it started
#   tests/slurm/cluster.sh status   say whether it is up (exit 0) or not (exit 1)
#
# Everything lives in $QSPIRL_SLURM_STATE (default /tmp/qspirl-slurm): slurm.conf, the munge key
# and socket, spool and state directories, logs and pid files. The one thing outside it is the
# symlink /etc/slurm/slurm.conf -> $QSPIRL_SLURM_STATE/slurm.conf, made by `up` and removed by
# `down`: Slurm's commands read that default path, and SLURM_CONF is no substitute because the
# executor plugin's job step strips SLURM_* variables before it calls srun inside each job.
set -euo pipefail

STATE=${QSPIRL_SLURM_STATE:-/tmp/qspirl-slurm}
PACKAGES=(slurmctld slurmd slurm-client munge)
DAEMONS=(munged slurmctld slurmd)
PARTITION=qspirl
# Seconds a finished job stays visible to squeue, which is how the executor plugin learns its
# state (there is no accounting here). The plugin needs at least 3 x its
# slurm-init-seconds-before-status-checks and polls up to 180 s apart; a job purged before the
# next poll is never seen to end, and the workflow hangs. An hour also lets the tests ask Slurm
# afterwards about every job of a run.
MIN_JOB_AGE=3600
# Seconds between SIGTERM and SIGKILL for a job past its time limit (Slurm's default is 30).
# slurmctld checks limits every 30 s, so a job with a 1-minute limit ends 60 to 90 s in.
KILL_WAIT=5

CONF="$STATE/slurm.conf"
SYSTEM_CONF=/etc/slurm/slurm.conf
# This script's own commands find the cluster even while the symlink is missing.
export SLURM_CONF="$CONF"

die() {
  echo "cluster.sh: error: $*" >&2
  exit 1
}

log() { echo "cluster.sh: $*"; }

require_root() {
  [ "$(id -u)" -eq 0 ] || die "must run as root (the daemons run as root here); try: sudo $0 $1"
}

install_packages() {
  local missing=() package
  for package in "${PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q 'install ok installed'; then
      missing+=("$package")
    fi
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  local step=$SECONDS
  log "apt-get install ${missing[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive \
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  log "apt packages took $((SECONDS - step))s"
}

pid_alive() { [ -f "$STATE/$1.pid" ] && kill -0 "$(cat "$STATE/$1.pid")" 2>/dev/null; }

running_daemons() {
  local daemon
  for daemon in "${DAEMONS[@]}"; do
    if pid_alive "$daemon"; then echo "$daemon"; fi
  done
}

# The node line comes from `slurmd -C` (what slurmd detects), so it registers without a mismatch.
node_line() {
  local detected
  detected=$(slurmd -C | head -n 1)
  [[ $detected == NodeName=* ]] || die "slurmd -C printed no node line: $detected"
  echo "$detected State=UNKNOWN"
}

write_conf() {
  local host
  host=$(hostname -s)
  getent hosts "$host" >/dev/null || die "host name '$host' does not resolve; add it to /etc/hosts"
  mkdir -p "$(dirname "$SYSTEM_CONF")"
  if [ -e "$SYSTEM_CONF" ] && [ "$(readlink "$SYSTEM_CONF")" != "$CONF" ]; then
    die "$SYSTEM_CONF exists and is not this test cluster's (this machine has a Slurm already)"
  fi
  ln -sfn "$CONF" "$SYSTEM_CONF"
  cat >"$CONF" <<EOF
# Written by tests/slurm/cluster.sh: a single-node test cluster without accounting or cgroups.
ClusterName=qspirl
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$STATE/munge/munge.socket.2
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/spool
SlurmctldPidFile=$STATE/run/slurmctld.pid
SlurmdPidFile=$STATE/run/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MinJobAge=$MIN_JOB_AGE
KillWait=$KILL_WAIT
OverTimeLimit=0
InactiveLimit=0
$(node_line)
PartitionName=$PARTITION Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
}

# munged runs as the munge user with its own key and socket under $STATE (none of /run/munge).
start_munged() {
  local dir="$STATE/munge"
  mkdir -p "$dir"
  [ -f "$dir/munge.key" ] || mungekey --create --keyfile="$dir/munge.key"
  chown -R munge:munge "$dir"
  chmod 755 "$dir" # munged insists that everyone can reach its socket
  chmod 600 "$dir/munge.key"
  setpriv --reuid=munge --regid=munge --clear-groups \
    munged --foreground --key-file="$dir/munge.key" --socket="$dir/munge.socket.2" \
    --pid-file="$dir/munged.pid" --log-file="$dir/munged.log" --seed-file="$dir/munged.seed" \
    >>"$STATE/log/munged.out" 2>&1 &
  echo $! >"$STATE/munged.pid"
  wait_for "munged to answer" 20 munged munge_answers
}

munge_answers() {
  local socket="$STATE/munge/munge.socket.2"
  munge -n -S "$socket" 2>/dev/null | unmunge -S "$socket" >/dev/null 2>&1
}

start_daemon() {
  local daemon=$1
  "$daemon" -D -f "$CONF" >>"$STATE/log/$daemon.out" 2>&1 &
  echo $! >"$STATE/$daemon.pid"
}

ctld_answers() { scontrol ping >/dev/null 2>&1; }

node_state() { sinfo -h -p "$PARTITION" -o %T 2>/dev/null; }

node_idle() { [ "$(node_state)" = idle ]; }

node_idle_or_busy() { [[ "$(node_state)" =~ ^(idle|mixed|allocated|completing)$ ]]; }

# wait_for WHAT SECONDS DAEMON COMMAND...: poll COMMAND; give up when DAEMON has died or time is up.
wait_for() {
  local what=$1 seconds=$2 daemon=$3
  shift 3
  local deadline=$((SECONDS + seconds)) problem=""
  until "$@"; do
    if ! pid_alive "$daemon"; then
      problem="$daemon exited"
    elif [ $SECONDS -ge $deadline ]; then
      problem="timed out after ${seconds}s"
    fi
    if [ -n "$problem" ]; then
      echo "cluster.sh: error: $problem waiting for $what; the last log lines in $STATE/log:" >&2
      tail -n 20 "$STATE"/log/* "$STATE/munge/munged.log" >&2 2>/dev/null || true
      exit 1
    fi
    sleep 1
  done
}

up() {
  require_root up
  if [ "$(running_daemons | xargs)" = "${DAEMONS[*]}" ] && node_idle_or_busy; then
    log "already up"
    return 0
  fi
  # Half a cluster (a daemon died, or the node never came up) is taken down and started afresh.
  if [ -n "$(running_daemons)" ]; then down; fi
  install_packages
  local step=$SECONDS
  # A fresh state each time: no jobs or node states left over from an earlier run.
  rm -rf "$STATE/ctld" "$STATE/spool" "$STATE/run" "$STATE/log"
  mkdir -p "$STATE/ctld" "$STATE/spool" "$STATE/run" "$STATE/log"
  write_conf
  start_munged
  start_daemon slurmctld
  wait_for "slurmctld to answer" 30 slurmctld ctld_answers
  start_daemon slurmd
  wait_for "the node to be idle" 60 slurmd node_idle
  log "up in $((SECONDS - step))s: partition '$PARTITION', $(sinfo -h -o '%c CPUs, %m MB')"
}

stop_pid() {
  local name=$1 pid
  pid=$(cat "$STATE/$name.pid")
  if kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid"
    local deadline=$((SECONDS + 15))
    while kill -0 "$pid" 2>/dev/null && [ $SECONDS -lt $deadline ]; do sleep 0.5; done
    if kill -0 "$pid" 2>/dev/null; then kill -KILL "$pid" 2>/dev/null || true; fi
  fi
  rm -f "$STATE/$name.pid"
}

no_jobs() { [ -z "$(squeue -h -t PENDING,RUNNING,CONFIGURING,COMPLETING -o %i 2>/dev/null)" ]; }

down() {
  require_root down
  if pid_alive slurmctld; then
    local jobs
    jobs=$(squeue -h -o %i 2>/dev/null | xargs || true)
    if [ -n "$jobs" ]; then
      log "cancelling jobs $jobs"
      # shellcheck disable=SC2086 # one argument per job id
      scancel $jobs || true
      local deadline=$((SECONDS + KILL_WAIT + 15))
      until no_jobs || [ $SECONDS -ge $deadline ]; do sleep 1; done
    fi
  fi
  local daemon stopped=()
  for daemon in slurmd slurmctld munged; do
    if [ -f "$STATE/$daemon.pid" ]; then
      stop_pid "$daemon"
      stopped+=("$daemon")
    fi
  done
  if [ "$(readlink "$SYSTEM_CONF" 2>/dev/null)" = "$CONF" ]; then rm -f "$SYSTEM_CONF"; fi
  if [ ${#stopped[@]} -eq 0 ]; then log "was not up"; else log "stopped ${stopped[*]}"; fi
}

status() {
  local running
  running=$(running_daemons | xargs)
  if [ "$running" = "${DAEMONS[*]}" ] && node_idle_or_busy; then
    log "up: $running; $(sinfo -h -o 'partition %P, node %N %T')"
    return 0
  fi
  log "not up${running:+ (running: $running)}"
  return 1
}

case "${1:-}" in
  up) up ;;
  down) down ;;
  status) status ;;
  *)
    echo "usage: $0 up|down|status (state in \$QSPIRL_SLURM_STATE, default /tmp/qspirl-slurm)" >&2
    exit 2
    ;;
esac
