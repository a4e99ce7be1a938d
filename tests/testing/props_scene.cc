#include "mocap/testing/props_scene.h"

#include "mocap/simulators/calisthenics.h"
#include "mocap/simulators/performer.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::testing {

reconstruct::RigidBodySet BodiesOfProps(const std::vector<simulators::RigidPropDefinition>& props) {
  reconstruct::RigidBodySet set;
  for (const auto& prop : props) set.bodies.push_back({prop.name, prop.markers_in_body_m});
  return set;
}

namespace {

// Both scenes' markers and capsules, sample by sample (the same rate).
simulators::SceneTrack Merge(const simulators::SceneTrack& a, const simulators::SceneTrack& b) {
  simulators::SceneTrack out;
  out.kind = "props+performer";
  out.sample_rate_hz = a.sample_rate_hz;
  out.num_samples = std::min(a.num_samples, b.num_samples);
  out.num_capsules = a.num_capsules + b.num_capsules;
  out.marker_names = a.marker_names;
  out.marker_names.insert(out.marker_names.end(), b.marker_names.begin(), b.marker_names.end());
  out.marker_diameter_m = a.marker_diameter_m;
  out.marker_diameter_m.insert(out.marker_diameter_m.end(), b.marker_diameter_m.begin(),
                               b.marker_diameter_m.end());
  for (int s = 0; s < out.num_samples; ++s) {
    for (int m = 0; m < a.num_markers(); ++m) out.marker_in_world_m.push_back(a.MarkerAt(s, m));
    for (int m = 0; m < b.num_markers(); ++m) out.marker_in_world_m.push_back(b.MarkerAt(s, m));
    for (int c = 0; c < a.num_capsules; ++c) {
      out.capsules.push_back(a.capsules[static_cast<std::size_t>(s * a.num_capsules + c)]);
    }
    for (int c = 0; c < b.num_capsules; ++c) {
      out.capsules.push_back(b.capsules[static_cast<std::size_t>(s * b.num_capsules + c)]);
    }
  }
  return out;
}

}  // namespace

Result<PropsScene> MakePropsScene(const PropsSceneOptions& options) {
  PropsScene scene;
  MOCAP_ASSIGN_OR_RETURN(scene.rig, simulators::MakeVirtualRig());
  simulators::RigidPropsOptions props;
  props.twins = options.twins;
  props.seed = options.flight_seed;
  props.speed_m_per_s = options.speed_m_per_s;
  props.duration_s = options.film.start_s + options.film.seconds + 0.1;
  std::optional<simulators::SceneTrack> performer;
  if (options.with_performer) {
    MOCAP_ASSIGN_OR_RETURN(simulators::Routine routine, simulators::MakeCalisthenicsRoutine({}));
    const Motion& motion = routine.motion;
    MOCAP_ASSIGN_OR_RETURN(simulators::Performer dressed,
                           simulators::MakePerformer(motion.skeleton(), motion.up_axis()));
    scene.marker_set = MarkerSetFromPerformer(dressed, motion.up_axis());
    MOCAP_ASSIGN_OR_RETURN(
        performer, simulators::MakePerformerTrack(dressed, motion, RigidTransform::Identity()));
    props.sample_rate_hz = performer->sample_rate_hz;
  }
  MOCAP_ASSIGN_OR_RETURN(simulators::RigidPropsScene made, simulators::MakeRigidPropsScene(props));
  if (performer) made.track = Merge(made.track, *performer);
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

Result<PropsTracking> TrackPropsScene(const PropsScene& scene,
                                      const reconstruct::RigidBodyTakeOptions& options) {
  reconstruct::RigidBodyEvaluator live(scene.bodies), offline(scene.bodies);
  const std::size_t n = scene.bodies.bodies.size();
  std::vector<std::vector<std::optional<RigidTransform>>> truth(scene.frames.size());
  std::vector<std::vector<int>> seen(scene.frames.size());
  MOCAP_ASSIGN_OR_RETURN(
      reconstruct::RigidBodyTake take,
      reconstruct::TrackRigidBodiesInTake(
          scene.rig, scene.bodies, scene.frames, scene.times_s, 120.0, options,
          [&](int row, double, std::span<const reconstruct::TrackedPoint> points,
              std::span<const reconstruct::RigidBodyPose> poses) {
            const auto r = static_cast<std::size_t>(row);
            for (std::size_t b = 0; b < n; ++b) {
              truth[r].push_back(scene.truth.PoseAt(scene.times_s[r], static_cast<int>(b)));
            }
            seen[r] = live.MarkersSeen(points, truth[r]);
            live.Add(seen[r], poses, truth[r]);
          }));
  for (std::size_t r = 0; r < scene.frames.size(); ++r) {
    offline.Add(seen[r], std::span(take.poses).subspan(r * n, n), truth[r]);
  }
  PropsTracking out{std::move(take), live.Overall(), offline.Overall(), {}};
  for (std::size_t b = 0; b < n; ++b) out.bodies.push_back(offline.Body(static_cast<int>(b)));
  return out;
}

}  // namespace mocap::testing
