#!/usr/bin/env bash
# The fuzz targets of fuzz/ under libFuzzer + ASan + UBSan: scripts/fuzz.sh [SECONDS] [TARGET...]
#   SECONDS  per target (default 60); TARGET: some of fuzz/targets/<name>.cpp (default: all)
# Installs nothing: needs clang and libFuzzer (clang, libfuzzer-14-dev: scripts/install-deps.sh).
# Configures build-fuzz/ with CC=clang CXX=clang++ and -fsanitize=fuzzer-no-link,address,undefined,
# builds only the fuzz targets, runs each on a writable copy of its seeds (build-fuzz/corpus/<name>,
# kept between runs, so the corpus grows) and prints one row per target. A crash input lands in
# build-fuzz/crashes/<name>-*: copy it to fuzz/regressions/<name>/ with the fix, and the normal
# suite replays it from then on (ctest -R Fuzz.). Exit 1 when any target crashed, naming the files.
set -uo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
case "$seconds" in '' | *[!0-9]*) echo "usage: scripts/fuzz.sh [SECONDS] [TARGET...]" >&2; exit 64 ;; esac
dir=build-fuzz

if ! command -v clang >/dev/null 2>&1 || ! command -v clang++ >/dev/null 2>&1; then
  echo "fuzz.sh: clang is missing (apt-get install clang libfuzzer-14-dev, or scripts/install-deps.sh)" >&2
  exit 2
fi
if ! echo 'extern "C" int LLVMFuzzerTestOneInput(const char*, unsigned long) { return 0; }' |
    clang++ -x c++ -fsanitize=fuzzer,address,undefined -o /dev/null - >/dev/null 2>&1; then
  echo "fuzz.sh: clang cannot link a libFuzzer program (apt-get install libfuzzer-14-dev, or scripts/install-deps.sh)" >&2
  exit 2
fi

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for f in fuzz/targets/*.cpp; do targets+=("$(basename "$f" .cpp)"); done
fi
for t in "${targets[@]}"; do
  [ -f "fuzz/targets/$t.cpp" ] || { echo "fuzz.sh: no target '$t' (fuzz/targets/$t.cpp)" >&2; exit 64; }
done

flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
build_start=$(date +%s)
CC=clang CXX=clang++ cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPACEMIND_BUILD_FUZZ=ON \
  -DSPACEMIND_BUILD_TESTS=OFF -DSPACEMIND_BUILD_BENCH=OFF \
  -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" >"$dir.configure.log" 2>&1 ||
  { cat "$dir.configure.log" >&2; echo "fuzz.sh: configure failed" >&2; exit 2; }
mv "$dir.configure.log" "$dir/configure.log"
build_targets=()
for t in "${targets[@]}"; do build_targets+=("fuzz-$t"); done
cmake --build "$dir" -j"${FUZZ_JOBS:-2}" --target "${build_targets[@]}" || { echo "fuzz.sh: build failed" >&2; exit 2; }
echo "fuzz.sh: build $(( $(date +%s) - build_start )) s"

# halt_on_error: the first report is a crash; leaks are found at the end of each input's run
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:allocator_may_return_null=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
mkdir -p "$dir/crashes" "$dir/logs"
rows=()
crashed=()
for t in "${targets[@]}"; do
  corpus="$dir/corpus/$t"
  mkdir -p "$corpus"
  [ -d "fuzz/corpus/$t" ] && cp -n fuzz/corpus/"$t"/* "$corpus"/ 2>/dev/null
  before=$(ls "$dir"/crashes/ | grep -c "^$t-" || true)
  log="$dir/logs/$t.log"
  start=$(date +%s)
  "$dir/fuzz/fuzz-$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
    -artifact_prefix="$dir/crashes/$t-" "$corpus" >"$log" 2>&1
  rc=$?
  took=$(( $(date +%s) - start ))
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  [ -n "$execs" ] || execs=$(sed -n 's/^#\([0-9]*\).*DONE.*/\1/p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  [ -n "$rate" ] || rate=$(sed -n 's/.*DONE.* exec\/s: \([0-9]*\).*/\1/p' "$log" | tail -1)
  files=$(find "$corpus" -type f | wc -l)
  new=$(ls "$dir"/crashes/ | grep "^$t-" | tail -n +"$((before + 1))" || true)
  count=$(echo -n "$new" | grep -c . || true)
  if [ "$rc" -ne 0 ] && [ "$count" -eq 0 ]; then count="rc=$rc"; fi
  if [ "$rc" -ne 0 ] || [ "$count" != 0 ]; then
    crashed+=("$t: $(echo "$new" | sed "s|^|$dir/crashes/|" | tr '\n' ' ')(log $log)")
  fi
  rows+=("$(printf '%-16s | %7s | %11s | %7s | %12s | %s' "$t" "$took" "${execs:-?}" "${rate:-?}" "$files" "$count")")
done

printf '%-16s | %7s | %11s | %7s | %12s | %s\n' target seconds executions exec/s "corpus files" crashes
for r in "${rows[@]}"; do echo "$r"; done
if [ ${#crashed[@]} -gt 0 ]; then
  echo "fuzz.sh: crashes:"
  for c in "${crashed[@]}"; do echo "  $c"; done
  exit 1
fi
