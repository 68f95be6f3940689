#!/usr/bin/env bash
# The main job: installs dependencies, builds lisar, and runs it on the built-in default
# (a synthetic city). Outputs land in out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
# ccache: paths relative to the checkout, so another clone of the same tree hits the cache.
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLISAR_BUILD_TESTS=OFF \
  -DLISAR_BUILD_BENCH=OFF
cmake --build build -j"$(nproc)" --target lisar
out=out/demo
mkdir -p "$out"
# The scene file: the synthetic city (generated on the fly), a 4-look X-band image at 35 degrees.
cat > "$out/scene.json" <<'JSON'
{
  "input": "synthetic",
  "output": ".",
  "synthetic": {"seed": 1, "extent": 300, "density": 6},
  "sensor": {"incidence_deg": 35, "heading_deg": 0, "look": "right", "band": "X",
             "azimuth_spacing_m": 0.5, "range_spacing_m": 0.5, "looks": 4}
}
JSON
build/tools/lisar run "$out/scene.json"
echo "outputs in $out/ -- open $out/report.html in a browser: every map with its legend, the radar image, the run"
