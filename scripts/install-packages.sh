#!/usr/bin/env bash
# Installs the Debian packages named (those missing): the build's (install-deps.sh), and those of
# tests that start their own daemons with their own configuration (the `cluster` test's slurm-wlm and
# munge, install-slurm.sh; the netns `ssh` test's openssh-server) and of tests that need a tool (the
# netns `netem` test's nftables, on a kernel without sch_netem):
#   install-packages.sh PACKAGE...
# Idempotent; silent when everything is present. No service is enabled or started: while the
# packages install, a policy-rc.d that refuses every start is in place (unless one already is), so a
# developer machine's own daemons are never touched and no distribution daemon starts. Another apt or
# dpkg at work (another test installing its packages, unattended-upgrades) is waited for, up to
# MRTB_APT_LOCK_WAIT seconds (default 900), instead of failing at once on its lock.
set -euo pipefail
[ $# -gt 0 ] || { echo "usage: install-packages.sh PACKAGE..." >&2; exit 2; }
missing=()
for p in "$@"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "install-packages: installing ${missing[*]}" >&2
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
POLICY=/usr/sbin/policy-rc.d
ADDED_POLICY=0
if [ ! -e "$POLICY" ]; then
  printf '#!/bin/sh\nexit 101\n' | $SUDO tee "$POLICY" >/dev/null
  $SUDO chmod 755 "$POLICY"
  ADDED_POLICY=1
fi
trap '[ "$ADDED_POLICY" = 1 ] && $SUDO rm -f "$POLICY"' EXIT
WAIT=${MRTB_APT_LOCK_WAIT:-900}
# apt-get waits for dpkg's lock itself (DPkg::Lock::Timeout); the package lists' lock of `update` it
# does not wait for, so that is retried while another holds it.
APT=(apt-get -o "DPkg::Lock::Timeout=$WAIT")
t0=$SECONDS
until out=$($SUDO "${APT[@]}" update -qq 2>&1); do
  if ! grep -q "Could not get lock" <<<"$out" || ((SECONDS - t0 >= WAIT)); then
    echo "$out" >&2
    break  # as before: stale package lists are tried anyway
  fi
  sleep 2
done
$SUDO "${APT[@]}" install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
