#include "mocap/testing/props_scene.h"

#include "mocap/simulators/virtual_rig.h"

namespace mocap::testing {

reconstruct::RigidBodySet BodiesOfProps(const std::vector<simulators::RigidPropDefinition>& props) {
  reconstruct::RigidBodySet set;
  for (const auto& prop : props) set.bodies.push_back({prop.name, prop.markers_in_body_m});
  return set;
}

Result<PropsScene> MakePropsScene(const PropsSceneOptions& options) {
  PropsScene scene;
  MOCAP_ASSIGN_OR_RETURN(scene.rig, simulators::MakeVirtualRig());
  simulators::RigidPropsOptions props;
  props.twins = options.twins;
  props.seed = options.flight_seed;
  props.speed_m_per_s = options.speed_m_per_s;
  props.duration_s = options.film.start_s + options.film.seconds + 0.1;
  MOCAP_ASSIGN_OR_RETURN(simulators::RigidPropsScene made, simulators::MakeRigidPropsScene(props));
  scene.bodies = BodiesOfProps(made.truth.props);
  scene.truth = std::move(made.truth);
  MOCAP_ASSIGN_OR_RETURN(std::vector<FilmedSet> sets,
                         FilmTrack(scene.rig, made.track, options.film));
  for (FilmedSet& set : sets) {
    scene.frames.push_back(std::move(set.frame));
    scene.times_s.push_back(set.instant_s);
  }
  return scene;
}

}  // namespace mocap::testing
