#!/usr/bin/env bash
# The main job: set up, build the `mocap` command and run `mocap demo`, a
# whole capture session on the simulator (no hardware): a wand wave and an
# L-frame filmed through the capture pipeline (rendered IR frames, marker
# detection, frame-set sync) and calibrated, the calisthenics routine
# captured the same way, reconstructed (labelled markers, skeleton, HTR,
# C3D, TRC) with the calibrated rig and measured against the simulator's
# truth, and the exercises recognised by the analysis core. Everything lands
# in out/demo, with the report in out/demo/report.md.
#   MOCAP_SECONDS=N bash scripts/run.sh   # capture only N s of the routine
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/setup.sh
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMOCAP_WERROR=ON >/dev/null
cmake --build build/release -j "${MOCAP_JOBS:-2}" --target mocap
mocap=build/release/apps/mocap

rm -rf out/demo  # the session is made afresh on every run
mkdir -p out
"$mocap" demo --out out/demo --seconds "${MOCAP_SECONDS:-0}"
