#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "capture_run.h"
#include "mocap/capture/camera_factory.h"
#include "mocap/capture/replay_source.h"
#include "mocap/simulators/simulated_capture.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::apps {
namespace {

// The rig: a file, the take's own (replay), or the built-in one.
Result<calib::Rig> LoadRig(const CaptureArgs& args, const std::string& replay_dir) {
  if (!args.rig_path.empty()) return calib::ReadRig(args.rig_path);
  if (!replay_dir.empty()) return calib::ReadRig(std::filesystem::path(replay_dir) / "rig.yaml");
  return simulators::MakeVirtualRig();
}

using Cameras = std::vector<std::unique_ptr<capture::FrameSource>>;

// The rig's cameras on their drivers; one that cannot be driven fails at
// open with the reason, so the session keeps the rig's order and records it.
Result<Cameras> RealCameras(const CaptureArgs& args, const calib::Rig& rig) {
  MOCAP_ASSIGN_OR_RETURN(const capture::DiscoveryResult found, capture::DiscoverCameras());
  for (const std::string& warning : found.warnings) CaptureWarning(warning);
  capture::CameraOpenOptions options;
  options.kind = args.source == "v4l2"     ? capture::CameraKind::kV4l2
                 : args.source == "ps3eye" ? capture::CameraKind::kPs3Eye
                                           : capture::CameraKind::kAuto;
  options.gain = args.gain;
  options.ps3eye_yuyv = args.ps3eye_format == "yuyv";
  return capture::OpenCameras(CameraIds(rig), options, found);
}

// The cameras --source names, in session order; a replay's rig keeps only
// the take's cameras, in the order the take has them.
Result<Cameras> MakeCameras(const CaptureArgs& args, const std::string& replay_dir,
                            calib::Rig& rig) {
  if (IsHardware(args.source)) return RealCameras(args, rig);
  if (!replay_dir.empty()) {
    MOCAP_ASSIGN_OR_RETURN(const std::vector<CameraId> ids,
                           capture::OrderReplayCameras(replay_dir, CameraIds(rig)));
    calib::Rig ordered = rig;
    ordered.cameras.clear();
    for (const CameraId& id : ids) ordered.cameras.push_back(*rig.Find(id));
    rig = std::move(ordered);
    return capture::MakeReplayCameras(
        replay_dir, ids,
        args.fast ? capture::ReplayPacing::kAsFastAsPossible : capture::ReplayPacing::kRealTime);
  }
  simulators::SimulatedCaptureOptions sim;
  sim.scene = args.scene == "wand"          ? simulators::StandardScene::kWand
              : args.scene == "lframe"      ? simulators::StandardScene::kLFrame
              : args.scene == "props"       ? simulators::StandardScene::kProps
              : args.scene == "props-twins" ? simulators::StandardScene::kPropsTwins
                                            : simulators::StandardScene::kPerformer;
  sim.duration_s = args.duration_s;
  sim.frame_rate_hz = args.fps;
  sim.sync =
      args.sync == "free" ? capture::SyncMode::kFreeRunning : capture::SyncMode::kHardwareTrigger;
  sim.drop_probability = args.drop_probability;
  sim.seed = args.seed;
  sim.real_time = !args.fast;
  return simulators::MakeSimulatedCaptureCameras(rig, sim);
}

}  // namespace

bool IsHardware(const std::string& source) {
  return source == "v4l2" || source == "ps3eye" || source == "auto";
}

std::string CheckSource(const std::string& source) {
  const bool replay = source.rfind("replay:", 0) == 0 && source.size() > 7;
  return source == "sim" || IsHardware(source) || replay
             ? std::string()
             : std::string("expected sim, replay:DIR, v4l2, ps3eye or auto");
}

void CaptureWarning(const std::string& warning) {
  std::cerr << kCaptureCommand << ": warning: " << warning << "\n";
}

std::vector<CameraId> CameraIds(const calib::Rig& rig) {
  std::vector<CameraId> ids;
  for (const auto& camera : rig.cameras) ids.push_back(camera.id);
  return ids;
}

Result<CaptureSetup> SetUpCapture(const CaptureArgs& args) {
  const bool replay = args.source.rfind("replay:", 0) == 0;
  const std::string replay_dir = replay ? args.source.substr(7) : "";
  if (replay && !std::filesystem::is_directory(replay_dir)) {
    return NotFoundError("--source replay:DIR: no take folder '" + replay_dir + "'");
  }
  CaptureSetup setup;
  MOCAP_ASSIGN_OR_RETURN(setup.rig, LoadRig(args, replay_dir));
  MOCAP_ASSIGN_OR_RETURN(setup.rig_text, calib::FormatRig(setup.rig));
  MOCAP_ASSIGN_OR_RETURN(setup.cameras, MakeCameras(args, replay_dir, setup.rig));
  return setup;
}

capture::CaptureSessionConfig SessionConfig(const CaptureArgs& args, const calib::Rig& rig,
                                            std::string rig_text) {
  capture::CaptureSessionConfig config;
  config.take_dir = args.out;
  for (const auto& camera : rig.cameras) {
    capture::RecordedCamera recorded;
    recorded.id = camera.id;
    recorded.format = {camera.model.width_px(), camera.model.height_px(),
                       capture::PixelFormat::kGrey8, camera.model.width_px()};
    config.session.cameras.push_back(recorded);
  }
  config.session.nominal_rate_hz = args.fps;
  config.session.sync =
      args.sync == "free" ? capture::SyncMode::kFreeRunning : capture::SyncMode::kHardwareTrigger;
  config.session.rig_snapshot = std::move(rig_text);
  config.set_timeout_s = args.set_timeout_ms * 1e-3;
  config.simulated_time = args.fast;
  config.record_frames = args.frames;
  config.real_cameras = IsHardware(args.source);
  config.exposure_us = args.exposure_us;
  return config;
}

}  // namespace mocap::apps
