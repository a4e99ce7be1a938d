#include "mocap/simulators/frame_source.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace mocap::simulators {
namespace {

// SplitMix64 finaliser: a frame's noise seed from (take seed, camera,
// sequence), so any frame renders the same whatever the read order.
std::uint64_t MixSeed(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace

SimulatedFrameSource::SimulatedFrameSource(calib::Rig rig, SceneTrack scene,
                                           SimulationOptions options, IrRenderer renderer,
                                           TimingPlan plan, double duration_s)
    : rig_(std::move(rig)),
      scene_(std::move(scene)),
      options_(std::move(options)),
      renderer_(std::move(renderer)),
      plan_(std::move(plan)),
      duration_s_(duration_s) {}

Result<std::unique_ptr<SimulatedFrameSource>> SimulatedFrameSource::Create(
    calib::Rig rig, SceneTrack scene, const SimulationOptions& options) {
  MOCAP_RETURN_IF_ERROR(calib::ValidateRig(rig));
  if (rig.cameras.empty()) return InvalidArgumentError("simulation: the rig has no cameras");
  MOCAP_RETURN_IF_ERROR(ValidateSceneTrack(scene));
  if (!(options.duration_s >= 0.0) || !std::isfinite(options.duration_s)) {
    return InvalidArgumentError("simulation: duration_s must be >= 0 s");
  }
  const double duration_s = options.duration_s > 0.0 ? options.duration_s : scene.duration_s();
  if (!(duration_s > 0.0)) {
    return InvalidArgumentError("simulation: the scene '" + scene.kind +
                                "' has no duration; give duration_s");
  }
  RenderOptions render = options.render;
  render.marker_diameters_m = scene.marker_diameter_m;  // each marker at its own size
  MOCAP_ASSIGN_OR_RETURN(IrRenderer renderer, IrRenderer::Create(rig, render));
  MOCAP_ASSIGN_OR_RETURN(TimingPlan plan,
                         PlanTiming(static_cast<int>(rig.cameras.size()), duration_s, options.timing));
  return std::unique_ptr<SimulatedFrameSource>(new SimulatedFrameSource(
      std::move(rig), std::move(scene), options, std::move(renderer), std::move(plan), duration_s));
}

bool SimulatedFrameSource::Next(SimulatedFrame& frame) {
  if (next_ >= frames_total()) return false;
  RenderPlanned(next_, frame);
  ++next_;
  return true;
}

void SimulatedFrameSource::RenderPlanned(std::int64_t index, SimulatedFrame& frame) const {
  const SimulatedFrameTiming& timing = plan_.frames[static_cast<std::size_t>(index)];
  frame.timing = timing;
  const double exposure_s = options_.timing.exposure_us * 1e-6;
  frame.mid_exposure_host_s = timing.exposure_start_host_s + 0.5 * exposure_s;
  // Scratch snapshots per thread: RenderPlanned is const and may run on
  // several threads at once (the take writer renders in parallel).
  thread_local SceneSnapshot mid;
  thread_local std::vector<SceneSnapshot> samples;
  scene_.SnapshotAt(frame.mid_exposure_host_s, mid);
  if (!options_.render_images) {
    frame.image.data.clear();
    frame.image.width_px = frame.image.height_px = 0;
    renderer_.ComputeTruth(timing.camera, mid, frame.truth);
    return;
  }
  const int count = std::max(1, options_.render.motion_blur_samples);
  samples.resize(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    scene_.SnapshotAt(timing.exposure_start_host_s + (k + 0.5) / count * exposure_s,
                      samples[static_cast<std::size_t>(k)]);
  }
  const std::uint64_t seed =
      MixSeed(MixSeed(MixSeed(options_.render.seed) ^ static_cast<std::uint64_t>(timing.camera)) ^
              static_cast<std::uint64_t>(timing.sequence));
  renderer_.Render(timing.camera, mid, samples, seed, frame.image, frame.truth);
}

}  // namespace mocap::simulators
