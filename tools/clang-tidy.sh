#!/usr/bin/env bash
# clang-tidy (.clang-tidy) over pbd's C++ sources, with the compile commands
# of a configured build folder.
#   tools/clang-tidy.sh [--build DIR] [FILE...]
#   tools/clang-tidy.sh [--build DIR] --since REV
# No FILE: every tracked .cpp (data/ aside). --since: the .cpp files changed
# since REV and those that include a header changed since REV. Exits 1 on
# any warning. -j2: one clang-tidy per core.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${PBD_BUILD_DIR:-build}"
if [ "${1:-}" = "--build" ]; then build="$2"; shift 2; fi
[ -f "$build/compile_commands.json" ] || { echo "clang-tidy: no $build/compile_commands.json (configure first)" >&2; exit 2; }
if [ "${1:-}" = "--since" ]; then
  rev="$2"
  mapfile -t files < <(
    {
      git diff --name-only --diff-filter=d "$rev" -- '*.cpp'
      for h in $(git diff --name-only --diff-filter=d "$rev" -- '*.hpp'); do
        git grep -l -F "$(basename "$h")\"" -- '*.cpp' || true
      done
    } | grep -v '^data/' | sort -u)
elif [ $# -gt 0 ]; then
  files=("$@")
else
  mapfile -t files < <(git ls-files '*.cpp' | grep -v '^data/')
fi
[ ${#files[@]} -gt 0 ] || { echo "clang-tidy: no files"; exit 0; }
start=$(date +%s)
# run-clang-tidy takes regular expressions of file paths; anchor each.
regex=()
for f in "${files[@]}"; do regex+=("$PWD/${f//./\\.}\$"); done
if ! run-clang-tidy -quiet -j 2 -p "$build" "${regex[@]}" > "$build/clang-tidy.log" 2>&1; then
  grep -E 'warning:|error:' "$build/clang-tidy.log" | sort -u >&2 || true
  echo "clang-tidy: warnings in ${#files[@]} files ($(( $(date +%s) - start )) s); full log $build/clang-tidy.log" >&2
  exit 1
fi
echo "clang-tidy: ${#files[@]} files, no warning ($(( $(date +%s) - start )) s)"
