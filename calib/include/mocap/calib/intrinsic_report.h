// What `mocap calibrate intrinsics` makes of an intrinsic calibration: the
// one-camera rig file it writes, the per-view table it prints and its JSON.
#pragma once

#include <cstddef>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>

#include "mocap/calib/intrinsic_calibration.h"
#include "mocap/calib/rig.h"
#include "mocap/core/ids.h"

namespace mocap::calib {

// One camera `id` with the solved model at the origin (cam_from_world
// identity); provenance names the board (`pattern` as given, e.g.
// "chessboard:9x6", and `square_mm`), the image count and the time; quality
// holds the RMS and the views used.
Rig IntrinsicRig(const IntrinsicResult& result, const CameraId& id, std::string_view pattern,
                 double square_mm, std::size_t image_count);

// Per view: image, corners, RMS and status ("used", "rejected: rms 2.31 px",
// "not used: no pattern"); then the camera, its distortion (k4-k6 with
// `rational`) and "RMS reprojection error 0.2310 px over 12 of 14 views"
// (no newline after the last line).
std::string IntrinsicSummaryText(const IntrinsicResult& result, const CameraId& id, bool rational);

// {"camera_id", "rms_px", "views_used", "width_px", "height_px", "fx", "fy",
// "cx", "cy", "distortion": {k1..k3[, k4..k6]}, "views": [...]}.
nlohmann::json IntrinsicResultJson(const IntrinsicResult& result, const CameraId& id,
                                   bool rational);

}  // namespace mocap::calib
