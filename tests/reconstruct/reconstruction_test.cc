// End to end: simulated performer detections -> labelled, gap-filled
// trajectories and a solved skeleton, against the simulator's truth.
#include "mocap/reconstruct/reconstruction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>

#include "mocap/testing/performer_scene.h"
#include "mocap/testing/validation.h"

namespace mocap::reconstruct {
namespace {

struct Figures {
  double rms_mm = 0.0;
  double max_mm = 0.0;
  double reconstructed_fraction = 0.0;  // of samples seen by >= 2 cameras
  double wrong_fraction = 0.0;          // labelled samples nearer another marker
  std::int64_t far = 0;                 // labelled samples > 20 mm from their marker
};

// Measured samples against the truth; a sample counts as reconstructed
// for its marker when it is within 20 mm of it.
Figures Measure(const testing::PerformerScene& scene, const MarkerTrajectories& result) {
  Figures figures;
  double sum = 0.0;
  std::int64_t n = 0, visible = 0, reconstructed = 0, wrong = 0, labelled = 0;
  for (int f = 0; f < result.num_frames; ++f) {
    for (int m = 0; m < result.num_markers(); ++m) {
      const bool seen =
          scene.cameras_seeing[static_cast<std::size_t>(f)][static_cast<std::size_t>(m)] >= 2;
      visible += seen;
      if (!result.Present(f, m)) continue;
      const SampleSource source = result.source[result.Offset(f, m)];
      if (source == SampleSource::kFilled) continue;
      ++labelled;
      const double d = (result.At(f, m) - scene.truth.At(f, m)).norm();
      int nearest = m;
      for (int t = 0; t < result.num_markers(); ++t) {
        if ((result.At(f, m) - scene.truth.At(f, t)).norm() < d) nearest = t;
      }
      if (nearest != m) ++wrong;
      if (d > 0.02) {
        ++figures.far;
        continue;
      }
      if (seen) ++reconstructed;
      if (source == SampleSource::kMeasured) {
        sum += d * d;
        ++n;
        figures.max_mm = std::max(figures.max_mm, 1e3 * d);
      }
    }
  }
  figures.rms_mm = n > 0 ? 1e3 * std::sqrt(sum / static_cast<double>(n)) : 0.0;
  figures.reconstructed_fraction = visible > 0 ? static_cast<double>(reconstructed) / visible : 0.0;
  figures.wrong_fraction = labelled > 0 ? static_cast<double>(wrong) / labelled : 0.0;
  return figures;
}

testing::PerformerScene MakeScene(double start_s, double seconds, bool free_running = false) {
  testing::PerformerSceneOptions options;
  options.start_s = start_s;
  options.seconds = seconds;
  options.free_running = free_running;
  auto scene = testing::MakePerformerScene(options);
  EXPECT_TRUE(scene.ok()) << scene.status();
  return std::move(scene).value();
}

TEST(ReconstructTake, MeetsTheAccuracyTargetsOnTheRoutine) {
  // Arm circles into side bends, then the jumping jacks (fastest motion).
  for (const double start_s : {12.0, 47.0}) {
    const testing::PerformerScene scene = MakeScene(start_s, 2.5);
    ReconstructionOptions options;
    options.solve_skeleton = false;
    auto result =
        ReconstructTake(scene.rig, scene.marker_set, scene.frames, scene.times_s, 120.0, options);
    ASSERT_TRUE(result.ok()) << result.status();
    const Figures figures = Measure(scene, result.value().trajectories);
    SCOPED_TRACE(::testing::Message()
                 << "start " << start_s << " s: RMS " << figures.rms_mm << " mm, max "
                 << figures.max_mm << " mm, reconstructed " << 100 * figures.reconstructed_fraction
                 << "%, wrong " << 100 * figures.wrong_fraction << "%\n"
                 << result.value().summary.Report());
    EXPECT_LT(figures.rms_mm, 0.5);
    EXPECT_LT(figures.max_mm, 5.0);
    EXPECT_GE(figures.reconstructed_fraction, 0.995);
    EXPECT_LE(figures.wrong_fraction, 0.001);
    EXPECT_EQ(figures.far, 0);
    std::cout << "start " << start_s << " s: RMS " << figures.rms_mm << " mm, reconstructed "
              << 100 * figures.reconstructed_fraction << "%, wrong labels "
              << 100 * figures.wrong_fraction << "%\n";
  }
}

TEST(ReconstructTake, LowPassHalvesTheTriangulationNoise) {
  const testing::PerformerScene scene = MakeScene(20.0, 2.0);
  ReconstructionOptions options;
  options.solve_skeleton = false;
  options.lowpass_cutoff_hz = 0.0;
  auto raw =
      ReconstructTake(scene.rig, scene.marker_set, scene.frames, scene.times_s, 120.0, options);
  options.lowpass_cutoff_hz = 10.0;
  auto smooth =
      ReconstructTake(scene.rig, scene.marker_set, scene.frames, scene.times_s, 120.0, options);
  ASSERT_TRUE(raw.ok() && smooth.ok());
  const double raw_mm = Measure(scene, raw.value().trajectories).rms_mm;
  const double smooth_mm = Measure(scene, smooth.value().trajectories).rms_mm;
  std::cout << "RMS raw " << raw_mm << " mm, 10 Hz low-pass " << smooth_mm << " mm\n";
  // Raw: the per-frame limit of 0.1 px on this rig (about 0.8 mm).
  EXPECT_LT(raw_mm, 1.0);
  EXPECT_LT(smooth_mm, 0.6 * raw_mm);
}

TEST(ReconstructTake, SolvesTheSkeleton) {
  const testing::PerformerScene scene = MakeScene(2.0, 1.5);
  auto result =
      ReconstructTake(scene.rig, scene.marker_set, scene.frames, scene.times_s, 120.0, {});
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_TRUE(result.value().motion.has_value());
  const Motion& motion = *result.value().motion;
  EXPECT_EQ(motion.num_frames(), result.value().trajectories.num_frames);
  auto angles = CompareJointAngles(motion, scene.times_s.front(), scene.truth_motion, 0.0);
  ASSERT_TRUE(angles.ok()) << angles.status();
  ASSERT_FALSE(angles.value().empty());
  EXPECT_EQ(angles.value().back().segment, "all");
  EXPECT_LT(angles.value().back().rms_deg, 5.0);
}

TEST(ReconstructTake, FreeRunningCamerasAreCompensated) {
  const testing::PerformerScene scene = MakeScene(47.0, 1.5, /*free_running=*/true);
  ReconstructionOptions options;
  options.solve_skeleton = false;
  auto result =
      ReconstructTake(scene.rig, scene.marker_set, scene.frames, scene.times_s, 120.0, options);
  ASSERT_TRUE(result.ok()) << result.status();
  const Figures figures = Measure(scene, result.value().trajectories);
  std::cout << "free-running: RMS " << figures.rms_mm << " mm, reconstructed "
            << 100 * figures.reconstructed_fraction << "%\n";
  EXPECT_LT(figures.rms_mm, 1.5);
  EXPECT_GE(figures.reconstructed_fraction, 0.98);
}

TEST(RealtimeReconstructor, GivesEachLabelOncePerFrame) {
  const testing::PerformerScene scene = MakeScene(30.0, 1.0);
  auto reconstructor = RealtimeReconstructor::Create(scene.rig, scene.marker_set, {});
  ASSERT_TRUE(reconstructor.ok()) << reconstructor.status();
  LabelledFrame out;
  int labelled_frames = 0;
  for (std::size_t f = 0; f < scene.frames.size(); ++f) {
    reconstructor.value().Process(scene.frames[f], scene.times_s[f], out);
    ASSERT_EQ(out.labels.size(), out.points.size());
    std::set<int> seen;
    int labelled = 0;
    for (int label : out.labels) {
      if (label < 0) continue;
      EXPECT_TRUE(seen.insert(label).second) << "label " << label << " twice in frame " << f;
      ++labelled;
    }
    labelled_frames += labelled > 30;
  }
  // The first labelling waits for most markers to be tracked over a few
  // frames; after it nearly every frame is labelled.
  EXPECT_GE(reconstructor.value().labeller().stats().initial_labelling_frame, 0);
  EXPECT_LT(reconstructor.value().labeller().stats().initial_labelling_frame, 40);
  EXPECT_GT(labelled_frames, static_cast<int>(scene.frames.size()) * 6 / 10);
}

TEST(ReconstructTake, RejectsBadInput) {
  const testing::PerformerScene scene = MakeScene(2.0, 0.2);
  std::vector<double> short_times(scene.times_s.begin(), scene.times_s.end() - 1);
  EXPECT_FALSE(ReconstructTake(scene.rig, scene.marker_set, scene.frames, short_times, 120.0).ok());
  EXPECT_FALSE(ReconstructTake(scene.rig, scene.marker_set, {}, {}, 120.0).ok());
  EXPECT_FALSE(ReconstructTake(scene.rig, scene.marker_set, scene.frames, scene.times_s, 0.0).ok());
  std::vector<calib::BlobFrame> frames = scene.frames;
  frames[1].views[0].camera = 17;  // the rig has 6
  auto bad_camera = ReconstructTake(scene.rig, scene.marker_set, frames, scene.times_s, 120.0);
  ASSERT_FALSE(bad_camera.ok());
  EXPECT_NE(bad_camera.status().message().find("camera index 17"), std::string::npos);
  frames = scene.frames;
  std::swap(frames[2], frames[3]);
  EXPECT_FALSE(ReconstructTake(scene.rig, scene.marker_set, frames, scene.times_s, 120.0).ok());
  calib::Rig empty;
  EXPECT_FALSE(ReconstructTake(empty, scene.marker_set, scene.frames, scene.times_s, 120.0).ok());
}

TEST(ReconstructTake, AMarkerSetThatDoesNotFitLabelsNothingWrongly) {
  const testing::PerformerScene scene = MakeScene(2.0, 1.0);
  // Another subject: every marker offset 40% larger.
  MarkerSet other = scene.marker_set;
  for (MarkerModel& m : other.markers) m.offset_in_segment_m *= 1.4;
  ReconstructionOptions options;
  options.solve_skeleton = false;
  options.fill_gaps = false;
  auto result = ReconstructTake(scene.rig, other, scene.frames, scene.times_s, 120.0, options);
  ASSERT_TRUE(result.ok()) << result.status();
  const Figures figures = Measure(scene, result.value().trajectories);
  EXPECT_LT(result.value().summary.labelled_points, result.value().summary.points / 2);
  EXPECT_LE(figures.wrong_fraction, 0.05);
}

TEST(ReconstructionTest, ValidateReconstructionOptionsNamesTheInvalidField) {
  using Spoil = testing::SpoiledField<ReconstructionOptions>;
  testing::ExpectErrorsNameFields(
      ReconstructionOptions{}, ValidateReconstructionOptions,
      {
          Spoil{"lowpass_cutoff_hz", [](ReconstructionOptions& o) { o.lowpass_cutoff_hz = -1.0; }},
          Spoil{"lowpass_cutoff_hz",
                [](ReconstructionOptions& o) {
                  o.lowpass_cutoff_hz = std::numeric_limits<double>::quiet_NaN();
                }},
          Spoil{"gate_fraction_of_spacing",
                [](ReconstructionOptions& o) { o.gate_fraction_of_spacing = 0.0; }},
          Spoil{"gate_fraction_of_spacing",
                [](ReconstructionOptions& o) { o.gate_fraction_of_spacing = 0.6; }},
      });
}

}  // namespace
}  // namespace mocap::reconstruct
