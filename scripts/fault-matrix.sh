#!/usr/bin/env bash
# The fault matrix (issue 16 item 3): runs tests/system/test_faults.cpp (sm_fault_tests) row by row from a
# build folder and prints the table: row | fault | expected outcome (stated in the test) | observed
# | time s | pass/FAIL. Exit 0 when every row passed (or was skipped with its reason), else 1.
#
#   scripts/fault-matrix.sh [BUILD_DIR] [--filter GTEST_PATTERN]     (BUILD_DIR default: build)
#
# The tests need root for the full-disk row (a tmpfs mount; skipped with a message otherwise).
set -u
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="build"
filter="FaultMatrix.*"
while [ $# -gt 0 ]; do
  case "$1" in
    --filter) filter="$2"; shift 2 ;;
    -h|--help) sed -n 2,8p "$0"; exit 0 ;;
    *) build="$1"; shift ;;
  esac
done
case "$build" in /*) ;; *) build="$here/$build" ;; esac
exe="$build/tests/sm_fault_tests"
if [ ! -x "$exe" ]; then
  echo "fault-matrix: $exe not found (cmake --build $build --target sm_fault_tests)" >&2
  exit 2
fi
log="$(mktemp -t fault-matrix.XXXXXX)"
trap 'rm -f "$log"' EXIT

tests=$("$exe" --gtest_list_tests --gtest_filter="$filter" | awk '/^[^ ]/ {suite=$1} /^  / {print suite $1}')
start=$(date +%s)
rows=()
failed=0
for t in $tests; do
  # one test per process, as ctest runs them; a row that does not report is a FAIL
  timeout 300 "$exe" --gtest_filter="$t" >"$log" 2>&1
  rc=$?
  line=$(grep -a '^FAULT-ROW|' "$log" | tail -1)
  if [ -z "$line" ]; then
    line="FAULT-ROW|$t|?|?|no result (exit $rc)|?|FAIL"
  fi
  verdict=${line##*|}
  if [ "$verdict" = "pass" ] && [ $rc -ne 0 ]; then line="${line%|*}|FAIL"; verdict=FAIL; fi
  [ "$verdict" = "FAIL" ] && failed=$((failed + 1))
  rows+=("$line")
  if [ "$verdict" = "FAIL" ]; then
    echo "---- $t failed; its output (tail):" >&2
    tail -40 "$log" >&2
  fi
done
total=$(( $(date +%s) - start ))

printf '%s\n' "${rows[@]}" | awk -F'|' -v total="$total" -v failed="$failed" '
  { n++; r[n]=$2; f[n]=$3; e[n]=$4; o[n]=$5; s[n]=$6; p[n]=$7
    if (length($2) > w1) w1 = length($2); if (length($3) > w2) w2 = length($3)
    if (length($4) > w3) w3 = length($4); if (length($5) > w4) w4 = length($5) }
  END {
    if (w1 < 3) w1 = 3; if (w2 < 5) w2 = 5; if (w3 < 8) w3 = 8; if (w4 < 8) w4 = 8
    fmt = "| %-" w1 "s | %-" w2 "s | %-" w3 "s | %-" w4 "s | %6s | %-9s |\n"
    printf fmt, "row", "fault", "expected", "observed", "time s", "pass/FAIL"
    printf fmt, "---", "-----", "--------", "--------", "------", "---------"
    for (i = 1; i <= n; i++) printf fmt, r[i], f[i], e[i], o[i], s[i], p[i]
    printf "\n%d row(s), %d FAIL, total %d s\n", n, failed, total
  }'
[ "$failed" -eq 0 ]
