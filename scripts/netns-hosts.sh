#!/usr/bin/env bash
# Emulated hosts on this machine: network namespaces joined by veth pairs to a bridge, for trying
# `testbed.hosts` (docs/testbed.md "Hosts") without other machines. Needs root and iproute2.
#
#   scripts/netns-hosts.sh create N [NAME]   # namespaces NAME-1 .. NAME-N (hosts) and NAME-sw (switch)
#   scripts/netns-hosts.sh delete [NAME]     # ends every process inside them, deletes them
#   scripts/netns-hosts.sh list [NAME]       # the hosts, their interface and address
#
# NAME defaults to mrtb-hosts. Host i has interface veth0 with address 10.213.0.i/24 (N <= 250); the
# switch namespace holds the bridge (mrtb-br) and the other veth ends. Nothing is created outside the
# namespaces: the addresses exist only inside them, so traffic between hosts never leaves the machine.
# `create` prints a testbed.hosts block for the hosts. `delete` removes only namespaces this script
# made (NAME-sw with its bridge mrtb-br, and NAME-<number>).
set -euo pipefail

usage() {
  sed -n '5,7p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}
cmd=${1:-}
[[ -n "$cmd" ]] || usage
shift
fail() { echo "netns-hosts.sh: $1" >&2; exit "${2:-1}"; }
need_root() {
  [[ $(id -u) -eq 0 ]] || fail "needs root (network namespaces)" 2
  command -v ip >/dev/null || fail "needs iproute2 (ip)" 2
}
check_name() {
  [[ "$1" =~ ^[A-Za-z0-9][A-Za-z0-9_.-]{0,30}$ ]] || fail "NAME must be letters, digits, '.', '_' or '-' (got '$1')" 2
}
ours() { ip netns list 2>/dev/null | awk '{print $1}' | grep -E "^$1-([0-9]+|sw)\$" || true; }
is_ours() {  # the switch namespace carries our bridge
  ip -n "$1-sw" link show mrtb-br >/dev/null 2>&1
}

case "$cmd" in
  create)
    n=${1:-}
    name=${2:-mrtb-hosts}
    [[ "$n" =~ ^[0-9]+$ ]] && ((n >= 1 && n <= 250)) || fail "create: N must be 1..250 (got '${n}')" 2
    check_name "$name"
    need_root
    [[ -z "$(ours "$name")" ]] || fail "namespaces $name-* exist already (scripts/netns-hosts.sh delete $name)" 2
    made=()
    undo() { for ns in "${made[@]}"; do ip netns del "$ns" 2>/dev/null || true; done; }
    trap 'rc=$?; [[ $rc -eq 0 ]] || undo' EXIT
    sw=$name-sw
    ip netns add "$sw"; made+=("$sw")
    ip -n "$sw" link set lo up
    ip -n "$sw" link add mrtb-br type bridge
    ip -n "$sw" link set mrtb-br up
    for ((i = 1; i <= n; i++)); do
      ns=$name-$i
      ip netns add "$ns"; made+=("$ns")
      ip -n "$ns" link set lo up  # the kernel delivers to a host's own address through lo
      ip link add veth0 netns "$ns" type veth peer name "p$i" netns "$sw"
      ip -n "$sw" link set "p$i" master mrtb-br up
      ip -n "$ns" addr add "10.213.0.$i/24" dev veth0
      ip -n "$ns" link set veth0 up
    done
    trap - EXIT
    echo "created $n hosts: namespaces $name-1 .. $name-$n (switch $sw); for a config:"
    echo "testbed:"
    echo "  hosts:"
    for ((i = 1; i <= n; i++)); do
      echo "    - {name: h$i, launcher: netns $name-$i, interface: veth0, address: 10.213.0.$i}"
    done
    ;;
  delete)
    name=${1:-mrtb-hosts}
    check_name "$name"
    need_root
    spaces=$(ours "$name")
    [[ -n "$spaces" ]] || { echo "no namespaces $name-*"; exit 0; }
    is_ours "$name" || fail "$name-sw has no bridge mrtb-br: not made by this script; left alone" 2
    for ns in $spaces; do  # every process inside first (a straggler of a failed run)
      pids=$(ip netns pids "$ns" 2>/dev/null || true)
      [[ -z "$pids" ]] || kill -9 $pids 2>/dev/null || true
    done
    for ns in $spaces; do ip netns del "$ns"; done  # with its veth ends and the bridge
    echo "deleted $(wc -w <<< "$spaces") namespaces $name-*"
    ;;
  list)
    name=${1:-mrtb-hosts}
    check_name "$name"
    need_root
    for ns in $(ours "$name" | sort -t- -k2 -n); do
      [[ "$ns" == "$name-sw" ]] && continue
      addr=$(ip -n "$ns" -4 -o addr show dev veth0 2>/dev/null | awk '{print $4}')
      echo "$ns veth0 ${addr:-none} processes: $(ip netns pids "$ns" | wc -l)"
    done
    ;;
  *) usage ;;
esac
