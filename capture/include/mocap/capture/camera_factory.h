// Real cameras by id: a rig's "v4l2:..." and "ps3eye:..." ids (as
// camera_discovery.h makes them) found among the connected cameras and given
// their driver, in the manner of libcamera's CameraManager::get(id).
#pragma once

#include <memory>
#include <vector>

#include "mocap/capture/camera_discovery.h"
#include "mocap/capture/frame_source.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"

namespace mocap::capture {

enum class CameraKind { kAuto, kV4l2, kPs3Eye };

struct CameraOpenOptions {
  CameraKind kind = CameraKind::kAuto;  // only cameras of this kind; auto: each as its id says
  int gain = -1;             // -1: the camera's own (PS3 Eye: 0); V4L2 device units, PS3 Eye 0-63
  bool ps3eye_yuyv = false;  // PS3 Eye: YUYV over USB instead of raw Bayer (twice the bandwidth)
};

// The driver for camera `id`, index `camera_index` in the session, among
// `connected` (DiscoverCameras). The source is closed: the pipeline opens
// it. Fails, saying why, when the id names no camera kind, a kind other
// than options.kind, or a camera that is not connected.
Result<std::unique_ptr<FrameSource>> OpenCamera(const CameraId& id, int camera_index,
                                                const CameraOpenOptions& options,
                                                const DiscoveryResult& connected);

// A camera that cannot be driven: its Open fails with `why`. A session
// keeps its rig's camera order with it and records the failure.
std::unique_ptr<FrameSource> MakeUnavailableCamera(CameraId id, Status why);

// A session's cameras: `ids` in order (camera index i is ids[i]), each as
// OpenCamera gives it or, when it cannot be driven, an unavailable camera
// that fails at open with the reason, so that the session keeps the rig's
// order and records the failure.
std::vector<std::unique_ptr<FrameSource>> OpenCameras(const std::vector<CameraId>& ids,
                                                      const CameraOpenOptions& options,
                                                      const DiscoveryResult& connected);

}  // namespace mocap::capture
