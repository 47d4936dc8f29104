#!/usr/bin/env bash
# Installs the Debian packages of a private single-node Slurm cluster (the `cluster` test,
# tests/cluster/slurm_campaign_test.sh): slurm-wlm (slurmctld, slurmd, client commands) and munge.
# Idempotent; silent when everything is present. No service is enabled or started: the test starts
# its own daemons with their own configuration in a temporary folder.
set -euo pipefail
PKGS=(slurm-wlm munge)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "install-slurm: installing ${missing[*]}" >&2
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
# Package scripts must not start the distribution's munge/slurm services (no init system here, and
# on a developer machine the test must not touch the system's own daemons).
POLICY=/usr/sbin/policy-rc.d
ADDED_POLICY=0
if [ ! -e "$POLICY" ]; then
  printf '#!/bin/sh\nexit 101\n' | $SUDO tee "$POLICY" >/dev/null
  $SUDO chmod 755 "$POLICY"
  ADDED_POLICY=1
fi
trap '[ "$ADDED_POLICY" = 1 ] && $SUDO rm -f "$POLICY"' EXIT
$SUDO apt-get update -qq >/dev/null || true
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
