#!/usr/bin/env bash
# Runs the whole ctest suite while `stress-ng --cpu 4` keeps the machine busy,
# ROUNDS times in a row (default 3), in each build folder given (default: the
# two that scripts/test.sh makes, gcc and sanitizers). A test that fails here
# depends on the machine keeping up: fix the test. Run before handing in work.
#   scripts/test-under-load.sh [ROUNDS] [BUILD_DIR...]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}
shift || true
builds=("$@")
[ ${#builds[@]} -eq 0 ] && builds=(build/release build/sanitize)
jobs=${MOCAP_JOBS:-2}
export MOCAP_SHARED_DIR=${MOCAP_SHARED_DIR:-$(pwd)/../shared}

if ! command -v stress-ng >/dev/null 2>&1; then
  echo "test-under-load: stress-ng is missing (scripts/setup.sh installs it)" >&2
  exit 1
fi
stress-ng --cpu 4 --quiet &
stress_pid=$!
trap 'kill "$stress_pid" 2>/dev/null || true; wait "$stress_pid" 2>/dev/null || true' EXIT

status=0
for build in "${builds[@]}"; do
  if [ ! -f "$build/CTestTestfile.cmake" ]; then
    echo "test-under-load: $build is not a build folder (run scripts/test.sh first)" >&2
    exit 1
  fi
  env_vars=()
  [[ "$build" == *sanitize* ]] && env_vars=(ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1)
  for round in $(seq 1 "$rounds"); do
    echo "== $build, round $round of $rounds, beside stress-ng --cpu 4"
    if ! env "${env_vars[@]}" ctest --test-dir "$build" --output-on-failure -j "$jobs" \
        >"/tmp/test-under-load-$(basename "$build")-$round.log" 2>&1; then
      status=1
      grep -E "tests passed|Failed|\*\*\*" "/tmp/test-under-load-$(basename "$build")-$round.log" | tail -n 20
    else
      grep -E "tests passed" "/tmp/test-under-load-$(basename "$build")-$round.log"
    fi
  done
done
[ $status = 0 ] && echo "test-under-load: every round passed"
exit $status
