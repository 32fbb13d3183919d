#!/usr/bin/env bash
# The layering of the source tree: no folder of src/ includes a folder above its own, and
# kernels/ (device code) includes nothing of src/, no MPI and no file or stream I/O.
#   base -> scene -> io -> analysis -> engine -> run -> commands
set -euo pipefail
ROOT="${1:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
layers=(base scene io analysis engine run commands)
rank_of() { local i; for i in "${!layers[@]}"; do [ "${layers[$i]}" = "$1" ] && { echo "$i"; return; }; done; echo -1; }
bad=0
for dir in "$ROOT"/src/*/; do
  folder="$(basename "$dir")"
  mine="$(rank_of "$folder")"
  if [ "$mine" -lt 0 ]; then echo "src/$folder: a folder outside the layer list (${layers[*]})"; bad=1; continue; fi
  while IFS=: read -r file line text; do
    target="$(sed -E 's/.*#include "([a-z]+)\/.*/\1/' <<<"$text")"
    [ "$target" = kernels ] && continue
    theirs="$(rank_of "$target")"
    if [ "$theirs" -lt 0 ] || [ "$theirs" -gt "$mine" ]; then
      echo "${file#$ROOT/}:$line: src/$folder includes src/$target, which is not below it"; bad=1
    fi
  done < <(grep -Hn '#include "[a-z]*/' "$dir"* || true)
  if grep -Hn '#include "[A-Za-z0-9_]*\.\(hpp\|inl\)"' "$dir"* | grep -v "\.in:" ; then
    echo "src/$folder: include other folders' files by their folder (\"io/RunFile.hpp\")"; bad=1
  fi
done
if find "$ROOT/kernels" -name '*.hpp' -exec grep -Hn '#include "\(\.\./\)*\(src/\|base/\|scene/\|io/\|analysis/\|engine/\|run/\|commands/\)\|#include "\.\./\.\./\|#include <mpi\.h>\|#include <\(cstdio\|fstream\|iostream\|sstream\|filesystem\)>' {} +; then
  echo "kernels/: device code must not include src/, MPI or I/O"; bad=1
fi
[ "$bad" = 0 ] && echo "layers: src/ folders include only their own or lower folders; kernels/ is free of src/, MPI and I/O"
exit "$bad"
