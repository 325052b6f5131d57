#!/usr/bin/env bash
# The unit and component tests under a sanitizer: scripts/sanitize.sh asan|tsan [extra ctest args]
#   asan  AddressSanitizer + UndefinedBehaviorSanitizer (LeakSanitizer too), preset asan-ubsan, build-asan/
#   tsan  ThreadSanitizer, preset tsan, build-tsan/
# Installs what is missing, configures and builds the preset (every target, and so every program the
# tests start, is sanitized), runs `ctest -L 'unit|component'` with the options of
# scripts/sanitizers/env.sh and prints one summary line. System tests (whole deployments, episodes,
# campaigns, the browser) are not run here: label `system` in tests/CMakeLists.txt.
# Exit status: ctest's (non-zero when a test, or a sanitizer report in it, failed).
set -euo pipefail
cd "$(dirname "$0")/.."

usage() { echo "usage: scripts/sanitize.sh asan|tsan [extra ctest args]" >&2; exit 64; }
[ $# -ge 1 ] || usage
case "$1" in
  asan) preset=asan-ubsan; dir=build-asan ;;
  tsan) preset=tsan; dir=build-tsan ;;
  *) usage ;;
esac
shift

scripts/install-deps.sh
# As scripts/build.sh and scripts/test.sh: uPlot for the console (configure needs it), and the npm
# packages some component tests use (they skip with a message without them).
if [ ! -d ground/web/node_modules/uplot ]; then
  npm ci --prefix ground/web --no-audit --no-fund --loglevel=error
fi
if command -v npm >/dev/null 2>&1; then
  for d in tests/mcp_client tests/conformance tests/ground_js tests/ground_browser; do
    npm ci --prefix "$d" --no-audit --no-fund --loglevel=error || echo "sanitize.sh: npm ci in $d failed; its tests will be skipped"
  done
fi

# shellcheck source=lib/stage.sh
source scripts/lib/stage.sh
build_start=$(date +%s)
cmake --preset "$preset" >/dev/null
stage "$preset build" cmake --build --preset "$preset" -j2
build_s=$(( $(date +%s) - build_start ))

# shellcheck source=sanitizers/env.sh
source scripts/sanitizers/env.sh
log="$dir/sanitize-ctest.log"
test_start=$(date +%s)
set +e
(cd "$dir" && ctest -L 'unit|component' -j2 --output-on-failure --timeout 600 "$@") 2>&1 | tee "$log"
rc=${PIPESTATUS[0]}
set -e
test_s=$(( $(date +%s) - test_start ))
if [ -n "${SM_STAGES_FILE:-}" ]; then printf '%s\t%s\t%s\n' "$preset ctest" "$test_s" "$rc" >>"$SM_STAGES_FILE"; fi

summary=$(grep -E '^[0-9]+% tests passed, [0-9]+ tests? failed out of [0-9]+' "$log" | tail -1 || true)
total=$(sed -E 's/.* out of ([0-9]+).*/\1/' <<<"$summary")
failed=$(sed -E 's/.*passed, ([0-9]+) tests? failed.*/\1/' <<<"$summary")
echo "sanitize.sh $preset: tests ${total:-?}, failures ${failed:-?}, build ${build_s} s, tests ${test_s} s (log: $log)"
exit "$rc"
