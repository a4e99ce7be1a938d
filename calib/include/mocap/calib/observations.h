// What calibration reads: blob centroids per camera and frame (as the marker
// detector reports them, distorted pixels), and observations of known
// markers once the props have been identified in them.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

namespace mocap::calib {

// Blob centroids one camera saw in one frame set.
struct CameraBlobs {
  int camera = 0;  // index into the rig's camera list
  std::vector<Eigen::Vector2d> blobs_px;
  // This camera's exposure minus the frame set's instant, seconds (the skew
  // of free-running cameras; 0 with hardware sync).
  double time_offset_s = 0.0;
};

// One frame set: every camera that delivered a frame for this instant.
struct BlobFrame {
  std::int64_t frame = 0;  // frame-set index
  std::vector<CameraBlobs> views;
};

// Marker `marker` of the prop (wand marker in wand order; 0 in single-marker
// mode) seen by `camera` in frame set `frame` at `pixel_px`.
struct MarkerObservation {
  std::int64_t frame = 0;
  int camera = 0;
  int marker = 0;
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();
};

struct StaticBlobOptions {
  double radius_px = 1.5;      // blobs this close count as the same place
  double min_fraction = 0.3;   // of a camera's frames: at least this often = static
  int min_frames = 10;         // cameras with fewer frames are left alone
};

// Removes blobs that stay put: other cameras' strobes and reflections, lit in
// a large share of a camera's frames at the same pixel. A waved wand or marker
// never is; masks learned from the empty volume do the same job at capture
// time. Returns the number of blobs removed per camera (`camera_count`).
std::vector<std::int64_t> RemoveStaticBlobs(std::span<BlobFrame> frames, int camera_count,
                                            const StaticBlobOptions& options = {});

}  // namespace mocap::calib
