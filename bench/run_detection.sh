#!/usr/bin/env bash
# Runs the detection benchmark one model per process (so that peak_rss_MB is that model's), three
# repetitions each, and prints the median rows as CSV.
# Usage: bench/run_detection.sh [BUILD_DIR]   (default build/)
set -euo pipefail
build=${1:-build}
models=(humanoid-2k humanoid-20k humanoid-200k humanoid-2M humanoid-skinned-100k cesium cesium-loop1 cesium-loop2 cesium-loop3)
for m in "${models[@]}"; do
  "$build/bench/detection_bench" --benchmark_filter="/$m/" --benchmark_min_time=0.5 --benchmark_repetitions=3 \
    --benchmark_report_aggregates_only=true --benchmark_format=csv 2>/dev/null | grep -E '_median"' || true
done
