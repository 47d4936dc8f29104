#!/usr/bin/env bash
# A private single-node Slurm cluster on this machine, for trying scripts/slurm-campaign.sh
# (docs/campaigns.md "On a Slurm cluster") without a cluster. Needs root (slurmd starts jobs as the
# submitting user).
#
#   scripts/local-slurm.sh up [DIR]       # munged, slurmctld and slurmd on 127.0.0.1, state in DIR
#   scripts/local-slurm.sh status [DIR]   # which daemons run, the node's state, the queue
#   scripts/local-slurm.sh down [DIR]     # cancels its jobs, stops its daemons by pid, removes DIR
#
# DIR defaults to /run/mrtb-slurm. `up` makes DIR (it must not exist yet), installs slurm-wlm and munge
# (scripts/install-slurm.sh; no system service is enabled or started), writes a munge key, a
# slurm.conf (cluster `mrtblocal`, node `mrtbnode` with CPUS cpus, default: the machine's; ports chosen
# free; everything on 127.0.0.1) and starts the three daemons detached, their pids in DIR/pids and
# logs in DIR/*.log; nothing of the system's own munge or Slurm configuration is used or changed. Then
#   export SLURM_CONF=DIR/slurm.conf
# points sbatch, squeue, scancel and sinfo at it. `down` stops only processes whose command line names
# DIR (a pid reused since is left alone).
set -euo pipefail

SRC=$(cd "$(dirname "$0")/.." && pwd)
usage() {
  sed -n '6,8p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}
fail() { echo "local-slurm.sh: $1" >&2; exit "${2:-1}"; }
cmd=${1:-}
[[ -n "$cmd" ]] || usage
DIR=${2:-/run/mrtb-slurm}
[[ "$DIR" = /* ]] || DIR=$PWD/$DIR
MARK=.mrtb-local-slurm

# The pid in DIR/pids named $1, if that process is still the daemon this script started.
daemon_pid() {
  local name=$1 n p
  [[ -f "$DIR/pids" ]] || return 1
  while read -r n p; do
    [[ "$n" == "$name" ]] || continue
    [[ -r /proc/$p/cmdline ]] || return 1
    tr '\0' ' ' < "/proc/$p/cmdline" | grep -qF "$DIR/" || return 1
    echo "$p"
    return 0
  done < "$DIR/pids"
  return 1
}
is_ours() { [[ -d "$DIR" && ! -L "$DIR" && -f "$DIR/$MARK" && "$(stat -c %u "$DIR")" == "$(id -u)" ]]; }

wait_for() {  # wait_for SECONDS DESCRIPTION COMMAND...: polls every 0.2 s
  local limit=$1 what=$2 t0=$SECONDS
  shift 2
  until "$@" >/dev/null 2>&1; do
    ((SECONDS - t0 < limit)) || fail "timed out after ${limit}s waiting for $what (logs in $DIR)"
    sleep 0.2
  done
}
listening_ports() {
  local hex
  for hex in $(cat /proc/net/tcp /proc/net/tcp6 2>/dev/null | awk '$4 == "0A" { n = split($2, a, ":"); print a[n] }'); do
    echo $((16#$hex))
  done
}
pick_port() {  # a TCP port nothing listens on, other than those given
  local used p
  used=" $(listening_ports | tr '\n' ' ') $* "
  for _ in $(seq 1 200); do
    p=$((20000 + RANDOM % 12000))
    [[ "$used" != *" $p "* ]] && { echo "$p"; return; }
  done
  fail "no free port found"
}

up() {
  [[ $(id -u) -eq 0 ]] || fail "needs root (slurmd starts jobs as the submitting user)" 2
  [[ ! -e "$DIR" && ! -L "$DIR" ]] || fail "$DIR exists already (scripts/local-slurm.sh down $DIR, or name another DIR)" 2
  bash "$SRC/scripts/install-slurm.sh" >/dev/null
  local b
  for b in munged munge slurmctld slurmd scontrol sinfo; do
    command -v "$b" >/dev/null || fail "$b not found after scripts/install-slurm.sh"
  done
  mkdir -m 755 "$DIR"   # jobs and daemons read it
  : > "$DIR/$MARK"
  : > "$DIR/pids"
  STARTED=0
  trap '[[ $STARTED -eq 1 ]] || { down_daemons; rm -rf "$DIR"; }' EXIT
  mkdir -m 700 "$DIR/munge"
  dd if=/dev/urandom of="$DIR/munge/munge.key" bs=1024 count=1 status=none
  chmod 400 "$DIR/munge/munge.key"
  local sock=$DIR/munge/munge.socket
  setsid munged --foreground --force --key-file="$DIR/munge/munge.key" --socket="$sock" \
    --pid-file="$DIR/munge/munged.pid" --log-file="$DIR/munged.log" --seed-file="$DIR/munge/munge.seed" \
    --num-threads=2 < /dev/null > "$DIR/munged.stdout.txt" 2>&1 &
  echo "munged $!" >> "$DIR/pids"
  wait_for 30 "munged's socket" test -S "$sock"
  echo hello | munge --socket="$sock" | unmunge --socket="$sock" >/dev/null || fail "munge round trip through $sock failed"

  local ctld_port slurmd_port cpus=${CPUS:-$(nproc)}
  ctld_port=$(pick_port)
  slurmd_port=$(pick_port "$ctld_port")
  mkdir -p "$DIR/state" "$DIR/spool"
  cat > "$DIR/slurm.conf" <<EOF
ClusterName=mrtblocal
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
SlurmdParameters=config_overrides
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=60
MessageTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=600
NodeName=mrtbnode NodeHostname=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=1000 State=UNKNOWN
PartitionName=mrtb Nodes=mrtbnode Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF
  export SLURM_CONF=$DIR/slurm.conf
  setsid slurmctld -D -i -f "$SLURM_CONF" < /dev/null > "$DIR/slurmctld.stdout.txt" 2>&1 &
  echo "slurmctld $!" >> "$DIR/pids"
  wait_for 60 "slurmctld to answer" scontrol ping
  setsid slurmd -D -N mrtbnode -f "$SLURM_CONF" < /dev/null > "$DIR/slurmd.stdout.txt" 2>&1 &
  echo "slurmd $!" >> "$DIR/pids"
  node_idle() { sinfo -h -n mrtbnode -o '%T' | grep -Eq '^(idle|mixed|allocated)'; }
  wait_for 90 "node mrtbnode to be idle" node_idle
  STARTED=1
  echo "up: munged, slurmctld (port $ctld_port), slurmd (port $slurmd_port), node mrtbnode with $cpus CPUs; in $DIR"
  echo "export SLURM_CONF=$DIR/slurm.conf"
}

# Cancels the cluster's jobs, then stops the daemons in reverse start order (TERM, KILL after 10 s).
down_daemons() {
  local n p
  if daemon_pid slurmctld >/dev/null && [[ -f "$DIR/slurm.conf" ]]; then
    SLURM_CONF=$DIR/slurm.conf scancel --quiet --full >/dev/null 2>&1 || true
    for _ in $(seq 1 50); do
      [[ -z "$(SLURM_CONF=$DIR/slurm.conf squeue -h 2>/dev/null)" ]] && break
      sleep 0.2
    done
  fi
  for n in slurmd slurmctld munged; do
    p=$(daemon_pid "$n") || continue
    kill -TERM "$p" 2>/dev/null || continue
    for _ in $(seq 1 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$p" 2>/dev/null && echo "local-slurm.sh: $n ($p) needed SIGKILL" >&2
  done
  sweep
  return 0
}

# Job processes slurmd left (a slurmstepd outlives slurmd by design): every process whose command line
# names DIR or that holds a file under DIR open, with its descendants; never this script or its callers.
sweep() {
  local d p q e
  local -A keep=() parent=() hit=()
  p=$$
  while [[ -n "$p" && "$p" != 0 ]]; do
    keep[$p]=1
    p=$(awk '{print $4}' 2>/dev/null < "/proc/$p/stat") || break
  done
  for d in /proc/[0-9]*; do
    p=${d#/proc/}
    read -r _ _ _ q _ 2>/dev/null < "$d/stat" || continue
    parent[$p]=$q
    [[ -n "${keep[$p]:-}" ]] && continue
    if tr '\0' ' ' 2>/dev/null < "$d/cmdline" | grep -qF "$DIR/"; then hit[$p]=1; continue; fi
    for e in "$d"/fd/*; do
      [[ "$(readlink "$e" 2>/dev/null)" == "$DIR/"* ]] && { hit[$p]=1; continue 2; }
    done
  done
  local grew=1
  while ((grew)); do  # descendants of every hit
    grew=0
    for p in "${!parent[@]}"; do
      [[ -z "${hit[$p]:-}" && -z "${keep[$p]:-}" && -n "${hit[${parent[$p]}]:-}" ]] && { hit[$p]=1; grew=1; }
    done
  done
  ((${#hit[@]})) || return 0
  kill -KILL "${!hit[@]}" 2>/dev/null || true
  echo "local-slurm.sh: ended ${#hit[@]} job process(es) left behind" >&2
}

case "$cmd" in
  up) up ;;
  status)
    is_ours || fail "$DIR is not a cluster of scripts/local-slurm.sh" 2
    for n in munged slurmctld slurmd; do
      if p=$(daemon_pid "$n"); then echo "$n: running (pid $p)"; else echo "$n: not running"; fi
    done
    if daemon_pid slurmctld >/dev/null; then
      SLURM_CONF=$DIR/slurm.conf sinfo -h -o 'node %N: %T, %c CPUs' || true
      SLURM_CONF=$DIR/slurm.conf squeue -h -o 'job %i %j %T' || true
    fi
    ;;
  down)
    [[ -e "$DIR" || -L "$DIR" ]] || { echo "no cluster in $DIR"; exit 0; }
    is_ours || fail "$DIR is not a cluster of scripts/local-slurm.sh; left alone" 2
    down_daemons
    rm -rf "$DIR"
    echo "down: daemons stopped, $DIR removed"
    ;;
  *) usage ;;
esac
