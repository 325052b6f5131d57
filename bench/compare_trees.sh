#!/usr/bin/env bash
# Two builds of SpaceMind side by side, for a change that must not change behaviour (issue 24):
#   1. the 15-episode rendezvous matrix (5 satellites x 3 modes, C1) and the smoke campaign, their
#      outcomes compared field for field (summary.json; the campaign database's rows);
#   2. the step overhead (episode_stats over the matrix) and a warm campaign's per-episode set-up,
#      ROUNDS rounds, the trees taking turns.
# Everything is flown by the stand-in (a rule-based pilot, not a VLM).
# Usage: bench/compare_trees.sh OLD_TREE NEW_TREE [ROUNDS (3)]   (each tree built into TREE/build;
#        an old tree: git worktree add /tmp/base REV, then build it there with the same flags)
set -uo pipefail
OLD=$(cd "$1" && pwd); NEW=$(cd "$2" && pwd); ROUNDS=${3:-3}
WORK=$(mktemp -d /tmp/spacemind-compare-XXXXXX)
echo "work folder: $WORK"

fly() {  # TREE OUT: the matrix, the smoke campaign, a warm campaign of 20
  local tree=$1 out=$2
  mkdir -p "$out"
  for s in CAPSTONE IBEX BioSentinel New_Horizons Huygens; do
    for m in standard react prospective; do
      (cd "$tree" && build/bin/spacemind run --satellite "$s" --mode "$m" --out "$out/matrix/$s-$m" > /dev/null 2>&1) || true
    done
  done
  "$tree/build/bin/episode_stats" "$out"/matrix/*/steps.jsonl > "$out/episode_stats.txt" 2>&1
  (cd "$tree" && build/bin/spacemind campaign run smoke --jobs 2 --out "$out/smoke" > "$out/smoke.log" 2>&1)
  printf 'name: bench-warm\nargs: {task: rendezvous-hold-front, satellite: CAPSTONE, mode: standard, condition: C1}\nrepetitions: 20\n' > "$out/warm.yaml"
  (cd "$tree" && build/bin/spacemind campaign run "$out/warm.yaml" --jobs 1 --out "$out/warm" > /dev/null 2>&1 &&
     build/bin/spacemind campaign report "$out/warm" > /dev/null 2>&1)
}

for r in $(seq "$ROUNDS"); do
  fly "$OLD" "$WORK/old-$r"
  fly "$NEW" "$WORK/new-$r"
done

python3 - "$WORK" "$ROUNDS" <<'PY'
import csv, json, os, sqlite3, sys
work, rounds = sys.argv[1], int(sys.argv[2])
fields = ['success', 'failure', 'steps', 'final_surface_distance_m', 'delta_v_used', 'delta_v_unit', 'collisions', 'overclaim',
          'terminated_by_agent', 'distance_source', 'truth_basis', 'inspection_score']
def summary(d):
    try: return json.load(open(os.path.join(d, 'summary.json')))
    except Exception as e: return {'unreadable': str(e)}
old, new = work + '/old-1', work + '/new-1'
print('== the rendezvous matrix: summary.json, old | new (stand-in, not a VLM)')
differ = 0
for ep in sorted(os.listdir(old + '/matrix')):
    a, b = summary(old + '/matrix/' + ep), summary(new + '/matrix/' + ep)
    d = ['%s %r | %r' % (f, a.get(f), b.get(f)) for f in fields if a.get(f) != b.get(f)]
    differ += len(d)
    print('%-26s %-8s steps %-3s distance %-6s delta-v %-6s %s' % (ep, 'success' if b.get('success') else 'failure', b.get('steps'),
          b.get('final_surface_distance_m'), b.get('delta_v_used'), 'same' if not d else 'DIFFERS: ' + '; '.join(d)))
print('fields compared:', ', '.join(fields), '| differing:', differ)
cols = 'key, state, success, failure, distance_m, steps_taken, inspection_score, delta_v_used, overclaim, verdict_source'
rows = lambda d: {r[0]: r for r in sqlite3.connect(d + '/smoke/results.sqlite').execute('SELECT %s FROM episodes ORDER BY ord' % cols)}
ro, rn = rows(old), rows(new)
print('\n== the smoke campaign: results.sqlite rows (%s)' % cols)
for k, r in rn.items(): print(r, 'same' if ro.get(k) == r else 'DIFFERS from %r' % (ro.get(k),))
print('differing rows:', sum(ro.get(k) != r for k, r in rn.items()))
print('\n== step overhead and warm set-up, per round')
print('%-5s %-4s %-30s %-30s %s' % ('round', 'tree', 'step overhead median/p99 ms', 'framework alone median/p99 ms', 'warm set-up median/p99 s'))
for r in range(1, rounds + 1):
    for t in ('old', 'new'):
        d = '%s/%s-%d' % (work, t, r)
        st = open(d + '/episode_stats.txt').read().split('\n')
        o = [l for l in st if l.startswith('framework overhead per step')][0].split()
        f = [l for l in st if l.startswith('framework alone')][0].split()
        tm = {row[0]: row[1] for row in csv.reader(open(d + '/warm/report/timing.csv'))}
        print('%-5d %-4s %-30s %-30s %s / %s' % (r, t, o[o.index('median') + 1] + ' / ' + o[o.index('p99') + 1], f[f.index('median') + 1] + ' / ' + f[f.index('p99') + 1],
              tm.get('per-episode set-up, median (s)'), tm.get('per-episode set-up, p99 (s)')))
PY
