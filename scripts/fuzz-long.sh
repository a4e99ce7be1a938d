#!/usr/bin/env bash
# The longer, random fuzz run to make before handing in work (CI's runs use
# a fixed seed and cannot fail at random): every target, a fresh random
# seed each, RUNS inputs (default 1,000,000). Builds the sanitizer+fuzzer
# tree first when it is missing.
#   scripts/fuzz-long.sh [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-1000000}
if [ ! -x build/sanitize/fuzz/json_text_fuzzer ]; then
  CXX=clang++-14 cmake -S . -B build/sanitize -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DMOCAP_WERROR=ON -DMOCAP_SANITIZE=address,undefined -DMOCAP_FUZZERS=ON \
    -DMOCAP_BENCHMARKS=OFF >/dev/null
fi
cmake --build build/sanitize -j "${MOCAP_JOBS:-2}"
MOCAP_FUZZ_SEED=0 bash scripts/fuzz.sh build/sanitize "$runs"
