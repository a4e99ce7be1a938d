// What the marker detector finds in one frame, and the frame sets the
// synchroniser assembles from all cameras: the 2-D data a take records.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "mocap/core/time.h"

namespace mocap::capture {

// How a rig's cameras are timed.
enum class SyncMode {
  kHardwareTrigger,  // all cameras expose on a common trigger
  kFreeRunning,      // each camera runs on its own clock and phase
};
std::string_view SyncModeName(SyncMode mode);  // "hardware", "free"

// One bright blob (a marker image, or a reflection the masks did not catch).
struct Blob {
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();  // intensity-weighted, background removed
  float area_px = 0.0f;      // pixels above threshold
  float roundness = 0.0f;    // minor / major axis of the second moments, 1 = circle
  float peak = 0.0f;         // brightest pixel, DN of the frame's format
  float sum = 0.0f;          // background-removed intensity summed over the blob, DN
};

// A frame's detections with the frame's timing. Vectors keep their capacity
// when reused, so steady-state detection does not allocate.
struct FrameDetections {
  int camera = 0;
  std::int64_t sequence = 0;
  SensorTime exposure_start;  // camera clock
  HostTime arrival;           // host monotonic clock
  std::vector<Blob> blobs;
};

// One camera's part of a frame set.
struct CameraSlot {
  bool present = false;       // false: no frame from this camera for this set
  FrameDetections detections;
  // This camera's exposure start mapped to the host clock minus the set's
  // instant, seconds (0 with hardware sync; the skew free-running cameras have).
  double skew_s = 0.0;
};

// The frames of all cameras that belong to one instant.
struct FrameSet {
  std::int64_t index = 0;    // consecutive, from 0
  HostTime time;             // the set's instant (mean mapped exposure start), host clock
  std::vector<CameraSlot> cameras;  // one per camera, in session order
  int present_count() const {
    int n = 0;
    for (const CameraSlot& slot : cameras) n += slot.present ? 1 : 0;
    return n;
  }
  bool partial() const { return present_count() < static_cast<int>(cameras.size()); }
};

}  // namespace mocap::capture
