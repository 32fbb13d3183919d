#!/usr/bin/env bash
# The C++ sources follow .clang-format: clang-format would change nothing.
#   tests/test_format.sh SOURCE_DIR
set -uo pipefail
SRC="${1:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
FORMAT="$(command -v clang-format || command -v clang-format-14 || true)"
if [ -z "$FORMAT" ]; then
  echo "clang-format is not installed (scripts/setup.sh installs it): the check cannot run"
  exit 1
fi
cd "$SRC"
files=$(git ls-files '*.cpp' '*.hpp' '*.inl' '*.c' 2>/dev/null || find src kernels tests perf -name '*.[ch]pp' -o -name '*.inl')
bad=0
for f in $files; do
  if ! "$FORMAT" --style=file --dry-run --Werror "$f" > /dev/null 2>&1; then
    echo "$f: not formatted ($FORMAT -i $f)"
    bad=$((bad + 1))
  fi
done
echo "$(echo "$files" | wc -w) files checked, $bad not formatted"
exit $((bad > 0))
