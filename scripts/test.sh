#!/usr/bin/env bash
# Installs dependencies, builds lisar and runs every test (the README's test command).
# LISAR_DATA points at the real-data folder (../shared/data); without it those tests skip.
set -euo pipefail
cd "$(dirname "$0")/.."
# ctest runs each test inside the build tree: a relative data path would point nowhere there.
if [ -n "${LISAR_DATA:-}" ]; then
  LISAR_DATA="$(cd "$LISAR_DATA" && pwd)" || { echo "LISAR_DATA=$LISAR_DATA: no such folder" >&2; exit 2; }
  export LISAR_DATA
fi
scripts/install-deps.sh
# ccache: paths relative to the checkout, so another clone of the same tree hits the cache.
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLISAR_BUILD_TESTS=ON -DLISAR_BUILD_BENCH=ON
cmake --build build -j"$(nproc)"
# The LAS reader's tests again under AddressSanitizer + UBSan (one extra small build tree).
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DLISAR_SANITIZE=ON \
  -DLISAR_BUILD_BENCH=OFF
cmake --build build-asan -j"$(nproc)" --target test_lidar
# A single-node Slurm for the batch tests (they skip with a message without one).
scripts/slurm-start.sh || echo "Slurm not started: the Slurm tests will skip"
ctest --test-dir build --output-on-failure -j"$(nproc)"
ctest --test-dir build-asan --output-on-failure -j"$(nproc)" -R '^(Las|Laz|Pcl|Io)'
