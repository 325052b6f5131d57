#!/usr/bin/env bash
# Inspection scores per dimension: inspection-diagnosis (C1) on all five satellites, nominal, and on
# two anomaly variants (CAPSTONE wing_missing, IBEX antenna_broken), flown by the STAND-IN (a rule-based
# pilot, not a VLM: these figures check the referee and the pipeline, they say nothing about a model).
# Scores come from the referee's rubric against config/annotations/<satellite>.json.
# Usage: bench/run_inspection_figures.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-$(mktemp -d /tmp/spacemind-inspection-XXXXXX)}
scripts/build.sh spacemind sm-sim sm-vlm-standin >/dev/null
runs=("CAPSTONE none" "IBEX none" "BioSentinel none" "New_Horizons none" "Huygens none" "CAPSTONE wing_missing" "IBEX antenna_broken")
for r in "${runs[@]}"; do
  set -- $r
  build/bin/spacemind run --task inspection-diagnosis --satellite "$1" --anomaly "$2" --out "$out/$1-$2" >/dev/null || true
done
echo "inspection-diagnosis, C1, stand-in pilot (NOT a VLM); rubric score per dimension (max: type 20, function 15, status 15, components 30, appearance 20)"
python3 - "$out" "${runs[@]}" <<'PY'
import json, sys, os
out = sys.argv[1]
dims = ["type", "function", "status", "components", "appearance"]
print(f"{'satellite':<13}{'anomaly':<16}{'success':<9}" + "".join(f"{d:>12}" for d in dims) + f"{'total':>9}")
for r in sys.argv[2:]:
    sat, anomaly = r.split()
    try:
        s = json.load(open(os.path.join(out, f"{sat}-{anomaly}", "summary.json")))
    except (OSError, ValueError):
        print(f"{sat:<13}{anomaly:<16}no summary"); continue
    b = s.get("inspection_breakdown", {})
    print(f"{sat:<13}{anomaly:<16}{str(s.get('success')):<9}" + "".join(f"{b.get(d, float('nan')):>12.2f}" for d in dims) + f"{s.get('inspection_score', float('nan')):>9.2f}")
PY
echo "episodes: $out"
