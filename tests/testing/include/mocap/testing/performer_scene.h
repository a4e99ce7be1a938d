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
#include "mocap/simulators/scene.h"

namespace mocap::testing {

// A scene filmed by a rig as noisy 2-D detections (the simulator's exact
// 2-D truth with occlusion, plus Gaussian noise), grouped into frame sets
// by exposure slot as detections.csv does.
struct FilmOptions {
  double start_s = 0.0;
  double seconds = 2.0;
  double fps = 120.0;
  double noise_px = 0.1;  // per axis on every detection
  bool free_running = false;
  std::uint32_t seed = 1;
};
struct FilmedSet {
  calib::BlobFrame frame;                     // frame = index from 0
  std::int64_t slot = 0;                      // round(mid-exposure s * fps)
  double instant_s = 0.0;                     // mean mid-exposure of its views
  std::vector<std::vector<int>> blob_marker;  // per view and blob: the true marker
};
Result<std::vector<FilmedSet>> FilmTrack(const calib::Rig& rig, const simulators::SceneTrack& track,
                                         const FilmOptions& options);

struct PerformerSceneOptions {
  double start_s = 0.0;  // into the calisthenics routine (58 s long)
  double seconds = 2.0;  // filmed
  double fps = 120.0;
  double noise_px = 0.1;      // Gaussian per axis on every detection
  bool free_running = false;  // cameras on their own phase and clock
  std::uint32_t seed = 1;
};

struct PerformerScene {
  calib::Rig rig;  // the true rig (default virtual rig, six cameras)
  reconstruct::MarkerSet marker_set;
  Motion truth_motion;                   // world frame, the routine's rate, frame 0 at time 0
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
