#include "mocap/simulators/scene_setup.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "mocap/core/text.h"
#include "mocap/simulators/calisthenics.h"
#include "mocap/simulators/props.h"

namespace mocap::simulators {
namespace {

Result<Scene> BuildPropScene(const SceneRequest& request) {
  Scene scene;
  if (request.kind == "lframe") {
    LFrameOptions lframe;
    lframe.duration_s = request.seconds > 0 ? request.seconds : 1.0;
    MOCAP_ASSIGN_OR_RETURN(scene.track, MakeLFrameTrack(lframe));
    scene.truth.description = "L-frame on the floor";
    scene.truth.world_from_lframe = lframe.world_from_lframe;
    scene.truth.lframe_markers_in_lframe_m = lframe.markers_in_lframe_m;
    scene.truth.lframe_marker_lift_m = lframe.frame_thickness_m + 0.5 * lframe.marker_diameter_m;
    return scene;
  }
  // The single marker follows the wand's path (its first marker).
  WandOptions wand;
  wand.duration_s = request.seconds > 0 ? request.seconds : 20.0;
  wand.seed = request.seed;
  const bool single = request.kind == "marker";
  MOCAP_ASSIGN_OR_RETURN(scene.track, single ? MakeSingleMarkerTrack(wand) : MakeWandTrack(wand));
  if (single) {
    scene.truth.description = "one marker waved through the volume";
  } else {
    scene.truth.description = "wand waved through the volume";
    scene.truth.wand_marker_positions_m = wand.marker_positions_m;
  }
  return scene;
}

// Drones flying (and the twins, for "props-twins"), their poses the truth.
Result<Scene> BuildRigidPropsScene(const SceneRequest& request) {
  RigidPropsOptions options;
  options.twins = request.kind == "props-twins";
  options.duration_s = request.seconds > 0 ? request.seconds : 30.0;
  options.seed = request.seed;
  MOCAP_ASSIGN_OR_RETURN(RigidPropsScene props, MakeRigidPropsScene(options));
  Scene scene;
  scene.truth.description =
      options.twins ? "three drones and two near-identical twins flying" : "three drones flying";
  if (request.format_rigid_bodies) {
    MOCAP_ASSIGN_OR_RETURN(std::string bodies, request.format_rigid_bodies(props.truth.props));
    scene.truth.extra_files.emplace_back("rigidbodies.yaml", std::move(bodies));
  }
  scene.track = std::move(props.track);
  scene.truth.rigid_props = std::move(props.truth);
  return scene;
}

// The performer's motion (the request's, else the routine's, with its
// labels) and where it stands in the world.
Status PerformerMotion(SceneRequest& request, Motion* motion, RigidTransform* world_from_motion,
                       SceneTruth* truth) {
  if (request.motion) {
    *motion = std::move(*request.motion);
    *world_from_motion = CentreMotionInVolume(*motion);
    truth->description = "motion file " + request.motion_name;
    return Status::Ok();
  }
  RoutineOptions routine_options;
  routine_options.frame_rate_hz = request.routine_frame_rate_hz;
  routine_options.height_m = request.routine_height_m;
  routine_options.seed = request.seed;
  MOCAP_ASSIGN_OR_RETURN(Routine routine, MakeCalisthenicsRoutine(routine_options));
  *motion = std::move(routine.motion);
  truth->labels = std::move(routine.labels);
  truth->repetitions = std::move(routine.repetitions);
  truth->description = "calisthenics routine";
  return Status::Ok();
}

Result<Scene> BuildPerformerScene(SceneRequest request) {
  Scene scene;
  Motion motion;
  RigidTransform world_from_motion;
  if (Status s = PerformerMotion(request, &motion, &world_from_motion, &scene.truth); !s.ok()) {
    return s;
  }
  if (request.seconds > 0) {
    const int frames = FramesCovering(request.seconds, motion.frame_rate_hz(), motion.num_frames());
    motion = TruncateMotion(motion, frames);
    scene.truth.labels = ClipLabels(scene.truth.labels, frames);
    scene.truth.repetitions = ClipLabels(scene.truth.repetitions, frames);
  }
  auto performer = MakePerformer(motion.skeleton(), motion.up_axis());
  if (!performer.ok()) {
    return performer.status().WithContext(request.motion_name.empty() ? "performer"
                                                                      : request.motion_name);
  }
  if (request.format_marker_set) {
    MOCAP_ASSIGN_OR_RETURN(std::string marker_set,
                           request.format_marker_set(performer.value(), motion.up_axis()));
    scene.truth.extra_files.emplace_back("markerset.yaml", std::move(marker_set));
  }
  MOCAP_ASSIGN_OR_RETURN(scene.track,
                         MakePerformerTrack(performer.value(), motion, world_from_motion));
  scene.truth.motion = MotionInWorld(motion, world_from_motion);
  return scene;
}

}  // namespace

Result<NoiseOptions> ParseNoiseLevel(std::string_view text, std::string_view field) {
  NoiseOptions noise;
  if (text == "none") {
    noise.enabled = false;
  } else if (text == "low") {
    noise.read_noise_dn = 0.4;
    noise.shot_noise_dn2_per_dn = 0.1;
  } else if (text == "default") {
  } else if (text == "high") {
    noise.black_level_dn = 6.0;
    noise.read_noise_dn = 2.5;
    noise.shot_noise_dn2_per_dn = 0.6;
  } else {
    double read_noise = 0.0;
    if (!text::ParseDouble(text, &read_noise) || !(read_noise >= 0.0) || read_noise > 50.0) {
      return InvalidArgumentError(std::string(field) +
                                  ": expected none, low, default, high or a read noise in "
                                  "DN between 0 and 50, got '" +
                                  std::string(text) + "'");
    }
    noise.read_noise_dn = read_noise;
  }
  return noise;
}

Status ParseImageSize(std::string_view text, std::string_view field, VirtualRigOptions* options) {
  const std::string copy(text);
  int width = 0;
  int height = 0;
  char x = 0;
  if (std::sscanf(copy.c_str(), "%d%c%d", &width, &x, &height) != 3 || x != 'x') {
    return InvalidArgumentError(std::string(field) +
                                ": expected WIDTHxHEIGHT such as 1280x1024, got '" + copy + "'");
  }
  options->width_px = width;
  options->height_px = height;
  return Status::Ok();
}

Motion TruncateMotion(const Motion& motion, int frames) {
  Motion out(motion.skeleton(), frames, motion.frame_rate_hz());
  out.set_up_axis(motion.up_axis());
  for (int f = 0; f < frames; ++f) {
    for (int s = 0; s < motion.num_segments(); ++s) {
      out.set_parent_from_segment(FrameIndex(f), SegmentIndex(s),
                                  motion.parent_from_segment(FrameIndex(f), SegmentIndex(s)));
      out.set_present(FrameIndex(f), SegmentIndex(s),
                      motion.present(FrameIndex(f), SegmentIndex(s)));
    }
  }
  return out;
}

std::vector<analysis::LabelInterval> ClipLabels(const std::vector<analysis::LabelInterval>& labels,
                                                int frames) {
  std::vector<analysis::LabelInterval> out;
  for (auto label : labels) {
    label.frames.end = std::min(label.frames.end, frames);
    if (label.frames.begin < label.frames.end) out.push_back(label);
  }
  return out;
}

Motion MotionInWorld(const Motion& motion, const RigidTransform& world_from_motion) {
  Motion out = motion;
  out.set_up_axis(Axis::kZ);
  for (SegmentIndex root : motion.skeleton().Roots()) {
    for (int f = 0; f < motion.num_frames(); ++f) {
      out.set_parent_from_segment(
          FrameIndex(f), root, world_from_motion * motion.parent_from_segment(FrameIndex(f), root));
    }
  }
  return out;
}

int FramesCovering(double seconds, double frame_rate_hz, int num_frames) {
  return std::min(num_frames, static_cast<int>(std::ceil(seconds * frame_rate_hz)) + 1);
}

Result<Scene> BuildScene(SceneRequest request) {
  if (request.kind == "wand" || request.kind == "marker" || request.kind == "lframe") {
    return BuildPropScene(request);
  }
  if (request.kind == "props" || request.kind == "props-twins")
    return BuildRigidPropsScene(request);
  return BuildPerformerScene(std::move(request));
}

double EstimateFrameBytes(const SimulatedFrameSource& frames, const RenderOptions& render) {
  std::uintmax_t pixels = 0;
  for (const auto& camera : frames.rig().cameras) {
    pixels += static_cast<std::uintmax_t>(camera.model.width_px()) * camera.model.height_px();
  }
  const double bytes_per_pixel =
      (render.noise.enabled ? 0.3 : 0.01) * (render.format == PixelFormat::kGrey8 ? 1.0 : 1.8);
  return static_cast<double>(frames.frames_total()) * static_cast<double>(pixels) /
         static_cast<double>(frames.rig().cameras.size()) * bytes_per_pixel;
}

}  // namespace mocap::simulators
