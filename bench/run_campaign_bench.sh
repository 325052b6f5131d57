#!/usr/bin/env bash
# Campaign throughput, with the stand-in (a rule-based pilot, not a VLM):
#  1. cold (each episode launches and tears down its deployment) and warm (one deployment per job
#     flies episode after episode): episodes per minute and per-episode set-up (median, p99) for
#     --jobs 1 and 2;
#  2. a shared endpoint shaped like a served VLM (1.5 s per call, 8 calls at once): episodes per
#     hour against --jobs 1, 2, 4, 8 (warm).
# Usage: bench/run_campaign_bench.sh [EPISODES]   (default 20 for part 1; part 2 runs 8 per setting)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BIN="$ROOT/build/bin"
N="${1:-20}"
WORK="$(mktemp -d /tmp/spacemind-campaign-bench-XXXXXX)"
trap 'kill $STANDIN_PID 2>/dev/null || true; rm -rf "$WORK"' EXIT
STANDIN_PID=

figure() {  # campaign folder -> "episodes/min setup-median setup-p99"
  "$BIN/spacemind" campaign report "$1" > /dev/null
  awk -F, '/episodes per minute/ {epm=$NF} /set-up, median/ {med=$NF} /set-up, p99/ {p99=$NF} END {print epm, med, p99}' "$1/report/timing.csv"
}

cat > "$WORK/cold.yaml" <<YAML
name: bench-cold
args: {task: rendezvous-hold-front, satellite: CAPSTONE, mode: standard, condition: C1}
repetitions: $N
YAML
echo "== $N rendezvous episodes (stand-in, not a VLM) =="
printf "%-6s %-8s %16s %18s %15s %10s\n" path jobs "episodes/min" "set-up median s" "set-up p99 s" "wall s"
for path in cold warm; do
  for j in 1 2; do
    flag=(); [ "$path" = cold ] && flag=(--cold)
    start=$(date +%s.%N)
    "$BIN/spacemind" campaign run "$WORK/cold.yaml" --jobs "$j" "${flag[@]}" --out "$WORK/$path-$j" > "$WORK/$path-$j.log"
    end=$(date +%s.%N)
    read -r epm med p99 < <(figure "$WORK/$path-$j")
    printf "%-6s %-8s %16s %18s %15s %10.1f\n" "$path" "$j" "$epm" "$med" "$p99" "$(awk "BEGIN {print $end - $start}")"
  done
done

echo
echo "== one shared endpoint: 1.5 s per call, 8 calls at once; 8 episodes per setting =="
"$BIN/sm-vlm-standin" --port 0 --port-file "$WORK/port" --latency-s 1.5 --concurrency 8 > "$WORK/standin.log" 2>&1 &
STANDIN_PID=$!
for _ in $(seq 100); do [ -s "$WORK/port" ] && break; sleep 0.1; done  # waiting for a program to write its port
PORT="$(cat "$WORK/port")"
cat > "$WORK/served.yaml" <<YAML
name: bench-served
args: {task: rendezvous-hold-front, satellite: CAPSTONE, mode: standard, condition: C1}
repetitions: 8
YAML
printf "%-8s %16s %10s\n" jobs "episodes/hour" "wall s"
for j in 1 2 4 8; do
  start=$(date +%s.%N)
  "$BIN/spacemind" campaign run "$WORK/served.yaml" --jobs "$j" --out "$WORK/served-$j" --vlm-url "http://127.0.0.1:$PORT/v1" --model standin > "$WORK/served-$j.log"
  end=$(date +%s.%N)
  wall=$(awk "BEGIN {print $end - $start}")
  printf "%-8s %16.0f %10.1f\n" "$j" "$(awk "BEGIN {print 8 * 3600 / $wall}")" "$wall"
done
