// Camera discovery from sysfs: every V4L2 capture node and every PS3 Eye
// (USB 1415:2000) with an id that survives restarts and re-plugging, so rig
// files can name cameras by it. Ids, most stable first:
//   v4l2:serial:<USB serial>   the camera moves with its serial
//   v4l2:path:usb-<port path>  the camera is known by the USB port it is in
//                              (as /dev/v4l/by-path), e.g. v4l2:path:usb-1-2.3
//   v4l2:dev:<node>            no USB parent: only the device node (not stable
//                              across re-plugging; a warning says so)
//   ps3eye:path:usb-<port path>  PS3 Eyes have no serial
// A PS3 Eye bound to the kernel's gspca_ov534 driver shows up twice, as a
// v4l2 node and as a ps3eye USB device: the two ways to drive it.
#pragma once

#include <string>
#include <vector>

#include "mocap/core/status.h"

namespace mocap::capture {

struct DiscoveredCamera {
  std::string id;        // stable id (see above)
  std::string kind;      // "v4l2" or "ps3eye"
  std::string device;    // /dev/videoN, or USB "bus:address" (001:005) for ps3eye
  std::string name;      // V4L2 card name or USB product
  std::string bus_path;  // "usb-1-2.3" (port path), empty when not on USB
  std::string serial;    // USB serial, empty when the device has none
};

struct DiscoveryOptions {
  // Where sysfs and device nodes live; tests may point them elsewhere (under
  // umockdev the preload redirects /sys and /dev itself, so keep these).
  std::string sysfs_root = "/sys";
  std::string dev_root = "/dev";
  // Open each V4L2 node and drop those whose device_caps lack video capture
  // (metadata, output); nodes that cannot be queried are judged by sysfs
  // `index` alone (index 0 is the capture node of a UVC interface).
  bool query_devices = true;
};

struct DiscoveryResult {
  std::vector<DiscoveredCamera> cameras;  // sorted by id, ids unique
  std::vector<std::string> warnings;      // entries skipped or weakly identified
};

// Fails only when sysfs_root is not a directory; everything else unreadable
// is skipped with a warning.
Result<DiscoveryResult> DiscoverCameras(const DiscoveryOptions& options = {});

}  // namespace mocap::capture
