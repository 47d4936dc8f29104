#!/usr/bin/env bash
# Installs the Debian packages the build needs. Idempotent; silent when everything is present.
set -euo pipefail
PKGS=(cmake g++ ninja-build pkg-config cyclonedds-dev cyclonedds-tools libyaml-cpp-dev libspdlog-dev
      libeigen3-dev libgtest-dev libgmock-dev libcli11-dev gnuplot-nox procps iproute2
      libncurses-dev tmux
      python3-dev pybind11-dev python3-pandas python3-matplotlib python3-pytest)
exec bash "$(dirname "$0")/install-packages.sh" "${PKGS[@]}"
