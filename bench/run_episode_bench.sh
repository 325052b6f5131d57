#!/usr/bin/env bash
# Framework overhead per decision step, excluding model time, at 1024x1024: runs rendezvous C1 on
# every satellite in every mode with the stand-in and prints median and p99 of the per-step
# overhead (previous prompt ready -> this prompt ready, minus the model's HTTP time: tool
# execution, simulator capture, Redis, gateway, DDS, memory, prompt and image preparation) and
# the prompt size per step. Usage: bench/run_episode_bench.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-$(mktemp -d /tmp/spacemind-episode-bench-XXXXXX)}
scripts/build.sh spacemind sm-sim sm-vlm-standin episode_stats >/dev/null
for s in CAPSTONE IBEX BioSentinel New_Horizons Huygens; do
  for m in standard react prospective; do
    build/bin/spacemind run --satellite "$s" --mode "$m" --out "$out/$s-$m" >/dev/null || true
  done
done
build/bin/episode_stats "$out"/*/steps.jsonl
