// The cameras attached to this machine as `mocap cameras` shows them: a
// table or JSON, which driver serves a camera that shows up twice, and the
// format a V4L2 camera streams at by default.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "mocap/capture/camera_discovery.h"
#include "mocap/capture/frame.h"
#include "mocap/core/status.h"

namespace mocap::capture {

// Aligned columns id, kind, device, name, one camera a line;
// "no cameras found\n" when there are none.
std::string CameraTable(const std::vector<DiscoveredCamera>& cameras);

// A JSON array, one object per camera with every field of DiscoveredCamera.
nlohmann::json CameraListJson(const std::vector<DiscoveredCamera>& cameras);

// A PS3 Eye bound to gspca_ov534 shows up twice: as a PS3 Eye (USB) and as a
// V4L2 node on the same USB port. For such a V4L2 node, the PS3 Eye's id;
// empty for any other camera.
std::string Ps3EyeOnSamePort(const std::vector<DiscoveredCamera>& cameras,
                             const DiscoveredCamera& camera);

// The format a V4L2 camera streams at when not told otherwise (its current
// format): the device is opened, configured with one buffer, and closed.
Result<FrameFormat> V4l2DefaultFormat(const DiscoveredCamera& camera);

}  // namespace mocap::capture
