#!/usr/bin/env bash
# Fails when a source file includes from a folder above its own in the layer order of
# docs/architecture.md: a folder of src/ may include its own headers and those of the folders
# before it, never those after it. Also fails on a folder of src/ that has no place in the order.
#   scripts/check_layers.sh [SRC_DIR]     (default: src of this repository)
#   scripts/check_layers.sh --self-test   the check passes on a copy of src/ and fails on the
#                                         same copy with an upward include planted in core/
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ "${1:-}" == "--self-test" ]]; then
  copy="$(mktemp -d)"
  trap 'rm -rf "$copy"' EXIT
  cp -r src "$copy/src"
  "$0" "$copy/src" >/dev/null || { echo "check_layers --self-test: the clean copy fails" >&2; exit 1; }
  printf '#include "commands/run.hpp"\n' >> "$copy/src/core/vec.hpp"
  if out="$("$0" "$copy/src" 2>&1)"; then
    echo "check_layers --self-test: the planted upward include was not found" >&2
    exit 1
  fi
  echo "check_layers --self-test: the planted include is refused: ${out#check_layers: }"
  exit 0
fi
src="${1:-src}"
# The layers, lowest first (docs/architecture.md).
layers=(core config linear neighbors mps physics solver cases io analysis commands)
rank_of() {
  local i
  for i in "${!layers[@]}"; do [[ "${layers[$i]}" == "$1" ]] && { echo "$i"; return; }; done
  echo -1
}
status=0
for dir in "$src"/*/; do
  folder="$(basename "$dir")"
  own=$(rank_of "$folder")
  if (( own < 0 )); then
    echo "check_layers: $src/$folder/ has no place in the layer order (scripts/check_layers.sh, docs/architecture.md)" >&2
    status=1
    continue
  fi
  while IFS= read -r hit; do
    file="${hit%%:*}"
    rest="${hit#*:}"
    line="${rest%%:*}"
    target="$(sed -E 's/.*#include "([^/"]+)\/.*/\1/' <<<"$rest")"
    [[ "$target" == "$rest" ]] && continue  # an include without a folder
    to=$(rank_of "$target")
    if (( to < 0 || to > own )); then
      echo "check_layers: $file:$line includes from $target/, above $folder/ in the layer order" >&2
      status=1
    fi
  done < <(grep -rnE '^\s*#\s*include\s+"[^"]+/' "$dir" || true)
done
if (( status == 0 )); then
  echo "check_layers: every include of $src/ points down the layers (${layers[*]})"
fi
exit $status
