#!/usr/bin/env bash
# Runs every fuzz target in BUILD_DIR for RUNS inputs, seeded with the real
# sample files (read in place from ../shared/data when present).
#   scripts/fuzz.sh BUILD_DIR [RUNS]
#   MOCAP_FUZZ_SEED=N  libFuzzer's random seed (default 1, so that a CI run
#                      is the same run every time; 0: a fresh random seed,
#                      as scripts/fuzz-long.sh uses)
set -euo pipefail
build=${1:?usage: scripts/fuzz.sh BUILD_DIR [RUNS]}
runs=${2:-20000}
fuzz_seed=${MOCAP_FUZZ_SEED:-1}
data=${MOCAP_SHARED_DIR:-$(cd "$(dirname "$0")/.." && pwd)/../shared}/data
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

seed() {  # seed <name> <files...>: a seed folder of the files that exist
  mkdir -p "$work/seed_$1"
  local name=$1; shift
  for f in "$@"; do [ -f "$f" ] && cp "$f" "$work/seed_$name/"; done
  return 0
}
seed htr "$data/htr/animal3D_egnaro_skel_anim.htr"
seed bvh "$data/cmu_bvh/131_01.bvh"
mkdir -p "$work/seed_asf_amc"
if [ -f "$data/cmu_calisthenics/13.asf" ]; then
  # One input holds both files, split at the marker the fuzzer looks for.
  { cat "$data/cmu_calisthenics/13.asf"; printf '\n@@AMC@@\n';
    head -n 300 "$data/cmu_calisthenics/13_29.amc"; } > "$work/seed_asf_amc/13_29"
fi

mkdir -p "$work/seed_label_csv"
printf 'start_frame,end_frame,name\n0,99,JumpJack\n100,250,Squat\n' > "$work/seed_label_csv/labels.csv"

status=0
mkdir -p "$work/seed_detections"
# Byte 0 picks the reader (3: CSV import), byte 1 the camera count.
printf '\x03\x02frame,camera,x_px,y_px,area_px,roundness,peak,sum,sequence,exposure_sensor_s,arrival_host_s\n0,cam0,1,2,3,1,4,5,0,1.0,0.5\n' \
  > "$work/seed_detections/csv"
mkdir -p "$work/seed_calib_files"
# Byte 0 picks the reader: 0 rig, 1 wand, 2 L-frame.
printf '\x00format: mocap-rig\nversion: 1\nworld:\n  up_axis: Z\ncameras:\n  - id: cam0\n    model: pinhole-opencv\n    image_size_px: [640, 480]\n    intrinsics: {fx_px: 500, fy_px: 500, cx_px: 319.5, cy_px: 239.5}\n    distortion: {k1: 0.1, k2: 0, p1: 0, p2: 0, k3: 0, k4: 0, k5: 0, k6: 0}\n    cam_from_world:\n      rotation_wxyz: [1, 0, 0, 0]\n      translation_m: [0, 0, 2]\n' \
  > "$work/seed_calib_files/rig"
printf '\x01version: 1\nname: wand-500\nunits: mm\nmarker_positions_mm: [0, 200, 500]\nmarker_diameter_mm: 14\n' \
  > "$work/seed_calib_files/wand"
printf '\x02version: 1\nname: lframe\nunits: mm\nmarkers_mm: [[0, 0, 17], [200, 0, 17], [500, 0, 17], [0, 300, 17]]\nmarker_diameter_mm: 14\n' \
  > "$work/seed_calib_files/lframe"
# TRC: OpenSim's small samples (blank and NaN cells, e-notation).
seed trc "$data/opensim/exampleFormat.trc" "$data/opensim/dataWithEformat.trc" \
  "$data/opensim/dataWithNaNsOfDifferentCases.trc"
# C3D: a tiny file of our own writer (made from a TRC by the built CLI, when
# it is there) and the real Vicon file (libFuzzer reads its first max_len
# bytes: header, parameters with analog groups, the first frames).
seed c3d "$data/opensim/walking2.c3d"
if [ -x "$build/apps/mocap" ] && [ -f "$data/opensim/exampleFormat.trc" ]; then
  "$build/apps/mocap" convert "$data/opensim/exampleFormat.trc" "$work/seed_c3d/example.c3d" \
    >/dev/null 2>&1 || echo "note: could not write the C3D seed with $build/apps/mocap"
fi
# Marker set: two segments, three markers.
mkdir -p "$work/seed_marker_set"
printf 'format: mocap-markerset\nversion: 1\nname: seed\nunits: mm\nup_axis: Z\nskeleton:\n  bone_axis: Z\n  segments:\n    - {name: pelvis, parent: GLOBAL, translation_mm: [0, 0, 900], rotation_wxyz: [1, 0, 0, 0], bone_length_mm: 100, end_site: false}\n    - {name: thigh, parent: pelvis, translation_mm: [100, 0, 0], rotation_wxyz: [0, 1, 0, 0], bone_length_mm: 400, end_site: true}\nmarkers:\n  - {name: LASI, segment: pelvis, offset_in_segment_mm: [100, 120, 0], diameter_mm: 14}\n  - {name: RASI, segment: pelvis, offset_in_segment_mm: [-100, 120, 0], diameter_mm: 14}\n  - {name: LTHI, segment: thigh, offset_in_segment_mm: [60, 0, 200], diameter_mm: 14}\n' \
  > "$work/seed_marker_set/markerset.yaml"
# PS3 Eye payloads: byte 0 = image bytes / 4 (16), byte 1 = payload size - 13
# (28), then length-prefixed payloads: two one-payload frames (header 12,
# flags PTS|EOF with FID 0 then 1, PTS 1 then 2), 16 pixel bytes each.
mkdir -p "$work/seed_ps3eye_payload"
printf '\x04\x0f\x1c\x0c\x06\x01\x00\x00\x00\x00\x00\x00\x00\x00\x00ABCDEFGHIJKLMNOP\x1c\x0c\x07\x02\x00\x00\x00\x00\x00\x00\x00\x00\x00abcdefghijklmnop' \
  > "$work/seed_ps3eye_payload/two_frames"
# JSON summaries: byte 0 picks the names' source (0 BVH, 1 TRC, 2 raw bytes).
mkdir -p "$work/seed_json_text"
printf '\x01PathFileType\t4\t(X/Y/Z)\tw\xe9.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n100\t100\t1\t1\tmm\t100\t1\t1\nFrame#\tTime\tM\xe9\n\t\tX1\tY1\tZ1\n1\t0\t1\t2\t3\n' \
  > "$work/seed_json_text/trc"
printf '\x02caf\xc3\xa9\x00w\xe9.c3d\x00\x1b[31m\x00\xf0\x9f\x98\x80' > "$work/seed_json_text/raw"
# Live console requests: a query with a token, a path, a take name.
mkdir -p "$work/seed_live_request"
printf 'a=1&token=abc%%20d' > "$work/seed_live_request/query"
printf 'view/markers.js' > "$work/seed_live_request/path"
printf 'take_01-b.2' > "$work/seed_live_request/take"
# Rigid bodies: byte 0 = 0 a rigidbodies.yaml, 1 a props_truth.csv.
mkdir -p "$work/seed_rigid_bodies"
printf '\x00rigid_bodies:\n  - name: drone1\n    markers_mm:\n      - [0, 0, 30]\n      - [150, 0, 35]\n      - [20, 110, 30]\n      - [-70, 200, 40]\n' \
  > "$work/seed_rigid_bodies/bodies"
printf '\x01sample,time_s,prop,x_m,y_m,z_m,qw,qx,qy,qz\n0,0.00025,drone1,1,0,1,1,0,0,0\n1,0.00858333,drone1,1.01,0,1,1,0,0,0\n' \
  > "$work/seed_rigid_bodies/truth"
for target in htr bvh asf_amc label_csv detections calib_files trc c3d marker_set rigid_bodies ps3eye_payload json_text live_request; do
  exe="$build/fuzz/${target}_fuzzer"
  mkdir -p "$work/corpus_$target"
  echo "-- $target: $runs runs, seed $fuzz_seed"
  if ! "$exe" -seed="$fuzz_seed" -runs="$runs" -max_len=65536 -timeout=20 -rss_limit_mb=2048 \
      -print_final_stats=0 "$work/corpus_$target" "$work/seed_$target" \
      >"$work/$target.log" 2>&1; then
    tail -n 60 "$work/$target.log"
    echo "fuzzer $target FAILED"
    status=1
  else
    grep -E "^(Done|#[0-9]+ +DONE)" "$work/$target.log" | tail -n 1 || true
  fi
done
[ $status = 0 ] && echo "fuzzers: all passed"
exit $status
