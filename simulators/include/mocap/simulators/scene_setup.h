// What a simulated take films, from a few choices: the sensor-noise level
// and image size as text, the scene (wand, single marker, L-frame, rigid
// props or performer) with its length, and the performer's motion cut to
// length and stood in the rig's world. `mocap simulate` is its user.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/motion.h"
#include "mocap/core/rigid_transform.h"
#include "mocap/core/status.h"
#include "mocap/simulators/frame_source.h"
#include "mocap/simulators/ir_renderer.h"
#include "mocap/simulators/performer.h"
#include "mocap/simulators/rigid_props.h"
#include "mocap/simulators/scene.h"
#include "mocap/simulators/take_writer.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::simulators {

// Sensor noise from "none", "low", "default", "high" or a read noise in DN
// (8-bit scale) in [0, 50]. Errors start with `field` (the option or key
// the text came from).
Result<NoiseOptions> ParseNoiseLevel(std::string_view text, std::string_view field);

// Image size "WIDTHxHEIGHT" (e.g. 1280x1024) into `options`' width_px and
// height_px. Errors start with `field`.
Status ParseImageSize(std::string_view text, std::string_view field, VirtualRigOptions* options);

// The first `frames` (<= motion.num_frames()) frames of `motion`.
Motion TruncateMotion(const Motion& motion, int frames);

// The labels cut to frames [0, frames); labels left empty are dropped.
std::vector<analysis::LabelInterval> ClipLabels(const std::vector<analysis::LabelInterval>& labels,
                                                int frames);

// `motion` expressed in the rig's world: roots moved by world_from_motion,
// up axis Z.
Motion MotionInWorld(const Motion& motion, const RigidTransform& world_from_motion);

// Frames of a motion at `frame_rate_hz` that cover `seconds` (> 0): the
// frames up to and including the first at or after `seconds`, at most
// `num_frames`.
int FramesCovering(double seconds, double frame_rate_hz, int num_frames);

struct SceneRequest {
  // "wand", "marker" (one waved marker), "lframe", "props" (three drones),
  // "props-twins" (the drones and a near-identical pair) or "performer".
  std::string kind;
  double seconds = 0.0;    // length to film; 0 = the scene's default (wand 20 s, L-frame 1 s,
                           // props 30 s, performer the whole motion)
  std::uint32_t seed = 1;  // wand path, props' flights and routine
  // Performer: the motion to drive it with (stood upright and centred in
  // the volume) and its name for messages and the take's description; none
  // = the built-in calisthenics routine at this rate and height.
  std::optional<Motion> motion;
  std::string motion_name;
  double routine_frame_rate_hz = 120.0;
  double routine_height_m = 1.75;
  // Performer: the marker-set file (markerset.yaml) for the performer as
  // dressed, whose format another module owns; none = no such file.
  std::function<Result<std::string>(const Performer&, Axis up_axis)> format_marker_set;
  // Props: the rigid-body definitions file (rigidbodies.yaml) for the
  // props' layouts, whose format another module owns; none = no such file.
  std::function<Result<std::string>(const std::vector<RigidPropDefinition>&)> format_rigid_bodies;
};

struct Scene {
  SceneTrack track;
  SceneTruth truth;  // description, props (and their poses) or motion and labels, extra files
};

// The scene of `request`. Errors name the scene part that failed (the
// motion's name or "performer" for a performer that cannot be dressed).
Result<Scene> BuildScene(SceneRequest request);

// Bytes the frames of `frames` would take as PNG: noisy IR frames hardly
// compress (about 2.3 bits per pixel at the default noise, measured), so
// the estimate is checked before filming, not after the disk is full.
double EstimateFrameBytes(const SimulatedFrameSource& frames, const RenderOptions& render);

}  // namespace mocap::simulators
