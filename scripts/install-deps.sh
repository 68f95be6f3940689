#!/usr/bin/env bash
# Installs every Debian 12 package lisar needs to build, test and run.
# Usage: sudo scripts/install-deps.sh   (as root on CI; idempotent)
set -euo pipefail
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive
packages=(
  build-essential cmake ninja-build ccache pkg-config git
  libpcl-dev libcgal-dev libflann-dev libgeographiclib-dev
  libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri libgbm1 mesa-utils
  libopenexr-dev libgdal-dev gdal-bin libproj-dev proj-bin
  libcli11-dev nlohmann-json3-dev libgtest-dev libgmock-dev libpng-dev zlib1g-dev
  libeigen3-dev libboost-dev
  libembree-dev  # traced multi-bounce paths (simulate)
  chromium  # the report's browser test (headless)
  munge slurmctld slurmd slurm-client
  gnuplot-nox  # bench/plot_tradeoffs.sh only
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
