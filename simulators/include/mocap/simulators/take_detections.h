// The 2-D detections of a take, wherever they are: a capture recording
// (detections.bin), a detections CSV, or a take's frames run through the
// marker detector; and their form for calibration.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/capture/detection.h"
#include "mocap/capture/marker_detector.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"
#include "mocap/core/time.h"

namespace mocap::simulators {

struct TakeDetections {
  std::vector<CameraId> cameras;  // session order: slot i is cameras[i]
  std::vector<capture::FrameSet> sets;
  HostTime origin;             // host times are relative to this
  std::string source;          // what was read, for messages
  double frame_rate_hz = 0.0;  // nominal set rate of the take
  // Damage the reader found and read past (corrupt or cut chunks, a take
  // that was never closed), one sentence each, counts last: every command
  // that reads a take shows them.
  std::vector<std::string> warnings;
};

// Camera order of a take folder: its rig.yaml's where there is one (only
// cameras with frames), else as the frames list them.
Result<std::vector<CameraId>> TakeCameraOrder(const std::filesystem::path& take);

// Runs the detector and synchroniser over a take's frames (frames.csv +
// PNGs), as fast as possible, at the take's rate and sync mode.
Result<TakeDetections> DetectTakeFrames(const std::filesystem::path& take,
                                        const capture::DetectorOptions& detector);

// detections.bin (a capture recording), else detections.csv, else the
// frames through the detector.
Result<TakeDetections> LoadTakeDetections(const std::filesystem::path& take,
                                          const capture::DetectorOptions& detector = {});

// A detections CSV whose camera ids must be among `cameras`.
Result<TakeDetections> LoadDetectionsCsv(const std::filesystem::path& csv,
                                         std::span<const CameraId> cameras);

// The take's nominal frame-set rate, else (none recorded) the median
// spacing of its set instants; an error naming the source when there are
// too few sets to tell.
Result<double> TakeRateHz(const TakeDetections& detections);

// Each set's instant, seconds from `detections.origin`.
std::vector<double> SetTimesS(const TakeDetections& detections);

// Blob centroids per frame set and camera, camera indices into `rig_ids`
// (cameras of the detections that the rig lacks are an error naming them).
Result<std::vector<calib::BlobFrame>> ToBlobFrames(const TakeDetections& detections,
                                                   std::span<const CameraId> rig_ids);

}  // namespace mocap::simulators
