#!/usr/bin/env bash
# The main job: set up, build the `mocap` command and run a capture session
# on the simulator: six virtual cameras filming the calisthenics routine in
# real time, markers detected, frame sets synchronised and recorded to
# out/capture (live status line; Ctrl-C stops it cleanly). Then the rig is
# calibrated from a simulated wand wave and L-frame (out/rig.yaml, report in
# out/rig_report) and compared with the true rig, a short simulated take with
# frames and ground truth (out/sim_performer) has one frame's truth drawn, and
# a real CMU BVH sample is converted to HTR.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
shared=${MOCAP_SHARED_DIR:-$root/../shared}

bash scripts/setup.sh
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMOCAP_WERROR=ON >/dev/null
cmake --build build/release -j "${MOCAP_JOBS:-2}" --target mocap
mocap=build/release/apps/mocap
mkdir -p out

"$mocap" --help
echo
rm -rf out/capture  # the demo take is made afresh on every run
"$mocap" capture --default-rig --source sim --scene performer --duration "${MOCAP_SECONDS:-10}" \
  --out out/capture
echo
rm -rf out/wand out/lframe out/rig_report  # made afresh on every run
"$mocap" simulate --default-rig --scene wand --seconds 25 --no-frames --detections --out out/wand
"$mocap" simulate --default-rig --scene lframe --seconds 5 --no-frames --detections --out out/lframe
"$mocap" calibrate wand --take out/wand -o out/rig.yaml
"$mocap" calibrate floor --take out/lframe --rig out/rig.yaml -o out/rig.yaml
echo "calibrated rig against the simulator's true rig:"
"$mocap" calibrate compare out/rig.yaml out/wand/rig.yaml --align none
echo
rm -rf out/sim_performer  # the demo take is made afresh on every run
"$mocap" simulate --default-rig --scene performer --routine calisthenics --seconds 1 \
  --out out/sim_performer
"$mocap" overlay out/sim_performer --camera sim-0 -o out/sim_performer/overlay.png
sample="$shared/data/cmu_bvh/131_01.bvh"
if [ ! -f "$sample" ]; then
  echo "run: sample $sample not found (set MOCAP_SHARED_DIR); skipping the conversion"
  exit 0
fi
echo
"$mocap" info "$sample"
echo
"$mocap" convert "$sample" out/131_01.htr
"$mocap" info out/131_01.htr
