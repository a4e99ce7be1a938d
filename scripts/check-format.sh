#!/usr/bin/env bash
# Checks that the C++ files changed since the format base are clang-format
# clean (.clang-format: Google style, 100 columns). The base is the commit
# in .ci/format-base: files untouched since then keep their layout until
# they are next edited, so the stage never asks for a tree-wide reformat.
#   scripts/check-format.sh [BASE]   (default: the commit in .ci/format-base)
#   MOCAP_FORMAT_FIX=1 scripts/check-format.sh   reformats them instead
set -euo pipefail
cd "$(dirname "$0")/.."
base=${1:-$(cat .ci/format-base)}
clang_format=$(command -v clang-format-14 || command -v clang-format || true)
if [ -z "$clang_format" ]; then
  echo "check-format: clang-format not found (scripts/setup.sh installs clang-format-14)" >&2
  exit 1
fi
if ! git cat-file -e "$base^{commit}" 2>/dev/null; then
  # A shallow clone lacks the base: check what the last commit changed.
  echo "check-format: the format base ${base:0:12} is not in this clone; checking the last commit's files"
  base=$(git rev-parse -q --verify HEAD~1 || git hash-object -t tree /dev/null)
fi
mapfile -t files < <(git diff --name-only --diff-filter=d "$base" -- '*.cc' '*.h' |
                     grep -v '^build/' | sort -u)
if [ "${#files[@]}" -eq 0 ]; then
  echo "check-format: no C++ file changed since $base"
  exit 0
fi
if [ "${MOCAP_FORMAT_FIX:-0}" = 1 ]; then
  "$clang_format" -i "${files[@]}"
  echo "check-format: reformatted ${#files[@]} files"
  exit 0
fi
if "$clang_format" --dry-run --Werror "${files[@]}"; then
  echo "check-format: ${#files[@]} files changed since ${base:0:12} are clean"
else
  echo "check-format: run MOCAP_FORMAT_FIX=1 bash scripts/check-format.sh" >&2
  exit 1
fi
