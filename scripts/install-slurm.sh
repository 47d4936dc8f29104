#!/usr/bin/env bash
# Installs the Debian packages of a private single-node Slurm cluster (the `cluster` test,
# tests/cluster/slurm_campaign_test.sh): slurm-wlm (slurmctld, slurmd, client commands) and munge.
# No service is enabled or started (install-packages.sh): the test starts its own daemons with
# their own configuration in a temporary folder.
set -euo pipefail
exec bash "$(dirname "$0")/install-packages.sh" slurm-wlm munge
