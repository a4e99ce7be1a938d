// Rigid props for rigid-body tracking: three small drones (and, on request,
// a near-identical pair of "twins") flying through the capture volume, each
// a fixed cluster of markers on top of two crossing arms that hide markers
// from cameras below and from each other. The scene comes with the true
// pose of every prop at every sample, and the truth as a CSV file a take
// carries (props_truth.csv).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mocap/core/rigid_transform.h"
#include "mocap/core/status.h"
#include "mocap/simulators/scene.h"

namespace mocap::simulators {

struct RigidPropDefinition {
  std::string name;                                // "drone1"; markers are "<name>-<k>"
  std::vector<Eigen::Vector3d> markers_in_body_m;  // body frame: z up, arms at z = 0
};

struct RigidPropsOptions {
  // Adds "twin1" and "twin2": the same 4-marker layout except one marker
  // moved by about 8 mm, the pair a rigid-body geometry check must flag.
  bool twins = false;
  double duration_s = 30.0;
  double sample_rate_hz = 480.0;  // scene samples (>= camera rate)
  std::uint32_t seed = 1;         // the flight paths and attitudes
  // Region the drone centres fly in: x and y centred on the origin, z from
  // flight_floor_m up; metres, world frame (z up).
  Eigen::Vector3d flight_size_m{3.0, 3.0, 1.4};
  double flight_floor_m = 0.5;
  double speed_m_per_s = 1.0;  // typical speed of a drone centre
  double marker_diameter_m = 0.014;
};
Status ValidateRigidPropsOptions(const RigidPropsOptions& options);

// The true poses of the props, sampled at a fixed rate from time 0.
struct RigidPropsTruth {
  // In pose order. Read from props_truth.csv, the names only (no markers).
  std::vector<RigidPropDefinition> props;
  double sample_rate_hz = 0.0;
  int num_samples = 0;
  double first_time_s = 0.0;  // sample 0's instant
  // Sample-major: world_from_prop[s * props.size() + p], sample s at
  // first_time_s + s / sample_rate_hz seconds.
  std::vector<RigidTransform> world_from_prop;

  int num_props() const { return static_cast<int>(props.size()); }
  const RigidTransform& PoseAtSample(int sample, int prop) const {
    return world_from_prop[static_cast<std::size_t>(sample) * props.size() +
                           static_cast<std::size_t>(prop)];
  }
  // Between samples: translation interpolated linearly, rotation by slerp;
  // `time_s` clamped to the sampled span. Needs num_samples >= 1.
  RigidTransform PoseAt(double time_s, int prop) const;
};

struct RigidPropsScene {
  SceneTrack track;       // kind "props"; markers "drone1-0", ...; 2 arm capsules per prop
  RigidPropsTruth truth;  // at the track's samples
};

// Three drones "drone1" (4 markers), "drone2" (5), "drone3" (4) with fixed,
// asymmetric layouts, flying smooth seeded paths (uniform Catmull-Rom
// splines, one knot a second) at about speed_m_per_s while turning about
// the vertical through full circles and rolling and pitching up to 25 deg.
// Every 5 s two of them pass one above the other (centres about 0.18-0.23
// m apart), the twins first when there are twins; otherwise they keep well
// apart, never closer than 0.15 m (checked; InternalError when 20 seeded
// tries all fail, which no tested volume and seed does). Deterministic for
// a seed.
Result<RigidPropsScene> MakeRigidPropsScene(const RigidPropsOptions& options = {});

// props_truth.csv: a header row then one row per sample and prop,
//   sample,time_s,prop,x_m,y_m,z_m,qw,qx,qy,qz
// (world_from_prop: translation in metres, rotation as a unit quaternion),
// samples 0, 1, ... at time_s = first + sample / rate. Errors name file:line.
std::string FormatRigidPropsTruth(const RigidPropsTruth& truth);
Result<RigidPropsTruth> ReadRigidPropsTruth(const std::filesystem::path& csv);
Result<RigidPropsTruth> ParseRigidPropsTruth(std::string text, std::string file_name);

// The truth resampled at `rate_hz` from `first_time_s` to the end of its
// span (PoseAt at first_time_s + s / rate_hz), for writing at a take's
// frame instants.
RigidPropsTruth ResampleRigidPropsTruth(const RigidPropsTruth& truth, double rate_hz,
                                        double first_time_s = 0.0);

}  // namespace mocap::simulators
