#include "mocap/reconstruct/skeleton_solver.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "mocap/core/euler.h"
#include "mocap/core/htr.h"
#include "mocap/core/kinematics.h"
#include "mocap/simulators/calisthenics.h"
#include "mocap/simulators/performer.h"
#include "mocap/testing/performer_scene.h"
#include "mocap/testing/random_motion.h"
#include "mocap/testing/validation.h"

namespace mocap::reconstruct {
namespace {

// A take with its truth: the names follow testing::PerformerScene.
struct Take {
  MarkerSet marker_set;
  Motion truth_motion;       // the whole routine, frame 0 at time 0
  MarkerTrajectories truth;  // true marker centres, from truth.first_time_s
};

// The arm swing (1-8 s): large shoulder and elbow movement, filmed by the
// simulated rig (its truth markers are at the frame sets' mid-exposure
// instants, a quarter of a millisecond after the frame times).
const Take& ArmSwing() {
  static const Take take = [] {
    testing::PerformerSceneOptions options;
    options.start_s = 1.2;
    options.seconds = 1.25;
    auto scene = testing::MakePerformerScene(options);
    if (!scene.ok()) {
      ADD_FAILURE() << scene.status();
      std::abort();
    }
    return Take{scene->marker_set, scene->truth_motion, scene->truth};
  }();
  return take;
}

// Jumping jacks (~45-55 s), straight from the routine: simulating the
// cameras for the 46 s before them would cost more than all the solves.
const Take& JumpingJacks() {
  static const Take take = [] {
    constexpr double kStartS = 46.0;
    constexpr double kSeconds = 1.0;
    auto routine = simulators::MakeCalisthenicsRoutine();
    auto performer = routine.ok() ? simulators::MakePerformer(routine->motion.skeleton(), Axis::kZ)
                                  : Result<simulators::Performer>(routine.status());
    if (!performer.ok()) {
      ADD_FAILURE() << performer.status();
      std::abort();
    }
    const Motion& motion = routine->motion;
    const double rate = motion.frame_rate_hz();
    const int first = static_cast<int>(std::lround(kStartS * rate));
    const int frames = static_cast<int>(std::lround(kSeconds * rate));
    Motion part(motion.skeleton(), frames, rate);
    part.set_up_axis(motion.up_axis());
    for (int f = 0; f < frames; ++f) {
      for (int s = 0; s < part.num_segments(); ++s) {
        part.set_parent_from_segment(
            FrameIndex(f), SegmentIndex(s),
            motion.parent_from_segment(FrameIndex(first + f), SegmentIndex(s)));
      }
    }
    auto track = simulators::MakePerformerTrack(*performer, part, RigidTransform::Identity());
    if (!track.ok()) {
      ADD_FAILURE() << track.status();
      std::abort();
    }
    Take made{testing::MarkerSetFromPerformer(*performer, Axis::kZ), motion,
              MakeEmptyTrajectories(track->marker_names, rate, frames)};
    made.truth.first_time_s = first / rate;
    made.truth.positions_m = track->marker_in_world_m;
    return made;
  }();
  return take;
}

std::set<std::string> SegmentsWithMarkers(const MarkerSet& set) {
  std::set<std::string> names;
  for (const MarkerModel& m : set.markers) names.insert(set.skeleton.segment(m.segment).name);
  return names;
}

struct Figures {
  std::vector<JointAngleError> errors;
  double pooled_with_markers_deg = 0.0;  // RMS over segments with markers on them
  const JointAngleError* Find(const std::string& name) const {
    for (const auto& e : errors) {
      if (e.segment == name) return &e;
    }
    return nullptr;
  }
};

Figures Compare(const Motion& solved, const Take& scene, const std::string& title = "") {
  Figures figures;
  auto errors = CompareJointAngles(solved, scene.truth.first_time_s, scene.truth_motion, 0.0);
  EXPECT_TRUE(errors.ok()) << errors.status();
  if (!errors.ok()) return figures;
  figures.errors = *errors;
  const std::set<std::string> marked = SegmentsWithMarkers(scene.marker_set);
  double sum_sq = 0.0;
  int samples = 0;
  for (const auto& e : figures.errors) {
    if (!marked.count(e.segment)) continue;
    sum_sq += e.rms_deg * e.rms_deg * e.frames;
    samples += e.frames;
  }
  figures.pooled_with_markers_deg = samples > 0 ? std::sqrt(sum_sq / samples) : 0.0;
  if (!title.empty()) {
    std::cout << title << ": joint angle error, RMS / max deg\n";
    for (const auto& e : figures.errors) {
      std::cout << "  " << std::left << std::setw(14) << e.segment << std::right << std::fixed
                << std::setprecision(3) << std::setw(8) << e.rms_deg << std::setw(8) << e.max_deg
                << (marked.count(e.segment) || e.segment == "all" ? "" : "  (no markers)") << "\n";
    }
    std::cout << "  pooled over segments with markers: " << figures.pooled_with_markers_deg
              << " deg\n";
  }
  return figures;
}

MarkerTrajectories WithNoise(const MarkerTrajectories& truth, double sigma_m, std::uint32_t seed) {
  MarkerTrajectories noisy = truth;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  for (auto& p : noisy.positions_m) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  return noisy;
}

TEST(SkeletonSolver, ExactMarkersGiveNearlyExactJointAngles) {
  const auto& scene = ArmSwing();
  SkeletonSolveSummary summary;
  const auto started = std::chrono::steady_clock::now();
  auto motion = SolveSkeleton(scene.marker_set, scene.truth, {}, &summary);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  ASSERT_TRUE(motion.ok()) << motion.status();
  std::cout << summary.BriefReport() << "\n"
            << "solve time " << 1e3 * seconds / scene.truth.num_frames << " ms per frame\n";

  EXPECT_EQ(motion->num_frames(), scene.truth.num_frames);
  EXPECT_DOUBLE_EQ(motion->frame_rate_hz(), scene.truth.frame_rate_hz);
  EXPECT_EQ(motion->up_axis(), scene.marker_set.up_axis);
  EXPECT_EQ(motion->skeleton().size(), scene.marker_set.skeleton.size());
  EXPECT_EQ(summary.frames, scene.truth.num_frames);
  EXPECT_EQ(summary.frames_solved, scene.truth.num_frames);
  EXPECT_EQ(summary.frames_missing, 0);
  EXPECT_EQ(summary.markers_rejected, 0);
  EXPECT_EQ(summary.termination, Termination::kConverged);
  EXPECT_TRUE(summary.frames_not_converged.empty());
  // The truth markers are sampled a quarter of a millisecond after the
  // frame times the truth motion has; the model fits them to far better
  // than a millimetre.
  EXPECT_LT(summary.marker_rms_m, 1e-4);
  EXPECT_LT(summary.marker_max_m, 1e-3);

  const Figures figures = Compare(*motion, scene, "exact markers, arm swing");
  EXPECT_LT(figures.pooled_with_markers_deg, 0.5);
  for (const auto& e : figures.errors) {
    EXPECT_EQ(e.frames, scene.truth.num_frames) << e.segment;
    EXPECT_LT(e.rms_deg, 0.5) << e.segment;
  }
  ASSERT_FALSE(figures.errors.empty());
  EXPECT_EQ(figures.errors.back().segment, "all");
  // Segments with nothing to fit keep their base pose and stay present.
  const SegmentIndex toe = *motion->skeleton().Find("LeftToe");
  for (int f = 0; f < motion->num_frames(); f += 17) {
    EXPECT_TRUE(motion->present(FrameIndex(f), toe));
    EXPECT_LT(RotationDistanceRad(motion->parent_from_segment(FrameIndex(f), toe),
                                  motion->skeleton().segment(toe).parent_from_segment_base),
              1e-12);
  }
  // Joints keep their base translation; only the root moves freely.
  const SegmentIndex elbow = *motion->skeleton().Find("LeftElbow");
  EXPECT_LT((motion->parent_from_segment(FrameIndex(100), elbow).translation_m() -
             motion->skeleton().segment(elbow).parent_from_segment_base.translation_m())
                .norm(),
            1e-12);
}

TEST(SkeletonSolver, NoisyMarkersGiveSmallJointAngleErrors) {
  const auto& scene = ArmSwing();
  const double sigma_m = 0.0005;
  const MarkerTrajectories noisy = WithNoise(scene.truth, sigma_m, 11);
  SkeletonSolveSummary summary;
  auto motion = SolveSkeleton(scene.marker_set, noisy, {}, &summary);
  ASSERT_TRUE(motion.ok()) << motion.status();
  std::cout << summary.BriefReport() << "\n";
  EXPECT_EQ(summary.frames_solved, scene.truth.num_frames);
  EXPECT_EQ(summary.markers_rejected, 0);
  // 3-D error of a 0.5 mm-per-axis marker is 0.87 mm RMS; the fit takes up
  // 60 of the 117 coordinates' freedom, leaving about 0.6 mm.
  EXPECT_GT(summary.marker_rms_m, 0.4e-3);
  EXPECT_LT(summary.marker_rms_m, 0.8e-3);
  EXPECT_LT(summary.marker_max_m, 6 * sigma_m);

  const Figures figures = Compare(*motion, scene, "0.5 mm noise, arm swing");
  EXPECT_LT(figures.pooled_with_markers_deg, 2.0);
  for (const auto& e : figures.errors) EXPECT_LT(e.rms_deg, 5.0) << e.segment;
}

// RMS over frames of the change from one frame to the next of a segment's
// error rotation (truth^-1 * solved), degrees: the jitter noise leaves.
double ErrorJitterDeg(const Motion& solved, const Take& scene, const std::string& name) {
  const SegmentIndex s = *solved.skeleton().Find(name);
  const Motion& truth = scene.truth_motion;
  const auto error = [&](int f) {
    const int g = static_cast<int>(std::lround(scene.truth.TimeS(f) * truth.frame_rate_hz()));
    return truth.parent_from_segment(FrameIndex(g), s).rotation().conjugate() *
           solved.parent_from_segment(FrameIndex(f), s).rotation();
  };
  double sum_sq = 0.0;
  for (int f = 0; f + 1 < solved.num_frames(); ++f) {
    const double angle = error(f).angularDistance(error(f + 1));
    sum_sq += angle * angle;
  }
  return RadToDeg(std::sqrt(sum_sq / (solved.num_frames() - 1)));
}

TEST(SkeletonSolver, SmoothnessSteadiesWeaklyDeterminedJoints) {
  // A collar carries one marker, a foot two: noise shakes them most. The
  // pull towards the previous frame steadies them, the more the stronger.
  const auto& scene = ArmSwing();
  const MarkerTrajectories noisy = WithNoise(scene.truth, 0.0005, 12);
  std::map<double, Motion> solved;
  for (double smoothness : {0.0, 0.002, 0.01}) {
    SkeletonSolveOptions options;
    options.smoothness_m_per_rad = smoothness;
    auto motion = SolveSkeleton(scene.marker_set, noisy, options);
    ASSERT_TRUE(motion.ok()) << motion.status();
    solved.emplace(smoothness, std::move(motion).value());
  }
  for (const char* name : {"LeftCollar", "RightCollar", "LeftAnkle", "RightAnkle"}) {
    const double none = ErrorJitterDeg(solved.at(0.0), scene, name);
    const double light = ErrorJitterDeg(solved.at(0.002), scene, name);
    const double strong = ErrorJitterDeg(solved.at(0.01), scene, name);
    EXPECT_LT(light, none) << name;
    EXPECT_LT(strong, 0.75 * none) << name;
  }
  EXPECT_LT(Compare(solved.at(0.01), scene).pooled_with_markers_deg,
            Compare(solved.at(0.0), scene).pooled_with_markers_deg);
}

TEST(SkeletonSolver, SolvesWithMissingSamples) {
  const auto& scene = ArmSwing();
  MarkerTrajectories sparse = scene.truth;
  std::mt19937 rng(3);
  std::bernoulli_distribution drop(0.1);
  for (auto& p : sparse.positions_m) {
    if (drop(rng)) p.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  SkeletonSolveSummary summary;
  auto motion = SolveSkeleton(scene.marker_set, sparse, {}, &summary);
  ASSERT_TRUE(motion.ok()) << motion.status();
  EXPECT_EQ(summary.frames_solved, scene.truth.num_frames);
  EXPECT_LT(summary.marker_rms_m, 1e-4);
  const Figures figures = Compare(*motion, scene, "exact markers, 10% of samples missing");
  EXPECT_LT(figures.pooled_with_markers_deg, 0.5);
}

TEST(SkeletonSolver, SwappedMarkersAreRejectedAsOutliers) {
  const auto& scene = ArmSwing();
  MarkerTrajectories swapped = scene.truth;
  const int left = swapped.FindMarker("LFIN");
  const int right = swapped.FindMarker("RFIN");
  ASSERT_GE(left, 0);
  ASSERT_GE(right, 0);
  constexpr int kBegin = 60;
  constexpr int kEnd = 120;
  for (int f = kBegin; f < kEnd; ++f) std::swap(swapped.At(f, left), swapped.At(f, right));

  SkeletonSolveSummary summary;
  auto motion = SolveSkeleton(scene.marker_set, swapped, {}, &summary);
  ASSERT_TRUE(motion.ok()) << motion.status();
  std::cout << summary.BriefReport() << "\n";
  EXPECT_EQ(summary.markers_rejected, 2 * (kEnd - kBegin));
  EXPECT_LT(summary.marker_max_m, 1e-3);  // the markers kept fit
  const Figures figures = Compare(*motion, scene);
  EXPECT_LT(figures.pooled_with_markers_deg, 0.5);
  for (const char* name : {"LeftWrist", "RightWrist", "LeftElbow", "RightElbow"}) {
    ASSERT_NE(figures.Find(name), nullptr);
    EXPECT_LT(figures.Find(name)->max_deg, 1.0) << name;
  }

  // Without rejection the swapped markers drag the hands round.
  SkeletonSolveOptions accept_all;
  accept_all.outlier_distance_m = 10.0;
  accept_all.max_iterations = 10;  // enough to show the drag
  auto dragged = SolveSkeleton(scene.marker_set, swapped, accept_all);
  ASSERT_TRUE(dragged.ok());
  const Figures bad = Compare(*dragged, scene);
  ASSERT_NE(bad.Find("LeftWrist"), nullptr);
  EXPECT_GT(bad.Find("LeftWrist")->max_deg, 20.0);
}

TEST(SkeletonSolver, FramesWithTooFewMarkersAreMissing) {
  const auto& scene = ArmSwing();
  MarkerTrajectories thin = scene.truth;
  constexpr int kBegin = 100;
  constexpr int kEnd = 120;
  // 15 of 39 markers: below the default half.
  for (int f = kBegin; f < kEnd; ++f) {
    for (int m = 15; m < thin.num_markers(); ++m) {
      thin.At(f, m).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  SkeletonSolveSummary summary;
  auto motion = SolveSkeleton(scene.marker_set, thin, {}, &summary);
  ASSERT_TRUE(motion.ok()) << motion.status();
  EXPECT_EQ(summary.frames_missing, kEnd - kBegin);
  EXPECT_EQ(summary.frames_solved, scene.truth.num_frames - (kEnd - kBegin));
  for (int f = 0; f < motion->num_frames(); ++f) {
    const bool expected = f < kBegin || f >= kEnd;
    for (int s = 0; s < motion->num_segments(); ++s) {
      ASSERT_EQ(motion->present(FrameIndex(f), SegmentIndex(s)), expected) << f << " " << s;
    }
  }
  // The frames after the gap start again from a global initialisation.
  const Figures figures = Compare(*motion, scene);
  EXPECT_LT(figures.pooled_with_markers_deg, 0.5);
  for (const auto& e : figures.errors)
    EXPECT_EQ(e.frames, scene.truth.num_frames - (kEnd - kBegin));

  // A lower threshold solves them (15 markers still hold the pelvis, trunk,
  // head and parts of the arms).
  SkeletonSolveOptions lenient;
  lenient.min_marker_fraction = 0.3;
  SkeletonSolveSummary lenient_summary;
  ASSERT_TRUE(SolveSkeleton(scene.marker_set, thin, lenient, &lenient_summary).ok());
  EXPECT_EQ(lenient_summary.frames_missing, 0);
}

TEST(SkeletonSolver, StartsInTheMiddleOfAMovement) {
  // Jumping jacks (~45-55 s): the first frame has the arms up and the legs
  // apart, far from the base pose.
  const auto& scene = JumpingJacks();
  SkeletonSolveSummary summary;
  auto motion = SolveSkeleton(scene.marker_set, scene.truth, {}, &summary);
  ASSERT_TRUE(motion.ok()) << motion.status();
  EXPECT_EQ(summary.frames_solved, scene.truth.num_frames);
  EXPECT_LT(summary.marker_max_m, 1e-3);
  const Figures figures = Compare(*motion, scene, "exact markers, jumping jacks");
  EXPECT_LT(figures.pooled_with_markers_deg, 0.5);
  // The very first frame, from the global initialisation alone.
  const Motion first = [&] {
    Motion m(motion->skeleton(), 1, motion->frame_rate_hz());
    for (int s = 0; s < m.num_segments(); ++s) {
      m.set_parent_from_segment(FrameIndex(0), SegmentIndex(s),
                                motion->parent_from_segment(FrameIndex(0), SegmentIndex(s)));
    }
    return m;
  }();
  const Figures at_start = Compare(first, scene);
  for (const auto& e : at_start.errors) EXPECT_LT(e.max_deg, 0.5) << e.segment;
}

TEST(SkeletonSolver, FilledSamplesWeighLess) {
  // A filled marker 10 mm off pulls the thigh less than a measured one, and
  // not at all with weight 0.
  const auto& scene = ArmSwing();
  MarkerTrajectories off = scene.truth;
  const int thigh = off.FindMarker("LTHI");
  ASSERT_GE(thigh, 0);
  off.source.assign(off.positions_m.size(), SampleSource::kMeasured);
  for (int f = 0; f < off.num_frames; ++f) off.At(f, thigh) += Eigen::Vector3d(0.0, 0.0, 0.010);
  const auto thigh_error = [&](const MarkerTrajectories& t, double filled_weight) {
    SkeletonSolveOptions options;
    options.filled_weight = filled_weight;
    auto motion = SolveSkeleton(scene.marker_set, t, options);
    EXPECT_TRUE(motion.ok());
    return Compare(*motion, scene).Find("LeftHip")->rms_deg;
  };
  const double measured = thigh_error(off, 0.3);
  for (int f = 0; f < off.num_frames; ++f) off.source[off.Offset(f, thigh)] = SampleSource::kFilled;
  const double filled = thigh_error(off, 0.3);
  const double ignored = thigh_error(off, 0.0);
  EXPECT_GT(measured, 0.5);
  EXPECT_LT(filled, 0.8 * measured);
  EXPECT_LT(ignored, 0.2);
}

TEST(SkeletonSolver, ParallelChunksAgreeWithOneThread) {
  const auto& scene = ArmSwing();
  SkeletonSolveOptions parallel;
  parallel.threads = 3;
  SkeletonSolveSummary one, three;
  auto a = SolveSkeleton(scene.marker_set, scene.truth, {}, &one);
  auto b = SolveSkeleton(scene.marker_set, scene.truth, parallel, &three);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(one.frames_solved, three.frames_solved);
  EXPECT_LT(testing::MaxWorldJointDistanceM(*a, *b), 1e-4);
}

TEST(SkeletonSolver, SolvedMotionWritesAndReadsBackAsHtr) {
  const auto& scene = ArmSwing();
  MarkerTrajectories take = WithNoise(scene.truth, 0.0005, 5);
  for (int f = 30; f < 40; ++f) {  // a missing stretch
    for (int m = 0; m < take.num_markers(); ++m) {
      take.At(f, m).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  auto motion = SolveSkeleton(scene.marker_set, take);
  ASSERT_TRUE(motion.ok()) << motion.status();
  const auto path = std::filesystem::temp_directory_path() /
                    ("mocap_skeleton_solver_test_" + std::to_string(::getpid()) + ".htr");
  ASSERT_TRUE(WriteHtr(*motion, path).ok());
  auto loaded = ReadHtr(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Motion& back = loaded->motion;
  EXPECT_EQ(back.num_frames(), motion->num_frames());
  EXPECT_EQ(back.up_axis(), motion->up_axis());
  // Same joint positions (HTR keeps 8 decimals of millimetres), same gaps.
  EXPECT_LT(testing::MaxWorldJointDistanceM(*motion, back), 1e-6);
  EXPECT_FALSE(back.present(FrameIndex(35), SegmentIndex(0)));
  EXPECT_TRUE(back.present(FrameIndex(45), SegmentIndex(0)));
}

TEST(SkeletonSolver, RejectsBadInput) {
  const auto& scene = ArmSwing();
  const auto code = [&](const SkeletonSolveOptions& options) {
    return SolveSkeleton(scene.marker_set, scene.truth, options).status().code();
  };
  using Spoil = testing::SpoiledField<SkeletonSolveOptions>;
  const std::vector<Spoil> spoiled = {
      {"max_iterations", [](SkeletonSolveOptions& o) { o.max_iterations = 0; }},
      {"outlier_distance_m", [](SkeletonSolveOptions& o) { o.outlier_distance_m = 0.0; }},
      {"outlier_distance_m", [](SkeletonSolveOptions& o) { o.outlier_distance_m = NAN; }},
      {"min_marker_fraction", [](SkeletonSolveOptions& o) { o.min_marker_fraction = 0.0; }},
      {"min_marker_fraction", [](SkeletonSolveOptions& o) { o.min_marker_fraction = 1.5; }},
      {"filled_weight", [](SkeletonSolveOptions& o) { o.filled_weight = -0.1; }},
      {"smoothness_m_per_rad", [](SkeletonSolveOptions& o) { o.smoothness_m_per_rad = -1.0; }},
      {"threads", [](SkeletonSolveOptions& o) { o.threads = 0; }},
  };
  testing::ExpectErrorsNameFields(SkeletonSolveOptions{}, ValidateSkeletonSolveOptions, spoiled);
  // The solver checks its options before it looks at the data.
  for (const Spoil& s : spoiled) {
    SkeletonSolveOptions options;
    s.spoil(options);
    EXPECT_EQ(code(options), ErrorCode::kInvalidArgument) << s.named;
  }

  MarkerTrajectories renamed = scene.truth;
  for (auto& name : renamed.marker_names) name.insert(0, "x");
  auto none = SolveSkeleton(scene.marker_set, renamed);
  EXPECT_EQ(none.status().code(), ErrorCode::kNotFound);
  EXPECT_NE(none.status().message().find("simulated performer"), std::string::npos)
      << none.status();

  MarkerTrajectories sideways = scene.truth;
  sideways.up_axis = Axis::kY;
  auto tilted = SolveSkeleton(scene.marker_set, sideways);
  EXPECT_EQ(tilted.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(tilted.status().message().find("Y up"), std::string::npos) << tilted.status();

  MarkerTrajectories short_rows = scene.truth;
  short_rows.positions_m.pop_back();
  EXPECT_FALSE(SolveSkeleton(scene.marker_set, short_rows).ok());

  MarkerSet broken = scene.marker_set;
  broken.markers[0].segment = SegmentIndex(broken.skeleton.size());
  EXPECT_EQ(SolveSkeleton(broken, scene.truth).status().code(), ErrorCode::kInvalidArgument);

  // No frames: an empty motion, nothing solved.
  MarkerTrajectories empty = MakeEmptyTrajectories(scene.truth.marker_names, 120.0, 0);
  SkeletonSolveSummary summary;
  auto nothing = SolveSkeleton(scene.marker_set, empty, {}, &summary);
  ASSERT_TRUE(nothing.ok()) << nothing.status();
  EXPECT_EQ(nothing->num_frames(), 0);
  EXPECT_EQ(summary.frames_solved, 0);
  EXPECT_FALSE(summary.BriefReport().empty());
}

// A solve cut off at one iteration says which frames did not converge.
TEST(SkeletonSolver, FramesAtTheIterationLimitAreReported) {
  const auto& scene = ArmSwing();
  SkeletonSolveOptions options;
  options.max_iterations = 1;
  SkeletonSolveSummary summary;
  auto motion = SolveSkeleton(scene.marker_set, scene.truth, options, &summary);
  ASSERT_TRUE(motion.ok()) << motion.status();
  EXPECT_EQ(summary.termination, Termination::kIterationLimit);
  ASSERT_FALSE(summary.frames_not_converged.empty());
  EXPECT_LE(static_cast<int>(summary.frames_not_converged.size()), summary.frames_solved);
  EXPECT_TRUE(
      std::is_sorted(summary.frames_not_converged.begin(), summary.frames_not_converged.end()));
  EXPECT_GE(summary.frames_not_converged.front(), 0);
  EXPECT_LT(summary.frames_not_converged.back(), scene.truth.num_frames);
  EXPECT_THAT(summary.BriefReport(), ::testing::HasSubstr("iteration limit"));
}

// CompareJointAngles on motions with known differences.
// The solver's documented cost of `motion`'s frame 0 against the measured
// markers with the smoothness term off: per marker the Cauchy loss
// s^2 log(1 + e^2 / s^2) of its squared error, s = outlier_distance_m / 2.
double MarkerCostM2(const MarkerSet& set, const Motion& motion, const MarkerTrajectories& measured,
                    double outlier_distance_m) {
  const double scale_sq_m2 = std::pow(0.5 * outlier_distance_m, 2);
  const std::vector<std::optional<RigidTransform>> world =
      ComputeWorldFromSegment(motion, FrameIndex(0));
  double cost_m2 = 0.0;
  for (int m = 0; m < measured.num_markers(); ++m) {
    const int k = set.FindMarker(measured.marker_names[static_cast<std::size_t>(m)]);
    if (k < 0 || !measured.Present(0, m)) continue;
    const MarkerModel& model = set.markers[static_cast<std::size_t>(k)];
    const std::optional<RigidTransform>& world_from_segment =
        world[static_cast<std::size_t>(model.segment.value())];
    if (!world_from_segment) continue;
    const Eigen::Vector3d error_m =
        *world_from_segment * model.offset_in_segment_m - measured.At(0, m);
    cost_m2 += scale_sq_m2 * std::log1p(error_m.squaredNorm() / scale_sq_m2);
  }
  return cost_m2;
}

// Central differences of that cost in the solver's parameters: each
// segment's rotation increment on the right of its parent_from_segment
// (m^2 per rad), and the root's translation (m^2 per m).
Eigen::VectorXd NumericalGradient(const MarkerSet& set, const Motion& motion,
                                  const MarkerTrajectories& measured, double outlier_distance_m) {
  constexpr double kStep = 1e-6;
  const int segments = motion.num_segments();
  Eigen::VectorXd gradient = Eigen::VectorXd::Zero(3 * segments + 3);
  Motion moved = motion;
  for (int s = 0; s < segments; ++s) {
    const SegmentIndex segment(s);
    const RigidTransform local = motion.parent_from_segment(FrameIndex(0), segment);
    for (int axis = 0; axis < 6; ++axis) {
      if (axis >= 3 && motion.skeleton().segment(segment).parent.valid()) break;  // not a root
      double cost_m2[2];
      for (int side = 0; side < 2; ++side) {
        const double h = side == 0 ? kStep : -kStep;
        const RigidTransform changed =
            axis < 3 ? RigidTransform(local.rotation() * Eigen::Quaterniond(Eigen::AngleAxisd(
                                                             h, Eigen::Vector3d::Unit(axis))),
                                      local.translation_m())
                     : RigidTransform(local.rotation(),
                                      local.translation_m() + h * Eigen::Vector3d::Unit(axis - 3));
        moved.set_parent_from_segment(FrameIndex(0), segment, changed);
        cost_m2[side] = MarkerCostM2(set, moved, measured, outlier_distance_m);
      }
      moved.set_parent_from_segment(FrameIndex(0), segment, local);
      gradient[axis < 3 ? 3 * s + axis : 3 * segments + axis - 3] =
          (cost_m2[0] - cost_m2[1]) / (2.0 * kStep);
    }
  }
  return gradient;
}

// The analytic Jacobian lives inside the solver; what the public API shows
// of it is where Levenberg-Marquardt stops. With a wrong derivative it stops
// where no step it computes lowers the cost, which is not a minimum: the
// numerical gradient of the documented cost is not zero there. Random frames
// (fixed seed) of a fast movement with 3 mm noise, so the minimum has real
// residuals.
TEST(SkeletonSolver, SolutionIsAStationaryPointOfTheCostByCentralDifferences) {
  const Take& take = JumpingJacks();
  SkeletonSolveOptions options;
  options.smoothness_m_per_rad = 0.0;  // the cost above has no smoothness term
  options.outlier_distance_m = 0.2;    // no marker rejected; the loss still Cauchy
  options.max_iterations = 200;
  std::mt19937 rng(29);
  std::uniform_int_distribution<int> pick(0, take.truth.num_frames - 1);
  std::normal_distribution<double> noise_m(0.0, 0.003);
  std::normal_distribution<double> turn_rad(0.0, 0.01);
  for (int trial = 0; trial < 4; ++trial) {
    const int frame = pick(rng);
    MarkerTrajectories measured =
        MakeEmptyTrajectories(take.truth.marker_names, take.truth.frame_rate_hz, 1);
    measured.up_axis = take.truth.up_axis;
    for (int m = 0; m < measured.num_markers(); ++m) {
      measured.At(0, m) =
          take.truth.At(frame, m) + Eigen::Vector3d(noise_m(rng), noise_m(rng), noise_m(rng));
    }
    auto solved = SolveSkeleton(take.marker_set, measured, options);
    ASSERT_TRUE(solved.ok()) << solved.status();
    const Eigen::VectorXd at_solution =
        NumericalGradient(take.marker_set, *solved, measured, options.outlier_distance_m);
    // The same pose, every joint turned by ~0.01 rad: far from stationary.
    Motion turned = *solved;
    for (int s = 0; s < turned.num_segments(); ++s) {
      const RigidTransform local = turned.parent_from_segment(FrameIndex(0), SegmentIndex(s));
      const Eigen::Vector3d turn(turn_rad(rng), turn_rad(rng), turn_rad(rng));
      turned.set_parent_from_segment(
          FrameIndex(0), SegmentIndex(s),
          RigidTransform(local.rotation() *
                             Eigen::Quaterniond(Eigen::AngleAxisd(turn.norm(), turn.normalized())),
                         local.translation_m()));
    }
    const Eigen::VectorXd away =
        NumericalGradient(take.marker_set, turned, measured, options.outlier_distance_m);
    ASSERT_GT(away.norm(), 1e-3) << "frame " << frame;
    EXPECT_LT(at_solution.norm(), 1e-3 * away.norm())
        << "frame " << frame << ": gradient at the solution " << at_solution.transpose();
  }
}

TEST(CompareJointAngles, ZeroAgainstItselfWithPooledEntryLast) {
  const Motion& truth = ArmSwing().truth_motion;
  auto errors = CompareJointAngles(truth, 0.0, truth, 0.0);
  ASSERT_TRUE(errors.ok()) << errors.status();
  ASSERT_GE(errors->size(), 2u);
  EXPECT_EQ(errors->back().segment, "all");
  EXPECT_EQ(errors->back().frames, truth.num_frames());
  std::set<std::string> names;
  for (const auto& e : *errors) {
    EXPECT_LT(e.rms_deg, 1e-6) << e.segment;
    names.insert(e.segment);
  }
  // End sites and segments neither motion moves (the routine never moves
  // the toes or collars) are left out; the moving joints are in.
  EXPECT_FALSE(names.count("Head_end"));
  EXPECT_FALSE(names.count("LeftToe"));
  EXPECT_FALSE(names.count("LeftCollar"));
  EXPECT_TRUE(names.count("Hips"));
  EXPECT_TRUE(names.count("LeftElbow"));
}

TEST(CompareJointAngles, MatchesFramesByTime) {
  const Motion& truth = ArmSwing().truth_motion;
  const double rate = truth.frame_rate_hz();
  // Frames 300..399 of the truth, as a motion starting at 300 / rate.
  constexpr int kFirst = 300;
  Motion part(truth.skeleton(), 100, rate);
  for (int f = 0; f < part.num_frames(); ++f) {
    for (int s = 0; s < part.num_segments(); ++s) {
      part.set_parent_from_segment(
          FrameIndex(f), SegmentIndex(s),
          truth.parent_from_segment(FrameIndex(f + kFirst), SegmentIndex(s)));
    }
  }
  auto aligned = CompareJointAngles(part, kFirst / rate, truth, 0.0);
  ASSERT_TRUE(aligned.ok()) << aligned.status();
  EXPECT_LT(aligned->back().rms_deg, 1e-6);
  EXPECT_EQ(aligned->back().frames, 100);
  // The truth's own clock shifted the same way: still aligned.
  auto shifted = CompareJointAngles(part, 10.0 + kFirst / rate, truth, 10.0);
  ASSERT_TRUE(shifted.ok());
  EXPECT_LT(shifted->back().rms_deg, 1e-6);
  // Off by a few frames: the moving joints disagree.
  auto late = CompareJointAngles(part, (kFirst + 5) / rate, truth, 0.0);
  ASSERT_TRUE(late.ok());
  EXPECT_GT(late->back().rms_deg, 0.5);
  // Only partly overlapping: only the overlap is compared.
  auto overlap = CompareJointAngles(part, (truth.num_frames() - 40) / rate, truth, 0.0);
  ASSERT_TRUE(overlap.ok());
  EXPECT_EQ(overlap->back().frames, 40);
  // Not at all.
  EXPECT_FALSE(CompareJointAngles(part, 1000.0, truth, 0.0).ok());
}

TEST(CompareJointAngles, MeasuresAKnownRotation) {
  const Motion& truth = ArmSwing().truth_motion;
  Motion turned = truth;
  const SegmentIndex knee = *truth.skeleton().Find("LeftKnee");
  const SegmentIndex hips = *truth.skeleton().Find("Hips");
  const Eigen::Quaterniond ten_deg(
      Eigen::AngleAxisd(DegToRad(10.0), Eigen::Vector3d(1, 2, 3).normalized()));
  for (int f = 0; f < truth.num_frames(); ++f) {
    for (SegmentIndex s : {knee, hips}) {
      const RigidTransform& local = truth.parent_from_segment(FrameIndex(f), s);
      turned.set_parent_from_segment(
          FrameIndex(f), s, RigidTransform(local.rotation() * ten_deg, local.translation_m()));
    }
  }
  turned.set_present(FrameIndex(7), knee, false);
  auto errors = CompareJointAngles(turned, 0.0, truth, 0.0);
  ASSERT_TRUE(errors.ok()) << errors.status();
  for (const auto& e : *errors) {
    if (e.segment == "LeftKnee" || e.segment == "Hips") {
      EXPECT_NEAR(e.rms_deg, 10.0, 1e-6) << e.segment;
      EXPECT_NEAR(e.max_deg, 10.0, 1e-6) << e.segment;
    } else if (e.segment != "all") {
      EXPECT_LT(e.rms_deg, 1e-6) << e.segment;
    }
    if (e.segment == "LeftKnee") {
      EXPECT_EQ(e.frames, truth.num_frames() - 1);
    }
  }
  EXPECT_NEAR(errors->back().max_deg, 10.0, 1e-6);
  EXPECT_GT(errors->back().rms_deg, 1.0);
  EXPECT_LT(errors->back().rms_deg, 10.0);

  // No common segment names.
  Skeleton other;
  Segment lone;
  lone.name = "Elsewhere";
  ASSERT_TRUE(other.AddSegment(lone).ok());
  const Motion stranger(other, 5, 120.0);
  EXPECT_EQ(CompareJointAngles(stranger, 0.0, truth, 0.0).status().code(), ErrorCode::kNotFound);
  EXPECT_FALSE(CompareJointAngles(truth, NAN, truth, 0.0).ok());
}

}  // namespace
}  // namespace mocap::reconstruct
