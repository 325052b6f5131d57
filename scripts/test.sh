#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds, runs every test with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
# The official MCP client used by tests/test_mcp.cpp (versions pinned by package-lock.json).
if command -v npm >/dev/null 2>&1; then
  npm ci --prefix tests/mcp_client --no-audit --no-fund --loglevel=error
  npm ci --prefix tests/conformance --no-audit --no-fund --loglevel=error
fi
cd build
ctest -j2 --output-on-failure --timeout 300
