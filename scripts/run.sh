#!/usr/bin/env bash
# The main job. Installs what is missing, builds, and runs the demo deployment
# (deployment/demo.xml: redis-server, a camera process, a consumer process, health) for 20 s,
# then stops it cleanly. Later issues replace this with a closed-loop episode on the simulator.
# Arguments are passed to `spacemind launch` (e.g. --duration 0 to run until Ctrl-C).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh spacemind sm-ground-listen
if [ $# -eq 0 ]; then set -- --duration 20; fi
exec build/bin/spacemind launch deployment/demo.xml "$@"
