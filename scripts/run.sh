#!/usr/bin/env bash
# The main job: one closed-loop episode on the embedded simulator. Installs what is missing,
# builds, and runs `spacemind run` (deployment/episode.xml: redis-server, sm-sim, the stand-in
# model, gateway_redis, perception, control, knowledge, tools, skill gateway, memory, agent,
# referee, health). Prints one line per step and the referee's outcome; the episode folder lands
# in runs/<episode id>/. Arguments go to `spacemind run`, e.g.
#   scripts/run.sh --task search-then-approach --satellite IBEX --mode react
#   scripts/run.sh --vlm-url http://127.0.0.1:8000/v1 --model vllm-qwen3-vl-8b
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh spacemind sm-sim sm-vlm-standin sm-ground-listen
exec build/bin/spacemind run "$@"
