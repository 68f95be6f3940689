#!/usr/bin/env bash
# Runs every benchmark and prints its table. Usage: bench/run.sh [BUILD_DIR]  (default: build)
# Build first: cmake --build build -j2
set -euo pipefail
build="${1:-build}"
cd "$(dirname "$0")/.."
run() { echo "== $1"; "$build/bench/$1" "${@:2}"; echo; }
run bench_las_read
run bench_render
run bench_mesh
a="${LISAR_DATA:-../shared/data}/las/autzen_trim.las"; if [ -f "$a" ]; then run bench_ground --las "$a" --pmf-points 2e5; else run bench_ground --pmf-points 2e5; fi
if [ -f "$a" ]; then run bench_ground --scenes --las "$a"; else run bench_ground --scenes; fi  # issue 17: the ground table
run bench_batch --extent 200 --extent 400
run bench_synth 1000 10 3 2
run bench_roughness
run bench_tradeoffs --extent 150 --csv "${TMPDIR:-/tmp}/tradeoffs_synthetic.csv"
if [ -f "$a" ]; then run bench_report --las "$a"; else run bench_report; fi
run bench_chain
