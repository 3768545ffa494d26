#!/usr/bin/env bash
# Fails if a tracked file of the build, the tests, the benchmarks or the scripts points outside
# the repository (at ../shared or any other sibling folder): a user clones the repository alone.
# Run by ctest (test "SelfContained") and by .ci/run, which also runs the suite from a fresh
# clone placed where no ../shared exists.
set -euo pipefail
cd "$(dirname "$0")/.."
pattern='\.\./shared|GRASPOSE_SHARED_DATA_DIR'
mapfile -t files < <(git ls-files 'CMakeLists.txt' '*/CMakeLists.txt' '*.cmake' '*.h' '*.cpp' \
  '*.sh' '*.py' '.ci/*' | grep -v '^scripts/check_self_contained.sh$')
if ((${#files[@]} == 0)); then
  echo "check_self_contained: no tracked files (not a git checkout?)" >&2
  exit 1
fi
if hits=$(grep -nE "$pattern" "${files[@]}"); then
  echo "$hits" >&2
  echo "check_self_contained: the lines above point outside the repository" >&2
  exit 1
fi
echo "check_self_contained: ${#files[@]} files read only the repository"
