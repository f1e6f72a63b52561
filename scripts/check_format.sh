#!/usr/bin/env bash
# Fails when a tracked C++ file differs from clang-format's output
# (.clang-format: Google base, 110 columns). Fix with:
#   git ls-files '*.cpp' '*.h' | xargs clang-format -i
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.cpp' '*.h' ':!:grid/src/builtin_feeders_data.cpp')
bad=0
for f in "${files[@]}"; do
  if ! clang-format --dry-run -Werror "$f" >/dev/null 2>&1; then
    echo "format: $f differs from clang-format"
    bad=1
  fi
done
if [ "$bad" -ne 0 ]; then
  echo "format: run: git ls-files '*.cpp' '*.h' | xargs clang-format -i"
  exit 1
fi
echo "format: ${#files[@]} files clean"
