#!/usr/bin/env bash
# The code follows .clang-format (skipped where clang-format is not installed).
# usage: test_format.sh SOURCE_ROOT
cd "$1" || exit 1
command -v clang-format >/dev/null 2>&1 || { echo "clang-format not installed: skipped"; exit 77; }
files=$(git ls-files '*.c' '*.h' '*.cpp' '*.cl' 2>/dev/null || find host include tests examples bench kernels -name '*.[ch]' -o -name '*.cpp' -o -name '*.cl')
bad=0
for f in $files; do
  if ! clang-format --dry-run --Werror "$f" >/dev/null 2>&1; then
    echo "not formatted: $f (clang-format -i $f)"
    bad=$((bad + 1))
  fi
done
echo "format: $bad file(s) differ from .clang-format"
[ "$bad" -eq 0 ]
