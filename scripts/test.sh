#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds, runs every test with ctest, then the
# fault matrix.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=lib/stage.sh
source scripts/lib/stage.sh
stage "install packages" scripts/install-deps.sh
stage "build" scripts/build.sh
# The official MCP client used by tests/programs/test_mcp.cpp and the official MCAP readers used by
# tests/libs/test_mcap.cpp, and playwright-core driving the ground console in chromium (tests/ground_browser)
# (versions pinned by package-lock.json).
# Without the registry those tests skip with a message saying so; nothing else depends on them.
if command -v npm >/dev/null 2>&1; then
  npm_tests() {
    for d in tests/mcp_client tests/conformance tests/ground_js tests/ground_browser; do
      npm ci --prefix "$d" --no-audit --no-fund --loglevel=error || echo "test.sh: npm ci in $d failed; its tests will be skipped"
    done
  }
  stage "npm packages of the tests" npm_tests
fi
# Every test but the fault matrix's rows, which then run one by one (each kills or stops a process
# of a whole deployment) and print their table (scripts/fault-matrix.sh).
status=0
stage "ctest" bash -c 'cd build && ctest -j2 --output-on-failure --timeout 300 -LE fault' || status=$?
stage "fault matrix" scripts/fault-matrix.sh build || status=$?
exit $status
