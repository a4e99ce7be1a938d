// The simulator as an in-process camera rig: every frame a real driver would
// deliver, in arrival order, with its sequence number and sensor timestamp,
// the rendered IR image and the exact 2-D truth. Tests and the capture
// pipeline pull frames from it; `mocap simulate` writes them to a take.
#pragma once

#include <cstdint>
#include <memory>

#include "mocap/calib/rig.h"
#include "mocap/core/status.h"
#include "mocap/simulators/ir_renderer.h"
#include "mocap/simulators/scene.h"
#include "mocap/simulators/timing_model.h"

namespace mocap::simulators {

struct SimulationOptions {
  TimingOptions timing;  // rate, exposure, sync, clocks, drops, jitter
  RenderOptions render;  // image format, noise, blur, strobes, reflections
  bool render_images = true;  // false: timing and 2-D truth only (fast)
  // Seconds of host time to film, from 0; 0 = the scene's whole duration.
  double duration_s = 0.0;
};

struct SimulatedFrame {
  SimulatedFrameTiming timing;        // camera index, sequence, timestamps
  double mid_exposure_host_s = 0.0;   // the instant the truth refers to
  IrImage image;                      // empty when images are off
  CameraFrameTruth truth;
};

class SimulatedFrameSource {
 public:
  // Fails on an invalid rig, scene or options. Plans the timing of the whole
  // take up front (deterministic for options.timing.seed).
  static Result<std::unique_ptr<SimulatedFrameSource>> Create(calib::Rig rig, SceneTrack scene,
                                                              const SimulationOptions& options);

  const calib::Rig& rig() const { return rig_; }
  const SceneTrack& scene() const { return scene_; }
  const TimingPlan& plan() const { return plan_; }
  const SimulationOptions& options() const { return options_; }
  double duration_s() const { return duration_s_; }
  std::int64_t frames_total() const { return static_cast<std::int64_t>(plan_.frames.size()); }
  std::int64_t frames_delivered() const { return next_; }

  // The next frame in arrival order into `frame` (its buffers are reused);
  // false once every frame has been delivered.
  bool Next(SimulatedFrame& frame);
  // Frame `index` of plan().frames, independent of the read position; the
  // same index always gives the same image.
  void RenderPlanned(std::int64_t index, SimulatedFrame& frame) const;
  void Rewind() { next_ = 0; }

 private:
  SimulatedFrameSource(calib::Rig rig, SceneTrack scene, SimulationOptions options,
                       IrRenderer renderer, TimingPlan plan, double duration_s);

  calib::Rig rig_;
  SceneTrack scene_;
  SimulationOptions options_;
  IrRenderer renderer_;
  TimingPlan plan_;
  double duration_s_ = 0.0;
  std::int64_t next_ = 0;
};

}  // namespace mocap::simulators
