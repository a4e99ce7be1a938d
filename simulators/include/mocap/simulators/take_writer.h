// Writes a simulated take folder: the rig, every frame's timing and 2-D
// truth, optionally the rendered frames as PNG and simulated 2-D detections,
// the 3-D marker truth, and whatever the scene knows (the performer's true
// motion as HTR, exercise labels, the L-frame's pose and geometry file, the
// wand's geometry file, the rigid props' poses). The layout is listed in
// docs/formats.md ("Simulated take folder"). take.json is written last, so a folder
// without it is an unfinished take.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/motion.h"
#include "mocap/core/rigid_transform.h"
#include "mocap/core/status.h"
#include "mocap/simulators/frame_source.h"
#include "mocap/simulators/rigid_props.h"

namespace mocap::simulators {

inline constexpr int kTakeFormatVersion = 1;

// What the scene knows beyond marker positions.
struct SceneTruth {
  std::string description;                           // e.g. "calisthenics routine", the motion file
  std::optional<Motion> motion;                      // performer's true motion, world frame (Z up)
  std::vector<analysis::LabelInterval> labels;       // frames of `motion`
  std::vector<analysis::LabelInterval> repetitions;  // frames of `motion`
  std::optional<RigidTransform> world_from_lframe;
  std::vector<Eigen::Vector3d> lframe_markers_in_lframe_m;
  // Marker centres sit this far above lframe_markers_in_lframe_m (the frame's
  // thickness plus a marker radius, as MakeLFrameTrack lifts them); lframe.yaml
  // holds the lifted centres.
  double lframe_marker_lift_m = 0.0;
  std::vector<double> wand_marker_positions_m;
  // The rigid props' true poses, written as props_truth.csv
  // (FormatRigidPropsTruth) at the take's frame instants k / frame rate.
  std::optional<RigidPropsTruth> rigid_props;
  // Further files written into the take as they are (name relative to the
  // folder, no sub-folders; e.g. the marker-set model "markerset.yaml", whose
  // format the simulator does not own), listed in take.json under "files"
  // by their stem.
  std::vector<std::pair<std::string, std::string>> extra_files;
  std::uint32_t seed = 0;    // the seed the take was made with
  std::string command_line;  // how it was made, for the record
};

struct TakeWriteOptions {
  bool write_frames = true;  // PNG per frame (8- or 16-bit grey)
  int png_compression = 1;   // 0-9, zlib level: 1 is fast and near the best for IR frames
  int threads = 0;           // rendering and encoding threads; 0 = all cores
  // Simulated marker detections, written as detections.csv in the capture
  // module's 2-D detection CSV (capture/recording.h): each visible marker's
  // exact centre plus Gaussian noise, blobs in raster order. Frame sets are
  // exposure slots: index round(mid-exposure host s * frame rate), so
  // hardware-triggered cameras' frames of one instant share a set; host
  // times are seconds from host time 0 of the simulation.
  struct DetectionNoise {
    bool write = false;
    double noise_px = 0.1;  // standard deviation per axis, pixels, in [0, 10]
    // Probability per observation, in [0, 1], that it is an outlier instead:
    // half of them moved 3-30 px in a random direction, half replaced by a
    // spurious blob anywhere in the image (the true one then missing).
    double outlier_fraction = 0.0;
    std::uint32_t seed = 1;  // same seed, same file
  };
  DetectionNoise detections{};
};

struct TakeSummary {
  std::int64_t frames = 0;        // delivered frames (all cameras)
  std::int64_t dropped = 0;       // frames the timing model dropped
  std::int64_t observations = 0;  // rows of 2-D truth
  std::int64_t images_written = 0;
  std::int64_t detections = 0;  // blobs in detections.csv
  std::int64_t outliers = 0;    // of them, moved or spurious
  std::uintmax_t image_bytes = 0;
  double seconds = 0.0;  // take duration (host time)
};

// Refuses a folder that exists and is not empty (nothing already recorded
// is overwritten). Renders the frames of `source` from the start.
Result<TakeSummary> WriteSimulatedTake(const std::filesystem::path& dir,
                                       const SimulatedFrameSource& source, const SceneTruth& truth,
                                       const TakeWriteOptions& options = {});

}  // namespace mocap::simulators
