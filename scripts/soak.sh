#!/usr/bin/env bash
# The soak (issue 16): N consecutive warm episodes (campaigns/soak.yaml, the stand-in: not a VLM) on
# --jobs workers, while a sampler records, once per interval, the resident memory and open file
# descriptors of every long-lived process of the campaign (runner, workers, their launchers, each
# deployment's redis-server, simulator, model server and component containers) and /dev/shm.
# Then it prints, per process, the figures at the start (after the first episodes, once warm), the
# middle and the end, and checks:
#   - every episode done, no infrastructure failure;
#   - each process's resident memory flat in the second half: end - middle <= max(5 %, 8 MiB). The
#     first half is printed, not judged: it holds the warm-up (a server's worker threads each take a
#     malloc arena the first time they serve a large request; caches fill);
#   - no growth of open descriptors (end <= start + 2) and of /dev/shm (files and bytes at the end
#     of the run <= at its start, once the deployments are up);
#   - no process was restarted or relaunched (a warm deployment keeps its pids);
#   - no orphan: within 15 s of the runner's exit, no process of its session is left.
# Exit 0 when all hold, 1 otherwise.
#   scripts/soak.sh [--episodes N] [--jobs J] [--bin DIR] [--out DIR] [--interval S] [--max-wall S]
# Defaults: 200 episodes, 2 jobs, build/bin, runs/soak, 1 s, 3600 s.
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
episodes=200 jobs=2 bin="$root/build/bin" out="$root/runs/soak" interval=1 max_wall=3600
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) episodes=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --bin) bin=$(cd "$2" && pwd); shift 2 ;;
    --out) out=$2; shift 2 ;;
    --interval) interval=$2; shift 2 ;;
    --max-wall) max_wall=$2; shift 2 ;;
    *) echo "usage: $0 [--episodes N] [--jobs J] [--bin DIR] [--out DIR] [--interval S] [--max-wall S]" >&2; exit 64 ;;
  esac
done
[ -x "$bin/spacemind" ] || { echo "soak: no $bin/spacemind (build first: scripts/build.sh)" >&2; exit 2; }
rm -rf "$out"
mkdir -p "$out"
samples="$out/samples.csv"   # t_s,done,label,pid,rss_kb,fds
shm="$out/shm.csv"           # t_s,done,files,bytes
log="$out/runner.log"
echo "t_s,done,label,pid,rss_kb,fds" > "$samples"
echo "t_s,done,files,bytes" > "$shm"

# /dev/shm is shared with whatever else runs on the machine, so the figures are those of the
# session's own processes: the distinct /dev/shm files they map, and their size.
session_shm() {
  local pids
  pids=$(ps -eo pid=,sid= | awk -v sid="$sid" '$2 == sid { print $1 }')
  for p in $pids; do grep -ho '/dev/shm/.*' "/proc/$p/maps" 2>/dev/null; done | sort -u > "$out/.shm"
  local files bytes=0 f
  files=$(wc -l < "$out/.shm")
  while read -r f; do [ -n "$f" ] && bytes=$((bytes + $(stat -c %s "$f" 2>/dev/null || echo 0))); done < "$out/.shm"
  printf '%s,%s\n' "$files" "$bytes"
}
shm_list() { find /dev/shm -maxdepth 1 -type f 2>/dev/null | sort; }
shm_list > "$out/.shm-before"

# The runner in a session of its own: every process it starts, however deep, keeps that session id.
setsid "$bin/spacemind" campaign run soak --jobs "$jobs" --limit "$episodes" --out "$out/campaign" > "$log" 2>&1 &
runner=$!
sid=$runner
start=$(date +%s.%N)

# Episodes ended so far: their summaries (the runner's log is block-buffered into a file).
done_now() { find "$out/campaign/episodes" -mindepth 2 -maxdepth 2 -name summary.json 2>/dev/null | wc -l; }

# One sample: every process of the session, labelled by role (worker/process) from its command line
# and its ancestry.
sample() {
  local t d
  t=$(awk -v s="$start" -v n="$(date +%s.%N)" 'BEGIN{printf "%.1f", n-s}')
  d=$(done_now)
  ps -eo pid=,ppid=,sid=,rss=,args= | awk -v sid="$sid" '$3 == sid' > "$out/.ps"
  awk -v t="$t" -v d="$d" '
    { pid=$1; ppid[pid]=$2; rss[pid]=$4; $1=$2=$3=$4=""; args[pid]=$0; order[++n]=pid }
    function role(p,   a, m) {
      a = args[p]
      if (a ~ /campaign run/) return "runner"
      if (match(a, /--worker [^ ]+/)) return "worker"
      if (a ~ / launch /) return "launcher"
      if (a ~ /redis-server/) return "redis"
      if (a ~ /sm-vlm-standin/) return "vlm"
      if (a ~ /sm-sim /) return "sim"
      if (match(a, /--process [^ ]+/)) return substr(a, RSTART + 10, RLENGTH - 10)
      if (a ~ /sm-lua-sandbox/) return "lua"
      return "other"
    }
    function worker(p,   a, guard) {
      for (guard = 0; p != "" && guard < 16; guard++) {
        a = args[p]
        if (match(a, /--worker [^ ]+/)) return substr(a, RSTART + 9, RLENGTH - 9)
        p = ppid[p]
      }
      return ""
    }
    END {
      for (i = 1; i <= n; i++) {
        p = order[i]; r = role(p)
        if (r == "other" || r == "lua") continue
        w = worker(p); label = (w == "" ? r : w "/" r)
        print t "," d "," label "," p "," rss[p]
      }
    }' "$out/.ps" | while IFS=, read -r tt dd label pid rss; do
      [ -d "/proc/$pid/fd" ] || continue   # ended between ps and here
      fds=$(ls "/proc/$pid/fd" 2>/dev/null | wc -l)
      [ "$fds" -gt 0 ] && echo "$tt,$dd,$label,$pid,$rss,$fds"
    done >> "$samples"
  echo "$t,$d,$(session_shm)" >> "$shm"
}

deadline=$(( $(date +%s) + max_wall ))
while kill -0 "$runner" 2>/dev/null; do
  sample
  if [ "$(date +%s)" -ge "$deadline" ]; then
    echo "soak: the campaign ran past --max-wall ${max_wall}s; stopping it" >&2
    kill -INT "$runner" 2>/dev/null
    sleep 10
    kill -KILL -- -"$sid" 2>/dev/null
    break
  fi
  sleep "$interval"
done
wait "$runner"
runner_rc=$?
end=$(date +%s.%N)

# Orphans: anything of the session still alive 15 s after the runner's exit (polled, not slept).
orphans=""
for _ in $(seq 1 30); do
  orphans=$(ps -eo pid=,sid=,args= | awk -v sid="$sid" '$2 == sid { $2=""; print }')
  [ -z "$orphans" ] && break
  sleep 0.5
done
# Left behind: /dev/shm files that appeared during the run and that no process maps any more.
shm_list > "$out/.shm-after"
comm -13 "$out/.shm-before" "$out/.shm-after" > "$out/.shm-new"
cat /proc/[0-9]*/maps 2>/dev/null | awk '$6 ~ /^\/dev\/shm\// { print $6 }' | sort -u > "$out/.shm-mapped"
leftover=$(comm -23 "$out/.shm-new" "$out/.shm-mapped")

final=$(grep -E '^campaign soak:' "$log" | tail -1)
wall=$(awk -v s="$start" -v e="$end" 'BEGIN{printf "%.0f", e-s}')
echo "soak: $episodes warm episodes, --jobs $jobs, ${wall} s wall (runner exit $runner_rc); stand-in model: not a VLM"
echo "  $final"

fail=0
done_count=$(echo "$final" | sed -nE 's/.*: ([0-9]+)\/[0-9]+ done.*/\1/p')
infra=$(echo "$final" | sed -nE 's/.* ([0-9]+) infrastructure failure.*/\1/p')
[ "${done_count:-0}" = "$episodes" ] || { echo "FAIL: ${done_count:-0}/$episodes episodes done"; fail=1; }
[ "${infra:-1}" = "0" ] || { echo "FAIL: ${infra:-?} infrastructure failures"; fail=1; }

# Per process: start = first sample once `jobs` episodes are done (every worker warm), middle =
# first sample at half, end = its last sample before the last episode ended (not the tear-down).
awk -F, -v n="$episodes" -v j="$jobs" '
  NR == 1 { next }
  {
    l = $3; d = $2 + 0
    if (!(l in seen)) { seen[l] = 1; labels[++k] = l }
    if (d >= j && !(l in s_rss)) { s_rss[l] = $5; s_fd[l] = $6; s_pid[l] = $4; s_d[l] = d }
    if (d >= n / 2 && !(l in m_rss)) { m_rss[l] = $5; m_fd[l] = $6; m_d[l] = d }
    if (d < n || !(l in e_rss)) { e_rss[l] = $5; e_fd[l] = $6; e_d[l] = d }
    if (l in s_pid && $4 != s_pid[l]) relaunched[l] = 1
    if (!(l in pids) || index(pids[l], " " $4 " ") == 0) pids[l] = pids[l] " " $4 " "
  }
  END {
    printf "\n  %-22s %9s %9s %9s %8s %8s %7s %7s %7s  %s\n", "process", "RSS start", "RSS mid", "RSS end", "growth", "2nd half", "fd st", "fd mid", "fd end", "verdict"
    printf "  %-22s %9s %9s %9s %8s %8s %7s %7s %7s\n", "", "MiB", "MiB", "MiB", "%", "%", "", "", ""
    bad = 0
    for (i = 1; i <= k; i++) {
      l = labels[i]
      if (!(l in s_rss)) { printf "  %-22s (gone before the start sample)\n", l; continue }
      s = s_rss[l] / 1024; m = (l in m_rss ? m_rss[l] / 1024 : s); e = e_rss[l] / 1024
      g = (s > 0 ? 100 * (e - s) / s : 0)
      v = "flat"
      if (e - m > (m * 0.05 > 8 ? m * 0.05 : 8)) v = "GROWS (2nd half)"
      if (e_fd[l] > s_fd[l] + 2) v = v ", FDS GROW"
      if (l in relaunched) v = v ", RELAUNCHED"
      if (v != "flat") bad = 1
      h = (m > 0 ? 100 * (e - m) / m : 0)
      printf "  %-22s %9.1f %9.1f %9.1f %+7.1f%% %+7.1f%% %7d %7d %7d  %s\n", l, s, m, e, g, h, s_fd[l], (l in m_fd ? m_fd[l] : s_fd[l]), e_fd[l], v
    }
    exit bad
  }' "$samples" || fail=1

awk -F, -v j="$jobs" -v n="$episodes" '
  NR == 1 { next }
  { d = $2 + 0; if (d >= j && s == "") s = $3 "," $4; if (d >= n / 2 && m == "") m = $3 "," $4; if (d < n) e = $3 "," $4 }
  END {
    split(s, a, ","); split(m, b, ","); split(e, c, ",")
    printf "\n  /dev/shm mapped by the campaign (files, KiB): start %d, %.0f | middle %d, %.0f | end %d, %.0f\n", a[1], a[2] / 1024, b[1], b[2] / 1024, c[1], c[2] / 1024
    exit (c[1] > a[1] || c[2] > a[2]) ? 1 : 0
  }' "$shm" || { echo "FAIL: /dev/shm grew during the run"; fail=1; }
if [ -n "$leftover" ]; then
  echo "FAIL: $(echo "$leftover" | wc -l) /dev/shm file(s) created during the run are left, mapped by no process:"
  echo "$leftover" | head -10 | sed 's/^/    /'
  fail=1
else
  echo "  /dev/shm files left behind after the run: none"
fi
if [ -n "$orphans" ]; then
  echo "FAIL: orphan processes 15 s after the runner's exit:"
  echo "$orphans" | sed 's/^/    /'
  fail=1
else
  echo "  orphans after the runner's exit: none"
fi
echo "  samples: $samples, $shm; runner log: $log"
[ $fail -eq 0 ] && echo "soak: PASS" || echo "soak: FAIL"
exit $fail
