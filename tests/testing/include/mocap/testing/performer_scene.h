// A simulated performer take as reconstruction tests need it: the true rig,
// the performer's marker set, noisy 2-D detections per frame set (from the
// simulator's exact 2-D truth with occlusion), and the 3-D truth.
#pragma once

#include <cstdint>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/core/motion.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/marker_trajectories.h"
#include "mocap/simulators/performer.h"

namespace mocap::testing {

struct PerformerSceneOptions {
  double start_s = 0.0;   // into the calisthenics routine (58 s long)
  double seconds = 2.0;   // filmed
  double fps = 120.0;
  double noise_px = 0.1;  // Gaussian per axis on every detection
  bool free_running = false;  // cameras on their own phase and clock
  std::uint32_t seed = 1;
};

struct PerformerScene {
  calib::Rig rig;  // the true rig (default virtual rig, six cameras)
  reconstruct::MarkerSet marker_set;
  Motion truth_motion;  // world frame, the routine's rate, frame 0 at time 0
  std::vector<calib::BlobFrame> frames;  // frame sets in order, frame = index
  std::vector<double> times_s;           // each set's instant (routine time)
  // True marker centres at each set's instant, marker_set order.
  reconstruct::MarkerTrajectories truth;
  // Per frame set and marker: cameras that see the marker (0..6).
  std::vector<std::vector<int>> cameras_seeing;
  // Per frame set, view and blob: the true marker index.
  std::vector<std::vector<std::vector<int>>> blob_marker;
};

Result<PerformerScene> MakePerformerScene(const PerformerSceneOptions& options = {});

// The default scene of `seconds` from `start_s`, made once per process and
// shared (scenes are costly to simulate); aborts, naming why, if it cannot
// be made.
const PerformerScene& SharedPerformerScene(double start_s, double seconds);

// The performer's marker set (skeleton, markers with segment and offset).
reconstruct::MarkerSet MarkerSetFromPerformer(const simulators::Performer& performer, Axis up_axis);

}  // namespace mocap::testing
