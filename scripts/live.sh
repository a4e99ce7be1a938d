#!/usr/bin/env bash
# The live console on the simulator: set up, build the `mocap` command and
# run `mocap live --default-rig --source sim`. Open the address it prints
# (http://127.0.0.1:8080/) in a browser; Ctrl-C stops (a take being recorded
# is closed first). Takes and rigs land in out/sessions. Extra arguments go
# to `mocap live` (e.g. --port 9000, --scene wand).
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/setup.sh
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMOCAP_WERROR=ON >/dev/null
cmake --build build/release -j "${MOCAP_JOBS:-2}" --target mocap
mkdir -p out
exec build/release/apps/mocap live --default-rig --source sim --sessions out/sessions "$@"
