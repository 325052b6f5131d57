#!/usr/bin/env bash
# Bus benchmark: Fast DDS (SpaceMind bus API) and Cyclone DDS (C API), each with the shipped tuned
# loopback profile and with vendor-default sizes, on loopback only. Builds what it needs.
#   bench/run_bus_bench.sh [SECONDS_PER_THROUGHPUT_RUN]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-5}"
cmake -S . -B build -G Ninja >/dev/null
cmake --build build --target bus_bench bus_bench_cyclone sm-bus-echo >/dev/null
P="$PWD/deployment/profiles"
export MALLOC_TRIM_THRESHOLD_=268435456 MALLOC_MMAP_THRESHOLD_=268435456 MALLOC_TOP_PAD_=67108864
build/bin/bus_bench --profile "$P/fastdds_loopback.xml" --label "fastdds tuned" --seconds "$secs"
build/bin/bus_bench --profile "$P/fastdds_loopback_untuned.xml" --label "fastdds untuned" --seconds "$secs"
CYCLONEDDS_URI="file://$P/cyclonedds_loopback.xml" build/bin/bus_bench_cyclone --label "cyclonedds tuned" --seconds "$secs"
CYCLONEDDS_URI="file://$P/cyclonedds_loopback_untuned.xml" build/bin/bus_bench_cyclone --label "cyclonedds untuned" --seconds "$secs"
