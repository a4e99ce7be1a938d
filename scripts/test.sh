#!/usr/bin/env bash
# Sets up the machine, checks the format of changed files, builds everything
# with warnings as errors and runs all tests; then builds again with clang under AddressSanitizer +
# UndefinedBehaviorSanitizer, runs all tests once more, and runs every
# libFuzzer target for a bounded number of inputs.
#   MOCAP_QUICK=1  skip the sanitizer and fuzzing stage (local iteration)
#   MOCAP_JOBS=N   parallel build and test jobs (default 2)
#   MOCAP_FUZZ_RUNS=N  inputs per fuzzer (default 50000)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
jobs=${MOCAP_JOBS:-2}
export MOCAP_SHARED_DIR=${MOCAP_SHARED_DIR:-$root/../shared}

bash scripts/setup.sh

echo "== format (clang-format over the C++ files changed since .ci/format-base)"
bash scripts/check-format.sh

echo "== build (gcc, warnings as errors)"
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMOCAP_WERROR=ON -DMOCAP_SHARED_DIR="$MOCAP_SHARED_DIR" >/dev/null
cmake --build build/release -j "$jobs"
echo "== tests"
ctest --test-dir build/release --output-on-failure -j "$jobs"

if [ "${MOCAP_QUICK:-0}" = 1 ]; then
  echo "== MOCAP_QUICK=1: sanitizer and fuzzing stage skipped"
  exit 0
fi

echo "== build (clang, AddressSanitizer + UndefinedBehaviorSanitizer, fuzzers)"
CXX=clang++-14 cmake -S . -B build/sanitize -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMOCAP_WERROR=ON -DMOCAP_SANITIZE=address,undefined -DMOCAP_FUZZERS=ON \
  -DMOCAP_BENCHMARKS=OFF -DMOCAP_SHARED_DIR="$MOCAP_SHARED_DIR" >/dev/null
cmake --build build/sanitize -j "$jobs"
echo "== tests under sanitizers"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build/sanitize --output-on-failure -j "$jobs"

echo "== fuzzers"
bash scripts/fuzz.sh build/sanitize "${MOCAP_FUZZ_RUNS:-50000}"
