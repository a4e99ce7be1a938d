// A simulated take of the rigid props (three drones) as rigid-body tests
// and sweeps need it: the true rig, the bodies, noisy 2-D detections per
// frame set and the true poses.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/rigid_body.h"
#include "mocap/reconstruct/rigid_body_take.h"
#include "mocap/simulators/rigid_props.h"
#include "mocap/testing/performer_scene.h"

namespace mocap::testing {

struct PropsSceneOptions {
  FilmOptions film;
  bool twins = false;
  std::uint32_t flight_seed = 1;  // the paths
  double speed_m_per_s = 1.0;     // typical speed of a drone
  // The calisthenics performer in the same take, among the drones.
  bool with_performer = false;
};

struct PropsScene {
  calib::Rig rig;                     // the default virtual rig
  reconstruct::RigidBodySet bodies;   // the props' layouts
  simulators::RigidPropsTruth truth;  // poses at the scene's samples
  std::vector<calib::BlobFrame> frames;
  std::vector<double> times_s;                       // each set's instant
  std::optional<reconstruct::MarkerSet> marker_set;  // with_performer
};

Result<PropsScene> MakePropsScene(const PropsSceneOptions& options = {});

// A scene's bodies tracked over the take and scored against its truth: the
// real-time filter's poses (as each set came) and the take's smoothed ones,
// overall and (smoothed) per body.
struct PropsTracking {
  reconstruct::RigidBodyTake take;
  reconstruct::RigidBodyAccuracy live, smoothed;
  std::vector<reconstruct::RigidBodyAccuracy> bodies;
};
Result<PropsTracking> TrackPropsScene(const PropsScene& scene,
                                      const reconstruct::RigidBodyTakeOptions& options = {});

reconstruct::RigidBodySet BodiesOfProps(const std::vector<simulators::RigidPropDefinition>& props);

}  // namespace mocap::testing
