#!/usr/bin/env bash
# Every C++ file of the tree is as .clang-format formats it (run by ctest as Format.*). Exit 0 when
# all are; otherwise one line per file that is not, with its first differing line, and exit 1.
#   scripts/check-format.sh [--root DIR] [--fix]
# The files: git's tracked *.cpp, *.hpp, *.h under DIR (every such file when DIR is not a git tree).
set -uo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
root=$here
fix=0
while [ $# -gt 0 ]; do
  case "$1" in
    --root) root=$(cd "$2" && pwd); shift 2 ;;
    --fix) fix=1; shift ;;
    *) echo "usage: $0 [--root DIR] [--fix]" >&2; exit 64 ;;
  esac
done
cf=$(command -v clang-format-14 || command -v clang-format || true)
if [ -z "$cf" ]; then
  echo "format: clang-format is not installed (Debian clang-format-14; scripts/install-deps.sh installs it)" >&2
  exit 2
fi
cd "$root" || exit 2
style="$root/.clang-format"
[ -f "$style" ] || style="$here/.clang-format"
if git -C "$root" rev-parse --show-toplevel >/dev/null 2>&1 && [ "$(git -C "$root" rev-parse --show-toplevel)" = "$root" ]; then
  mapfile -t files < <(git ls-files -- '*.cpp' '*.hpp' '*.h' ':!tests/data/format-violation')  # the checker's own seeded case
else
  mapfile -t files < <(find . \( -path './build*' -o -name node_modules -o -name .git \) -prune -o \
                         \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' \) -print | sed 's|^\./||' | sort)
fi
present=()
for f in "${files[@]}"; do [ -f "$f" ] && present+=("$f"); done
if [ "$fix" = 1 ]; then
  [ ${#present[@]} -eq 0 ] || "$cf" --style="file:$style" -i "${present[@]}"
  echo "format: formatted ${#present[@]} C++ files"
  exit 0
fi
# one clang-format for every file: each unformatted place is "FILE:LINE:COL: error: ..."; the first per file
bad=0
if [ ${#present[@]} -gt 0 ]; then
  while IFS= read -r line; do
    echo "format: ${line%%:*} is not formatted (first difference at line $(echo "$line" | cut -d: -f2); scripts/check-format.sh --fix formats it)"
    bad=$((bad + 1))
  done < <("$cf" --style="file:$style" --dry-run --Werror "${present[@]}" 2>&1 | grep -E '^[^ ]+:[0-9]+:[0-9]+: error:' | awk -F: '!seen[$1]++')
fi
if [ "$bad" -gt 0 ]; then
  echo "format: $bad file(s) of ${#files[@]} not formatted"
  exit 1
fi
echo "format: all ${#files[@]} C++ files formatted"
