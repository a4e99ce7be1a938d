#!/usr/bin/env bash
# The main job. For now: set up, build the `mocap` command, show its help and
# convert a real sample motion (CMU BVH) to HTR. Later issues turn this into
# the full simulated capture session.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
shared=${MOCAP_SHARED_DIR:-$root/../shared}

bash scripts/setup.sh
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMOCAP_WERROR=ON >/dev/null
cmake --build build/release -j "${MOCAP_JOBS:-2}" --target mocap
mocap=build/release/apps/mocap

"$mocap" --help
sample="$shared/data/cmu_bvh/131_01.bvh"
if [ ! -f "$sample" ]; then
  echo "run: sample $sample not found (set MOCAP_SHARED_DIR); skipping the conversion"
  exit 0
fi
mkdir -p out
echo
"$mocap" info "$sample"
echo
"$mocap" convert "$sample" out/131_01.htr
"$mocap" info out/131_01.htr
