// The marker detector measured against a simulated take's 2-D truth.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>

#include "mocap/capture/detection.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"
#include "mocap/simulators/take_reader.h"

namespace mocap::simulators {

struct DetectionScore {
  std::int64_t markers = 0;   // true markers in the detected frames
  std::int64_t found = 0;     // of them, with a blob within match_px
  std::int64_t blobs = 0;     // every blob detected; blobs - found are no marker
  double rms_error_px = 0.0;  // centroid error of the found ones
  double max_error_px = 0.0;
  double found_percent() const { return markers > 0 ? 100.0 * found / markers : 0.0; }
};

// The blobs of `sets` (slot i is camera ids[i]) against the true centres of
// the same camera frames (camera and sequence) in the take's truth_2d.csv.
Result<DetectionScore> ScoreDetections(std::span<const capture::FrameSet> sets,
                                       std::span<const CameraId> ids,
                                       const std::filesystem::path& take, double match_px);

}  // namespace mocap::simulators
