#!/usr/bin/env bash
# Install Slurm (controller, node daemon, clients) and MUNGE from the distribution
# (Debian: slurm-wlm, munge). Needs root. Does nothing when they are installed already.
set -euo pipefail
if command -v sbatch >/dev/null && command -v slurmctld >/dev/null \
    && command -v slurmd >/dev/null && command -v munged >/dev/null; then
    echo "slurm: already installed ($(slurmctld -V))"
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update
apt-get install -y --no-install-recommends slurm-wlm munge
echo "slurm: installed ($(slurmctld -V))"
