// The cameras of a simulated capture session: the virtual rig filming one of
// the standard scenes (a wand wave, an L-frame on the floor, drones flying,
// the performer doing the calisthenics routine), as `mocap capture --source
// sim` and `mocap demo` capture them.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "mocap/calib/rig.h"
#include "mocap/capture/frame_source.h"
#include "mocap/core/status.h"
#include "mocap/simulators/scene.h"
#include "mocap/simulators/timing_model.h"

namespace mocap::simulators {

// kProps: three drones (MakeRigidPropsScene); kPropsTwins: and the twins.
enum class StandardScene { kWand, kLFrame, kProps, kPropsTwins, kPerformer };

// The scene's track: `duration_s` of wand wave, L-frame or props; the performer's
// routine is as long as it is. Deterministic for `seed`.
Result<SceneTrack> MakeStandardScene(StandardScene scene, double duration_s, std::uint32_t seed);

struct SimulatedCaptureOptions {
  StandardScene scene = StandardScene::kPerformer;
  double duration_s = 10.0;  // at most the scene's length
  double frame_rate_hz = 120.0;
  SyncMode sync = SyncMode::kHardwareTrigger;
  double drop_probability = 0.0;  // frames lost on the way, per frame
  std::uint32_t seed = 1;         // timing, noise and the scene
  bool real_time = false;         // frames paced by the wall clock, else as fast as possible
};

// One camera per camera of `rig`, in its order, sharing one timeline.
Result<std::vector<std::unique_ptr<capture::FrameSource>>> MakeSimulatedCaptureCameras(
    const calib::Rig& rig, const SimulatedCaptureOptions& options);

}  // namespace mocap::simulators
