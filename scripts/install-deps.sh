#!/usr/bin/env bash
# Installs the Debian packages the build needs. Idempotent; silent when everything is present.
set -euo pipefail
PKGS=(cmake g++ ninja-build pkg-config cyclonedds-dev cyclonedds-tools libyaml-cpp-dev libspdlog-dev
      libeigen3-dev libgtest-dev libgmock-dev libcli11-dev gnuplot-nox procps iproute2
      libncurses-dev tmux)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "install-deps: installing ${missing[*]}" >&2
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq >/dev/null
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
