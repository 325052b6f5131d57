#!/usr/bin/env bash
# Configures and builds SpaceMind into build/ (Ninja, ccache when present). Installs missing system
# packages first. Extra arguments are passed to the build (e.g. a target name).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
# The web console embeds uPlot from npm (ground/web/package-lock.json); configure stops without it.
if [ ! -d ground/web/node_modules/uplot ]; then
  npm ci --prefix ground/web --no-audit --no-fund --loglevel=error
fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
if [ $# -gt 0 ]; then
  cmake --build build --target "$@"
else
  cmake --build build
fi
