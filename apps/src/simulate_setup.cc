#include "simulate_setup.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <system_error>
#include <utility>

#include "mocap/reconstruct/rigid_body.h"
#include "mocap/simulators/virtual_rig.h"
#include "motion_input.h"
#include "performer_marker_set.h"

namespace mocap::apps {

using namespace mocap::simulators;
namespace fs = std::filesystem;

Result<calib::Rig> LoadRig(const SimulateArgs& args) {
  if (!args.rig_path.empty()) return calib::ReadRig(args.rig_path);
  VirtualRigOptions options;
  options.num_cameras = args.cameras;
  if (Status s = ParseImageSize(args.resolution, "--resolution", &options); !s.ok()) return s;
  return MakeVirtualRig(options);
}

Result<SimulationOptions> SimulationOptionsOf(const SimulateArgs& args) {
  SimulationOptions sim;
  sim.timing.sync = args.sync == "free" ? SyncMode::kFreeRunning : SyncMode::kHardwareTrigger;
  sim.timing.frame_rate_hz = args.fps;
  sim.timing.exposure_us = args.exposure_us;
  sim.timing.drop_probability = args.drop_probability;
  sim.timing.delivery_jitter_s = args.jitter_ms * 1e-3;
  sim.timing.seed = args.seed;
  MOCAP_ASSIGN_OR_RETURN(sim.render.noise, ParseNoiseLevel(args.noise, "--noise"));
  sim.render.format = args.bits == 8    ? PixelFormat::kGrey8
                      : args.bits == 10 ? PixelFormat::kY10
                                        : PixelFormat::kY16;
  sim.render.motion_blur_samples = args.blur_samples;
  sim.render.static_reflections_per_camera = args.reflections;
  if (args.no_strobes) sim.render.strobe_ring_radius_m = 0.0;
  sim.render.seed = args.seed;
  sim.render_images = args.frames;
  return sim;
}

Result<Scene> MakeScene(const SimulateArgs& args) {
  SceneRequest request;
  request.kind = args.scene;
  request.seconds = args.seconds;
  request.seed = args.seed;
  request.routine_frame_rate_hz = std::clamp(args.fps, 120.0, 480.0);
  request.routine_height_m = args.height_m;
  request.motion_name = args.motion_path;
  // The marker-set model reconstruction labels with and solves the
  // skeleton of (the subject as the simulator dressed it).
  request.format_marker_set = [](const Performer& performer, Axis up_axis) {
    return reconstruct::FormatMarkerSet(MarkerSetOfPerformer(performer, up_axis));
  };
  // The props' rigid-body definitions, for rigid-body tracking.
  request.format_rigid_bodies =
      [](const std::vector<RigidPropDefinition>& props) -> Result<std::string> {
    reconstruct::RigidBodySet set;
    for (const RigidPropDefinition& prop : props) {
      set.bodies.push_back({prop.name, prop.markers_in_body_m});
    }
    MOCAP_RETURN_IF_ERROR(reconstruct::ValidateRigidBodies(set).WithContext("rigidbodies.yaml"));
    return reconstruct::FormatRigidBodies(set);
  };
  if (args.scene == "performer" && !args.motion_path.empty()) {
    MOCAP_ASSIGN_OR_RETURN(LoadedMotion loaded,
                           LoadMotionInput(args.motion_path, args.motion_input));
    for (const auto& warning : loaded.warnings) {
      std::cerr << "mocap simulate: warning: " << args.motion_path << ": " << warning << "\n";
    }
    request.motion = std::move(loaded.motion);
  }
  MOCAP_ASSIGN_OR_RETURN(Scene scene, BuildScene(std::move(request)));
  scene.truth.seed = args.seed;
  scene.truth.command_line = args.command_line;
  return scene;
}

Status CheckFramesFit(const SimulateArgs& args, double estimate_bytes) {
  std::error_code ec;
  const fs::path parent = fs::absolute(fs::path(args.out), ec).parent_path();
  const fs::space_info space = fs::space(parent, ec);
  if (!ec && estimate_bytes > 0.9 * static_cast<double>(space.available)) {
    return FailedPreconditionError(fmt::format(
        "the frames would take about {:.1f} GB but {} has {:.1f} GB free; use --no-frames "
        "(timing and 2-D truth only) or fewer --seconds",
        estimate_bytes / 1e9, parent.string(), static_cast<double>(space.available) / 1e9));
  }
  if (estimate_bytes > 4e9 && !args.frames_explicit) {
    return FailedPreconditionError(
        fmt::format("the frames would take about {:.1f} GB; pass --frames to write them anyway, or "
                    "--no-frames for timing and 2-D truth only",
                    estimate_bytes / 1e9));
  }
  return Status::Ok();
}

TakeWriteOptions WriteOptionsOf(const SimulateArgs& args) {
  TakeWriteOptions write;
  write.write_frames = args.frames;
  write.threads = args.threads;
  write.detections.write = args.detections;
  write.detections.noise_px = args.detection_noise_px;
  write.detections.outlier_fraction = args.outlier_fraction;
  write.detections.seed = args.seed;
  return write;
}

}  // namespace mocap::apps
