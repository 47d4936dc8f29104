#!/usr/bin/env bash
# Multi-host test (ctest label `netns`, needs root): three network namespaces (world host, two agent
# hosts), each joined by a veth pair to a bridge in a fourth (switch) namespace, addresses from
# 10.213.0.0/24 only inside them, made and removed by scripts/netns-hosts.sh (the recipe users run). Runs a config (default: configs/default.yaml) with the world in one
# namespace and the agents spread over the other two, over their veth interfaces with unicast peers,
# and compares the tables with the in-process runner's. Case `netem` adds delay and loss on one agent
# host's veth (Linux tc netem; on a kernel without it, the same loss by an nftables rule): reliable
# DDS still delivers, the outcome is unchanged, and the retransmissions show in processes.yaml. Case
# `slowlink` puts that host behind a 1 Mbit/s token bucket with a short queue instead: the loss is
# the link's own congestion. Case `ssh` starts a real OpenSSH server inside agent host a
# (its own config, host key and authorized key, listening on host a's address only) and launches host
# a's agents through the `ssh` launcher; the orchestrator then runs inside the world host's namespace,
# so the ssh traffic too stays on the test's veths. Case `ssh_world` puts the world on host a through
# sshd instead (its control channel is the ssh session's stdin / stdout) and the agents on hosts w
# (local) and b. Every namespace (and with it every interface),
# process (the sshd by its pid) and file it made is removed on exit, also on failure or Ctrl-C; names
# are unique per test run.
#   netns_test.sh MRTB_EXE SOURCE_DIR [plain|netem|slowlink|ssh|ssh_world] [CONFIG]
# MRTB_NETNS_KEEP=1 keeps the temporary folder (the runs' output) for a look afterwards.
set -euo pipefail
MRTB=${1:?mrtb executable}
SRC=${2:?source dir}
CASE=${3:-plain}
CONFIG=${4:-$SRC/configs/default.yaml}

SSH=0                                        # a host behind the ssh launcher (host a)
case "$CASE" in ssh|ssh_world) SSH=1 ;; esac

if [ "$(id -u)" -ne 0 ]; then echo "SKIP: needs root (network namespaces)"; exit 77; fi
if ! command -v ip >/dev/null || ! command -v tc >/dev/null; then echo "SKIP: needs iproute2 (ip, tc)"; exit 77; fi
if [ "$SSH" = 1 ]; then  # the packages, without the distribution's sshd service (never started)
  bash "$SRC/scripts/install-packages.sh" openssh-server openssh-client || true
  if [ ! -x /usr/sbin/sshd ] || ! command -v ssh >/dev/null || ! command -v ssh-keygen >/dev/null; then
    echo "SKIP: needs openssh-server and openssh-client (/usr/sbin/sshd, ssh, ssh-keygen)"; exit 77
  fi
fi

T=$(printf '%x%02x' $$ $((RANDOM % 256)))   # unique per run
NETNS=mrtb-$T                                # scripts/netns-hosts.sh's NAME: namespaces mrtb-$T-1..3, -sw
HOSTS=(w a b)                                # hosts 1, 2, 3 of the script: 10.213.0.1, .2, .3
ns_of() { case $1 in w) echo "$NETNS-1" ;; a) echo "$NETNS-2" ;; b) echo "$NETNS-3" ;; esac; }
IF=veth0                                     # each host's interface (the script's)
WORK=$(mktemp -d /tmp/mrtb-netns-XXXXXX)
made_ns=()
sshd_pid=""
made_run_sshd=0

fail() { echo "FAIL: $*" >&2; exit 1; }

cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  if [ -n "$sshd_pid" ]; then kill "$sshd_pid" 2>/dev/null || true; wait "$sshd_pid" 2>/dev/null || true; fi
  if [ "$made_run_sshd" = 1 ]; then rmdir /run/sshd 2>/dev/null || true; fi
  # every process still inside one of our namespaces (a straggler of a failed run), then the namespaces
  # with their veth ends, bridge and qdiscs
  if [ "${#made_ns[@]}" -gt 0 ]; then bash "$SRC/scripts/netns-hosts.sh" delete "$NETNS" >/dev/null || rc=1; fi
  local left
  left=$(ip netns list 2>/dev/null | grep -c "^$NETNS-" || true)
  if [ "$left" != "0" ]; then echo "cleanup: $left namespaces of this run remain" >&2; rc=1; fi
  if [ "$rc" -ne 0 ] && [ -d "$WORK" ]; then
    echo "--- logs of the failed run (from $WORK) ---" >&2
    find "$WORK" -name '*.log' -path '*trial_0*' | head -6 | while read -r f; do echo "== $f" >&2; tail -5 "$f" >&2; done
  fi
  if [ -n "${MRTB_NETNS_KEEP:-}" ]; then echo "kept $WORK" >&2; else rm -rf "$WORK"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# ---- the network: switch namespace with a bridge; one namespace per host, veth to the bridge ----
made_ns=("$NETNS-sw" "$NETNS-1" "$NETNS-2" "$NETNS-3")
bash "$SRC/scripts/netns-hosts.sh" create 3 "$NETNS" >/dev/null || fail "scripts/netns-hosts.sh create 3 $NETNS failed"
# every host reaches the world host over the bridge (when ping is installed)
if command -v ping >/dev/null; then
  for h in "${HOSTS[@]}"; do
    ip netns exec "$(ns_of $h)" ping -c1 -W2 10.213.0.1 >/dev/null || fail "host $h cannot reach 10.213.0.1"
  done
fi

LOSS_BY=""
if [ "$CASE" = netem ]; then
  # agent host a: every packet it sends waits 2 ms, and 10 % of them are lost (the kernel's netem) ...
  if ip netns exec "$(ns_of a)" tc qdisc add dev "$IF" root netem delay 2ms loss 10% 2>"$WORK/tc.err"; then
    LOSS_BY=netem
  else
    # ... or, on a kernel built without sch_netem ("Specified qdisc kind is unknown"), the same 10 %
    # loss without the delay: an nftables rule on host a's veth egress drops a random tenth of its frames
    echo "netem unavailable ($(head -1 "$WORK/tc.err")): 10 % loss by an nftables rule on host a's veth instead (no delay)"
    command -v nft >/dev/null || bash "$SRC/scripts/install-packages.sh" nftables || true
    command -v nft >/dev/null || { echo "SKIP: neither tc netem nor nft (nftables) to make loss with"; exit 77; }
    printf '%s\n' 'table netdev mrtb_loss {' '  chain egress {' \
      "    type filter hook egress device \"$IF\" priority 0; policy accept;" \
      '    numgen random mod 100 < 10 counter drop' '  }' '}' | ip netns exec "$(ns_of a)" nft -f - ||
      fail "neither netem nor an nftables egress rule can be set on $IF"
    LOSS_BY=nft
  fi
fi
if [ "$CASE" = slowlink ]; then
  # agent host a behind a slow link: a token bucket of 1 Mbit/s (16 kB burst) with a 4 kB queue; what
  # overflows the queue is dropped, so the link's own congestion makes the loss
  ip netns exec "$(ns_of a)" tc qdisc add dev "$IF" root tbf rate 1mbit burst 16kb limit 4kb 2>"$WORK/tc.err" ||
    { echo "SKIP: no tc tbf ($(head -1 "$WORK/tc.err"))"; exit 77; }
  LOSS_BY=tbf
fi

SSH_TARGET=root@10.213.0.2
if [ "$SSH" = 1 ]; then
  # a real sshd on host a: key login only, for this run's key; nothing of the system's ssh set-up used
  ssh-keygen -q -t ed25519 -N '' -f "$WORK/host_key"
  ssh-keygen -q -t ed25519 -N '' -f "$WORK/user_key"
  cp "$WORK/user_key.pub" "$WORK/authorized_keys"
  printf '%s\n' "ListenAddress 10.213.0.2" "Port 22" "HostKey $WORK/host_key" \
    "AuthorizedKeysFile $WORK/authorized_keys" "PermitRootLogin prohibit-password" "PasswordAuthentication no" \
    "KbdInteractiveAuthentication no" "UsePAM no" "StrictModes no" "PidFile $WORK/sshd.pid" > "$WORK/sshd_config"
  [ -d /run/sshd ] || { mkdir -p /run/sshd; made_run_sshd=1; }  # sshd's privilege-separation directory
  ip netns exec "$(ns_of a)" /usr/sbin/sshd -D -e -f "$WORK/sshd_config" 2>"$WORK/sshd.log" &
  sshd_pid=$!
  # the orchestrator's ssh: this run's key and known-hosts file (the launcher finds `ssh` on PATH)
  mkdir -p "$WORK/bin"
  printf '%s\n' '#!/bin/sh' "exec /usr/bin/ssh -F /dev/null -i '$WORK/user_key' -o IdentitiesOnly=yes \
-o UserKnownHostsFile='$WORK/known_hosts' -o StrictHostKeyChecking=accept-new -o LogLevel=ERROR \"\$@\"" \
    > "$WORK/bin/ssh"
  chmod +x "$WORK/bin/ssh"
  up=0
  for _ in $(seq 100); do
    if ip netns exec "$(ns_of w)" "$WORK/bin/ssh" -o BatchMode=yes -o ConnectTimeout=2 "$SSH_TARGET" true 2>/dev/null; then
      up=1
      break
    fi
    kill -0 "$sshd_pid" 2>/dev/null || { cat "$WORK/sshd.log" >&2; fail "sshd exited"; }
    sleep 0.1
  done
  [ "$up" = 1 ] || { cat "$WORK/sshd.log" >&2; fail "no ssh login to $SSH_TARGET from host w"; }
fi

# ---- the config: the given one, placed on the three hosts ----
cfg=$WORK/net.yaml
scen=$(sed -n 's/^  scenario_file: *\([^ #]*\).*/\1/p' "$CONFIG")
case "$scen" in /*) ;; *) scen=$(cd "$(dirname "$CONFIG")" && realpath "$scen") ;; esac
sed -e "s#^  scenario_file: .*#  scenario_file: $scen#" -e '/^testbed:/,$ { /^  wall_clock_limit_s:/d; /^  output:/d }' \
    -e '/^output:/,$d' "$CONFIG" > "$cfg"
grep -q '^testbed:' "$cfg" || echo "testbed:" >> "$cfg"
hosts_block="  wall_clock_limit_s: 300\n  hosts:\n"
i=0
for h in "${HOSTS[@]}"; do
  i=$((i + 1))
  launcher="netns $(ns_of $h)"; extra=""
  if [ "$SSH" = 1 ]; then  # the orchestrator runs on host w; host a's processes come through sshd
    [ "$h" = w ] && launcher=local
    [ "$h" = a ] && { launcher="ssh $SSH_TARGET"; extra=", bin_dir: $(dirname "$(realpath "$MRTB")")"; }
  fi
  hosts_block+="    - {name: $h, launcher: $launcher, interface: $IF, address: 10.213.0.$i$extra}\n"
done
if [ "$CASE" = ssh_world ]; then
  hosts_block+="  world_host: a\n  agent_hosts: [w, b]"
else
  hosts_block+="  world_host: w\n  agent_hosts: [a, b]"
fi
sed -i "/^testbed:/a\\$hosts_block" "$cfg"

run_on_w=()
[ "$SSH" = 1 ] && run_on_w=(ip netns exec "$(ns_of w)" env "PATH=$WORK/bin:$PATH")
"${run_on_w[@]}" "$MRTB" run "$cfg" --out "$WORK/dds" --quiet > "$WORK/dds.txt" 2>&1 || { cat "$WORK/dds.txt" >&2; fail "DDS run over namespaces failed"; }
"$MRTB" run "$cfg" --transport inproc --out "$WORK/inproc" --quiet > "$WORK/inproc.txt" 2>&1 || { cat "$WORK/inproc.txt" >&2; fail "in-process run failed"; }

# ---- the same tables ----
for t in trial_summary system_performance robot_performance target_performance link_performance; do
  [ -s "$WORK/dds/$t.csv" ] || fail "$t.csv missing"
  cmp -s "$WORK/dds/$t.csv" "$WORK/inproc/$t.csv" || { diff "$WORK/dds/$t.csv" "$WORK/inproc/$t.csv" | head -5 >&2; fail "$t.csv differs from in-process"; }
done
grep -q ',ok,' "$WORK/dds/trial_summary.csv" || fail "no trial ok"
# a row (not the header, which names the error column) whose status is error
tail -n +2 "$WORK/dds/trial_summary.csv" | grep -q ',error,' && fail "a trial failed"

# ---- it really ran on the three hosts, over their veth interfaces ----
t0=$WORK/dds/trials/trial_0
for h in "${HOSTS[@]}"; do
  x=$t0/cyclonedds-$h.xml
  [ -f "$x" ] || fail "no $x"
  grep -q "<NetworkInterface name=\"$IF\" />" "$x" || fail "$x: not on $IF"
  grep -q '127.0.0.1' "$x" && fail "$x: loopback peer"
  grep -q '<AllowMulticast>false</AllowMulticast>' "$x" || fail "$x: multicast allowed"
  # the namespace's own UDP counters: it sent and received testbed traffic
  out=$(ip netns exec "$(ns_of $h)" awk '/^Udp:/ { n++; if (n == 2) print $2, $5 }' /proc/net/snmp)
  set -- $out
  [ "${1:-0}" -gt 100 ] && [ "${2:-0}" -gt 100 ] || fail "host $h: too little UDP traffic (in ${1:-0}, out ${2:-0})"
  echo "host $h: UDP datagrams in $1, out $2"
done

# ---- no process left in any of our namespaces (but the test's own sshd) ----
for ns in "${made_ns[@]}"; do
  left=$(ip netns pids "$ns" | grep -v -x "${sshd_pid:-none}" || true)
  [ -z "$left" ] || fail "processes left in $ns: $left"
done

# ---- ssh: host a's processes were started through sshd, each recorded its remote process group ----
if [ "$CASE" = ssh ]; then
  n=$(find "$t0" -maxdepth 1 -name '.a-*.pgid' | wc -l)
  echo "ssh on host a: $n agent(s) started through sshd (remote process-group files in the trial's work dir)"
  [ "$n" -ge 1 ] || fail "no agent was launched through ssh"
fi
if [ "$CASE" = ssh_world ]; then
  # process 0 is the world; it took every trial of its session over the ssh session's stdio
  [ -f "$t0/.a-0.pgid" ] || fail "the world was not launched through ssh"
  cat "$WORK"/dds/trials/trial_*/world.log | grep -q "session ends after" || fail "no world log has an orderly session end"
  echo "ssh on host a: the world, started through sshd, served $(grep -c ',ok,' "$WORK/dds/trial_summary.csv") trials"
fi
if [ "$SSH" = 1 ]; then
  grep -q "Accepted publickey for root" "$WORK/sshd.log" || fail "sshd logged no key login"
fi

# ---- netem / slowlink: the kernel dropped packets, Cyclone retransmitted them, the outcome did not change ----
if [ -n "$LOSS_BY" ]; then
  if [ "$LOSS_BY" = nft ]; then
    drops=$(ip netns exec "$(ns_of a)" nft list table netdev mrtb_loss | sed -n 's/.*counter packets \([0-9]*\).*/\1/p' | head -1)
  else
    drops=$(ip netns exec "$(ns_of a)" tc -s qdisc show dev "$IF" | sed -n 's/.*dropped \([0-9]*\).*/\1/p' | head -1)
  fi
  echo "$LOSS_BY on host a: ${drops:-0} packets dropped by the kernel"
  [ "${drops:-0}" -gt 0 ] || fail "$LOSS_BY dropped nothing"
  # processes.yaml per trial: rexmit_bytes per process; the agents on host a (agent_00, agent_02) resend
  rex=$(cat "$WORK"/dds/trials/trial_*/processes.yaml | awk '/name: agent_0[02]/ { a = 1 } /name: (world|agent_0[13])/ { a = 0 } a && /rexmit_bytes:/ { s += $2 } END { print s + 0 }')
  echo "bytes retransmitted by the processes on host a (Cyclone's statistics, processes.yaml): $rex"
  [ "$rex" -gt 0 ] || fail "no retransmission counted in processes.yaml"
fi
echo "PASS ($CASE): $(grep -c ',ok,' "$WORK/dds/trial_summary.csv") trials over 3 namespaces equal to in-process"
