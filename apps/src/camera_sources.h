// Real cameras for a capture session: each rig camera id looked up among the
// connected cameras (capture/camera_discovery.h) and given its driver. A rig
// camera that is not connected, or of another kind than --source asks for,
// still gets a source, one that fails at open with the reason, so the
// session keeps the rig's camera order and records the failure.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "mocap/calib/rig.h"
#include "mocap/capture/frame_source.h"
#include "mocap/capture/pipeline.h"
#include "mocap/core/status.h"

namespace mocap::apps {

struct HardwareOptions {
  std::string source = "auto";          // v4l2, ps3eye or auto (each camera by its id's kind)
  int gain = -1;                        // -1: the camera's own (PS3 Eye: 0)
  std::string ps3eye_format = "raw";    // raw Bayer or yuyv (the size is the rig's)
};

struct HardwareCamera {
  std::string kind;    // "v4l2", "ps3eye", or "" when not connected
  std::string device;  // /dev/videoN or USB BUS:ADDRESS, "" when not connected
  capture::FrameSource* source = nullptr;  // owned by the pipeline once handed over
};

struct HardwareCameras {
  std::vector<std::unique_ptr<capture::FrameSource>> sources;  // in rig order
  std::vector<HardwareCamera> cameras;                          // in rig order
  std::vector<std::string> warnings;                            // discovery's
};

Result<HardwareCameras> MakeHardwareCameras(const calib::Rig& rig, const HardwareOptions& options);

// What the camera's driver adjusted or could not set (a missing control, a
// rate rounded to the camera's table, a clamped exposure). Call while the
// source is alive.
std::vector<std::string> DriverWarnings(const HardwareCamera& camera);

// Writes <take>/cameras.json: per camera its id, kind, device, status
// ("ok", "failed at start", "failed during take"), error, frames delivered,
// frames dropped and frames rejected (and of the dropped ones those the
// pipeline dropped because detection was behind), and the driver's warnings.
struct CameraReportEntry {
  std::string id;
  std::string kind;
  std::string device;
  capture::CameraPipelineStats stats;
  std::int64_t dropped = 0;   // sequence gaps: lost on the bus, in the driver or in the pipeline
  std::int64_t rejected = 0;  // delivered but in no set: late, or held out by the synchroniser
  std::vector<std::string> warnings;
  capture::CameraSyncStats sync;  // the synchroniser's view of the camera
};
Status WriteCameraReport(const std::string& take_dir, const std::vector<CameraReportEntry>& cameras);

}  // namespace mocap::apps
