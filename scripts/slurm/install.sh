#!/usr/bin/env bash
# Install the Debian packages for a single-node Slurm cluster (slurm-wlm, munge).
# Idempotent: exits at once when the binaries are already there.
# Usage: scripts/slurm/install.sh   (needs root when something is missing)
set -euo pipefail

die() { echo "slurm/install.sh: error: $*" >&2; exit 1; }

missing=()
for bin in sbatch slurmctld slurmd munged; do
    command -v "$bin" >/dev/null 2>&1 || missing+=("$bin")
done
if [ "${#missing[@]}" -eq 0 ]; then
    echo "slurm/install.sh: slurm and munge already installed"
    exit 0
fi

[ "$(id -u)" -eq 0 ] || die "missing ${missing[*]}; run as root to apt-get install slurm-wlm munge"

echo "slurm/install.sh: installing slurm-wlm munge (missing: ${missing[*]})"
export DEBIAN_FRONTEND=noninteractive
apt-get update || die "apt-get update failed"
apt-get install -y --no-install-recommends slurm-wlm munge || die "apt-get install slurm-wlm munge failed"

for bin in sbatch slurmctld slurmd munged; do
    command -v "$bin" >/dev/null 2>&1 || die "$bin still missing after install"
done
echo "slurm/install.sh: installed slurm-wlm $(dpkg-query -W -f='${Version}' slurm-wlm)"
