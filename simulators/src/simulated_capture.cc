#include "mocap/simulators/simulated_capture.h"

#include <algorithm>
#include <utility>

#include "mocap/simulators/calisthenics.h"
#include "mocap/simulators/frame_source.h"
#include "mocap/simulators/performer.h"
#include "mocap/simulators/props.h"
#include "mocap/simulators/rigid_props.h"
#include "mocap/simulators/simulated_camera.h"

namespace mocap::simulators {

Result<SceneTrack> MakeStandardScene(StandardScene scene, double duration_s, std::uint32_t seed) {
  if (scene == StandardScene::kWand) {
    WandOptions wand;
    wand.duration_s = duration_s;
    wand.seed = seed;
    return MakeWandTrack(wand);
  }
  if (scene == StandardScene::kLFrame) {
    LFrameOptions lframe;
    lframe.duration_s = duration_s;
    return MakeLFrameTrack(lframe);
  }
  if (scene == StandardScene::kProps || scene == StandardScene::kPropsTwins) {
    RigidPropsOptions props;
    props.twins = scene == StandardScene::kPropsTwins;
    props.duration_s = duration_s;
    props.seed = seed;
    MOCAP_ASSIGN_OR_RETURN(RigidPropsScene made, MakeRigidPropsScene(props));
    return std::move(made.track);
  }
  RoutineOptions routine_options;
  routine_options.seed = seed;
  MOCAP_ASSIGN_OR_RETURN(Routine routine, MakeCalisthenicsRoutine(routine_options));
  MOCAP_ASSIGN_OR_RETURN(Performer performer,
                         MakePerformer(routine.motion.skeleton(), routine.motion.up_axis()));
  return MakePerformerTrack(performer, routine.motion, RigidTransform());
}

Result<std::vector<std::unique_ptr<capture::FrameSource>>> MakeSimulatedCaptureCameras(
    const calib::Rig& rig, const SimulatedCaptureOptions& options) {
  MOCAP_ASSIGN_OR_RETURN(SceneTrack track,
                         MakeStandardScene(options.scene, options.duration_s, options.seed));
  SimulationOptions sim;
  sim.timing.frame_rate_hz = options.frame_rate_hz;
  sim.timing.sync = options.sync;
  sim.timing.drop_probability = options.drop_probability;
  sim.timing.seed = options.seed;
  sim.render.seed = options.seed;
  sim.duration_s = std::min(options.duration_s, track.duration_s());
  MOCAP_ASSIGN_OR_RETURN(std::unique_ptr<SimulatedFrameSource> take,
                         SimulatedFrameSource::Create(rig, std::move(track), sim));
  std::shared_ptr<const SimulatedFrameSource> shared_take(std::move(take));
  MOCAP_ASSIGN_OR_RETURN(
      auto cameras,
      MakeSimulatedCameras(shared_take,
                           options.real_time ? Pacing::kRealTime : Pacing::kAsFastAsPossible));
  std::vector<std::unique_ptr<capture::FrameSource>> out;
  for (auto& camera : cameras) out.push_back(std::move(camera));
  return out;
}

}  // namespace mocap::simulators
