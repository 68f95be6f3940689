#!/usr/bin/env bash
# The main job: installs dependencies, builds lisar, and runs it on the built-in default
# (a synthetic city). Outputs land in out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/lisar-ccache}"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLISAR_BUILD_TESTS=OFF \
  -DLISAR_BUILD_BENCH=OFF
cmake --build build -j"$(nproc)" --target lisar
out=out/demo
mkdir -p "$out"
build/tools/lisar synth -o "$out/city"
build/tools/lisar info "$out/city/cloud.las"
echo "outputs in $out/"
