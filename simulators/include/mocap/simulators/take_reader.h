// The truth of a simulated take, read back from the files take_writer.h
// writes: take.json (how the take was made), markers.csv (where every marker
// really was) and truth_2d.csv (where each camera saw it). The take's
// frames.csv is capture's (capture/frame_files.h, ReadFrameIndex). One
// reader for every command that compares with the truth; errors name
// file:line.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "mocap/capture/synchronizer.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"

namespace mocap::simulators {

struct TakeTiming {
  double frame_rate_hz = 120.0;
  capture::SyncMode sync = capture::SyncMode::kHardwareTrigger;
  double exposure_s = 0.0;  // 0 when take.json does not say
};

// take.json's timing; these defaults for a take without take.json (a
// capture's). A take.json that is not a JSON object is an error.
Result<TakeTiming> ReadTakeTiming(const std::filesystem::path& take);

// markers.csv: every marker's true position at each frame's mid-exposure.
struct TruthMarkers {
  std::vector<std::string> names;            // in order of first appearance
  std::vector<double> frame_times_s;         // per frame, from the take's time 0
  std::vector<Eigen::Vector3d> positions_m;  // [frame * names.size() + marker], NaN where absent
  int num_frames() const { return static_cast<int>(frame_times_s.size()); }
};
Result<TruthMarkers> ReadTruthMarkers(const std::filesystem::path& take);

// A row of truth_2d.csv: a marker in a camera's frame.
struct TruthImagePoint {
  CameraId camera;
  std::int64_t sequence = 0;         // the camera's frame counter
  double mid_exposure_host_s = 0.0;  // the instant it refers to
  std::string marker;
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  double radius_px = 0.0;
  double depth_m = 0.0;
};
// truth_2d.csv streamed: `visit` sees each row in turn (a whole routine's
// truth is a million rows; the reference is reused between calls).
using TruthPointVisitor = std::function<void(const TruthImagePoint&)>;
Status VisitTruthImagePoints(const std::filesystem::path& take, const TruthPointVisitor& visit);
// All of them at once (small takes, tests).
Result<std::vector<TruthImagePoint>> ReadTruthImagePoints(const std::filesystem::path& take);

// Per sample of `truth` (its positions_m layout), how many cameras saw it:
// the take's truth_2d.csv points at that frame's instant, at most 255.
Result<std::vector<std::uint8_t>> CountViews(const TruthMarkers& truth,
                                             const std::filesystem::path& take);

}  // namespace mocap::simulators
