#!/usr/bin/env bash
# The layering rules of shared/design/ARCHITECTURE.md, checked on the source tree (run by ctest as
# Layers.*). Exit 0 when every rule holds; otherwise one line per violation and exit 1.
#   scripts/check-layers.sh [--root DIR] [--binary build/bin/spacemind]
# Rules:
#   1. nothing outside backends/ (and tests/, bench/) includes from backends/;
#   2. libs/ are not components: they include nothing of components/ or the IDL types (typed
#      params are a library, libs/params, which components/core builds on);
#   3. vendor DDS headers only in the bus backend (components/core/src/*_fast.cpp) and on the
#      ground side (ground/src/, the Cyclone benchmark);
#   4. a component folder includes its own headers and public headers (spacemind/...: the core,
#      the libraries, the ToolBackend base), never another component's private headers;
#   5. components/core includes only itself and libs/params, the plain library below it (typed
#      params: what a component declares); nothing above it;
#   6. the flight binary does not link the simulator's ray caster (Embree);
#   7. a component's src/ is private: outside components/ (the programs, the adapters, the ground),
#      a quoted include is the folder's own header or a public one (spacemind/...), never another
#      folder's (tests may look inside, on purpose: sm_white_box in tests/CMakeLists.txt).
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
binary=""
while [ $# -gt 0 ]; do
  case "$1" in
    --root) root=$(cd "$2" && pwd); shift 2 ;;
    --binary) binary=$2; shift 2 ;;
    *) echo "usage: $0 [--root DIR] [--binary PATH]" >&2; exit 64 ;;
  esac
done
cd "$root" || exit 2
violations=0
fail() { echo "layers: $*"; violations=$((violations + 1)); }
tmp=$(mktemp)
trap 'rm -f "$tmp"' EXIT

sources() { [ -d "$1" ] && find "$1" -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' \) | sort; }
# "file:line:header" for every #include: "header" for the project's own, <header> for the system's
# and third parties' (kept with its angle brackets)
includes() {
  sources "$1" | while read -r f; do
    grep -nE '^[[:space:]]*#[[:space:]]*include' "$f" |
      sed -E -e "s|^([0-9]+):.*include[[:space:]]*\"([^\"]+)\".*|$f:\1:\2|" -e "s|^([0-9]+):.*include[[:space:]]*<([^>]+)>.*|$f:\1:<\2>|"
  done
}

# 1. backends/ is a program layer: nobody below includes from it
for d in components gateway_redis gateway_ros2 cli ground libs; do
  includes "$d" | while IFS=: read -r f l h; do
    case "$h" in spacemind/sim/*|*backends/*|pilot.hpp|"<spacemind/sim/"*) echo "$f:$l: includes $h from backends/ (rule 1)" ;; esac
  done
done > "$tmp"
# 2. libraries
includes libs | while IFS=: read -r f l h; do
  case "$h" in
    spacemind/core/*|"<smtypes"*) echo "$f:$l: a library includes $h: libraries have no ports and no DDS (rule 2)" ;;
    "<"*|spacemind/*) ;;
    *) [ -e "$(dirname "$f")/$h" ] || echo "$f:$l: a library includes $h, which is not a library header (rule 2)" ;;
  esac
done >> "$tmp"
# 3. vendor DDS headers
for d in components gateway_redis gateway_ros2 cli libs ground backends; do
  includes "$d" | while IFS=: read -r f l h; do
    case "$h" in
      "<fastdds/"*|"<fastrtps/"*|"<fastcdr/"*|"<dds/"*|*PubSubTypes.h*)
        case "$f" in components/core/src/*_fast.cpp|ground/src/*) ;; *) echo "$f:$l: vendor DDS header $h outside the bus backend (rule 3)" ;; esac ;;
    esac
  done
done >> "$tmp"
# A quoted include that is neither public (spacemind/...) nor the folder's own: another folder's
# private header. foreign_includes DIR RULE TEXT
foreign_includes() {
  includes "$1" | while IFS=: read -r f l h; do
    case "$h" in
      "<"*|spacemind/*) ;;
      *) [ -n "$(find "$1" -name "$(basename "$h")" -print -quit)" ] || echo "$f:$l: includes $h, $3 (rule $2)" ;;
    esac
  done
}
# 4. component folders
for c in components/*/; do
  c=${c%/}
  [ "$c" = components/core ] && continue
  foreign_includes "$c" 4 "private to another folder"
done >> "$tmp"
# 5. core at the bottom
includes components/core | while IFS=: read -r f l h; do
  case "$h" in
    spacemind/core/*|"<"*) ;;
    spacemind/params/*) ;;  # typed params: the one library below the core
    *) echo "$f:$l: components/core includes $h, above it (rule 5)" ;;
  esac
done >> "$tmp"
# 7. private headers stay private outside components/ too
for d in cli ground gateway_redis gateway_ros2 backends/sim backends/vlm_standin; do
  [ -d "$d" ] && foreign_includes "$d" 7 "a private header of another folder"
done >> "$tmp"
while read -r line; do fail "$line"; done < "$tmp"
# 6. no Embree in the flight binary
if [ -n "$binary" ]; then
  if [ ! -x "$binary" ]; then fail "$binary: not found (rule 6)"
  elif ldd "$binary" | grep -qi embree; then fail "$binary links Embree, the simulator's ray caster (rule 6)"; fi
fi
if [ "$violations" -gt 0 ]; then
  echo "layers: $violations violation(s) of shared/design/ARCHITECTURE.md's layers"
  exit 1
fi
echo "layers: all rules hold ($root)"
