// Segmentation (paper Fig. 2-4). Conventions under test (segmentation.cc):
// V[i] = (p[i] - p[i-1]) * rate, and a change between V[i] and V[i+1] puts
// a candidate at frame i (the frame both steps share, e.g. a peak frame); the
// first and last frames are always breakpoints.
#include "mocap/core/analysis/segmentation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "mocap/core/asf_amc.h"
#include "mocap/core/body_parts.h"
#include "mocap/core/kinematics.h"
#include "mocap/testing/shared_data.h"

namespace mocap::analysis {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();

PointSequence OneD(std::initializer_list<double> values) {
  PointSequence p(static_cast<Eigen::Index>(values.size()), 1);
  Eigen::Index i = 0;
  for (double v : values) p(i++, 0) = v;
  return p;
}

Segmentation Segment(const PointSequence& p, const SegmentationOptions& options,
                     double rate_hz = 1.0) {
  auto result = SegmentTrajectory(p, rate_hz, options);
  EXPECT_TRUE(result.ok()) << result.status();
  return result.ok() ? *result : Segmentation{};
}

SegmentationOptions Nearest() {
  SegmentationOptions o = LiteralSegmentationOptions();
  o.spatial_match = SegmentationOptions::SpatialMatch::kNearestBreakpoint;
  return o;
}

// Fig. 3 (a): rise to the middle, then part of the way back. The middle is
// the farthest point from the start (3 vs 2 for the end), so it stays.
TEST(SegmentationTest, Fig3aMiddleFarthestFromStartIsKept) {
  const PointSequence p = OneD({0, 1, 2, 3, 2.5, 2});
  for (const auto& options : {LiteralSegmentationOptions(), Nearest()}) {
    const Segmentation s = Segment(p, options);
    EXPECT_THAT(s.velocity_candidates, ElementsAre(0, 3, 5));
    EXPECT_THAT(s.breakpoints, ElementsAre(0, 3, 5));
  }
}

// Fig. 3 (c): down to the middle, then up past the start. The end is the
// farthest point from the start, but the middle is the farthest from the end
// (5 vs 3 for the start), so it stays.
TEST(SegmentationTest, Fig3cMiddleFarthestFromEndIsKept) {
  const PointSequence p = OneD({2, 1, 0, 1, 2, 3, 4, 5});
  for (const auto& options : {LiteralSegmentationOptions(), Nearest()}) {
    const Segmentation s = Segment(p, options);
    EXPECT_THAT(s.breakpoints, ElementsAre(0, 2, 7));
  }
}

// Fig. 3 (b): a rise with a pause. In 1-D a turn of direction is always the
// farthest point from the start or the end of its triple, so a middle that
// the spatial check removes comes from a zero-velocity transition (or, in
// 3-D, from another axis; Fig. 2). V = 1, 1, 0, 1, 1: +->0 at frame 2, 0->+ at
// frame 3. The variance check drops 3 (frames 2..3 are constant), then the
// end is the farthest from the start and the start the farthest from the
// end: the middle 2 goes.
TEST(SegmentationTest, Fig3bMiddleNotFarthestIsRemoved) {
  const PointSequence p = OneD({0, 1, 2, 2, 3, 4});
  for (const auto& options : {LiteralSegmentationOptions(), Nearest()}) {
    const Segmentation s = Segment(p, options);
    EXPECT_THAT(s.velocity_candidates, ElementsAre(0, 2, 3, 5));
    EXPECT_EQ(s.num_velocity_candidates, 4);
    EXPECT_EQ(s.num_after_variance_check, 3);
    EXPECT_THAT(s.breakpoints, ElementsAre(0, 5));
  }
}

// Each of Fig. 4's six transitions, alone on one axis, gives one candidate
// at the shared frame 1; no change of state gives none.
TEST(SegmentationTest, EachVelocityTransitionIsACandidate) {
  struct Case {
    const char* name;
    PointSequence p;
  };
  const Case transitions[] = {
      {"+ to -", OneD({0, 1, 0})}, {"- to +", OneD({1, 0, 1})}, {"0 to +", OneD({0, 0, 1})},
      {"0 to -", OneD({1, 1, 0})}, {"+ to 0", OneD({0, 1, 1})}, {"- to 0", OneD({1, 0, 0})},
  };
  for (const Case& c : transitions) {
    const Segmentation s = Segment(c.p, LiteralSegmentationOptions());
    EXPECT_THAT(s.velocity_candidates, ElementsAre(0, 1, 2)) << c.name;
    EXPECT_EQ(s.num_velocity_candidates, 3) << c.name;
  }
  const Case steady[] = {
      {"+ to +", OneD({0, 1, 2})}, {"- to -", OneD({2, 1, 0})}, {"0 to 0", OneD({1, 1, 1})}};
  for (const Case& c : steady) {
    const Segmentation s = Segment(c.p, LiteralSegmentationOptions());
    EXPECT_THAT(s.velocity_candidates, ElementsAre(0, 2)) << c.name;
    EXPECT_THAT(s.breakpoints, ElementsAre(0, 2)) << c.name;
  }
}

TEST(SegmentationTest, CandidatesOfAllAxesAreUnited) {
  // x peaks at frame 2, y bottoms out at frame 5, z is still.
  PointSequence p(8, 3);
  const double x[] = {0, 1, 2, 1, 0, -1, -2, -3};
  const double y[] = {5, 4, 3, 2, 1, 0, 1, 2};
  for (int f = 0; f < 8; ++f) p.row(f) << x[f], y[f], 7.0;
  const Segmentation s = Segment(p, LiteralSegmentationOptions());
  EXPECT_THAT(s.velocity_candidates, ElementsAre(0, 2, 5, 7));

  PointSequence only_x = p;
  only_x.col(1).setConstant(0);
  EXPECT_THAT(Segment(only_x, LiteralSegmentationOptions()).velocity_candidates,
              ElementsAre(0, 2, 7));
}

// Literal options on a small 3-D example, by hand:
//   frame  0       1       2       3       4       5       6       7       8
//   p      (0,0,0) (1,0,0) (2,1,0) (3,1,0) (2,1,1) (1,1,1) (1,1,1) (1,2,1) (1,3,1)
// V[1..8]: (1,0,0) (1,1,0) (1,0,0) (-1,0,1) (-1,0,0) (0,0,0) (0,1,0) (0,1,0)
// States per axis and the frame of each change:
//   x  + + + - - 0 0 0  ->  3 (+ to -), 5 (- to 0)
//   y  0 + 0 0 0 0 + +  ->  1 (0 to +), 2 (+ to 0), 6 (0 to +)
//   z  0 0 0 + 0 0 0 0  ->  3 (0 to +), 4 (+ to 0)
// Candidates with both ends: {0,1,2,3,4,5,6,8}.
// Variance check (threshold 0): frames 5..6 are both (1,1,1), so 6 goes;
// 5..8 is not constant. Left: {0,1,2,3,4,5,8}.
// Spatial check, squared distances:
//   (0,1,2): farthest from 0 is 2 (5), from 2 is 0 (5)       -> remove 1
//   (0,2,3): farthest from 0 is 3 (10), from 3 is 0 (10)     -> remove 2
//   (0,3,4): farthest from 0 is 3 (10 > 6)                   -> keep 3
//   (3,4,5): farthest from 3 is 5 (5), from 5 is 3 (5)       -> remove 4
//   (3,5,8): farthest from 3 is 8 (9), from 8 is 3 (9)       -> remove 5
// Result {0,3,8}: out along x to frame 3, then back and up.
TEST(SegmentationTest, HandComputed3dExample) {
  PointSequence p(9, 3);
  p << 0, 0, 0, 1, 0, 0, 2, 1, 0, 3, 1, 0, 2, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2, 1, 1, 3, 1;
  for (const auto& options : {LiteralSegmentationOptions(), Nearest()}) {
    const Segmentation s = Segment(p, options, 120.0);
    EXPECT_THAT(s.velocity_candidates, ElementsAre(0, 1, 2, 3, 4, 5, 6, 8));
    EXPECT_EQ(s.num_after_variance_check, 7);
    EXPECT_THAT(s.breakpoints, ElementsAre(0, 3, 8));
    EXPECT_THAT(s.Segments(), ElementsAre(FrameRange{0, 4}, FrameRange{3, 9}));
  }
  SegmentationOptions no_spatial = LiteralSegmentationOptions();
  no_spatial.spatial_check = false;
  EXPECT_THAT(Segment(p, no_spatial).breakpoints, ElementsAre(0, 1, 2, 3, 4, 5, 8));
}

TEST(SegmentationTest, FlatTailMergesIntoTheLastMovingSegment) {
  // Up, down, then still: the last candidate (5, - to 0) would start a flat
  // final stretch; it goes instead of the last frame.
  const PointSequence p = OneD({0, 1, 2, 1, 0, -1, -1, -1});
  const Segmentation s = Segment(p, LiteralSegmentationOptions());
  EXPECT_THAT(s.velocity_candidates, ElementsAre(0, 2, 5, 7));
  EXPECT_THAT(s.breakpoints, ElementsAre(0, 2, 7));
  // Flat from the start: the first stretch joins the segment after it.
  const PointSequence q = OneD({3, 3, 3, 4, 5, 4});
  EXPECT_THAT(Segment(q, LiteralSegmentationOptions()).breakpoints, ElementsAre(0, 4, 5));
  // Flat throughout: one segment.
  EXPECT_THAT(Segment(OneD({1, 1, 1, 1}), LiteralSegmentationOptions()).breakpoints,
              ElementsAre(0, 3));
}

// 120 Hz, 1-D position `f(t)` plus uniform noise of amplitude `noise_m`.
template <typename F>
PointSequence Sampled(int frames, double rate_hz, F f, double noise_m = 0.0, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-noise_m, noise_m);
  PointSequence p(frames, 1);
  for (int i = 0; i < frames; ++i) p(i, 0) = f(i / rate_hz) + (noise_m > 0 ? u(rng) : 0.0);
  return p;
}

TEST(SegmentationTest, ToleranceSilencesNoiseOnAFlatStretch) {
  // Noise of +-0.1 mm at 120 Hz: |V| <= 2e-4 * 120 = 0.024 m/s.
  auto still = [](double) { return 0.4; };
  const PointSequence p = Sampled(240, 120.0, still, 1e-4);
  SegmentationOptions tolerant = LiteralSegmentationOptions();
  tolerant.zero_velocity_tolerance_m_per_s = 0.03;
  const Segmentation s = Segment(p, tolerant, 120.0);
  EXPECT_EQ(s.num_velocity_candidates, 2);
  EXPECT_THAT(s.breakpoints, ElementsAre(0, 239));
  // Literally, nearly every frame turns.
  EXPECT_GT(Segment(p, LiteralSegmentationOptions(), 120.0).num_velocity_candidates, 100);
}

TEST(SegmentationTest, ToleranceMarksStartAndStopOfMotion) {
  // Still (with noise below the tolerance), a 1 s ramp of 0.5 m, still.
  auto ramp = [](double t) { return 0.5 * std::clamp(t - 1.0, 0.0, 1.0); };
  const PointSequence p = Sampled(360, 120.0, ramp, 1e-4);
  SegmentationOptions tolerant = LiteralSegmentationOptions();
  tolerant.zero_velocity_tolerance_m_per_s = 0.03;
  tolerant.spatial_check = false;
  const Segmentation s = Segment(p, tolerant, 120.0);
  // 0 to + at frame 120 (last still frame), + to 0 at frame 240.
  EXPECT_THAT(s.velocity_candidates, ElementsAre(0, 120, 240, 359));
}

TEST(SegmentationTest, SmoothingReducesCandidatesOnANoisySine) {
  const PointSequence p = Sampled(
      600, 120.0, [](double t) { return 0.3 * std::sin(2 * kPi * t); }, 2e-3);
  SegmentationOptions raw = LiteralSegmentationOptions();
  SegmentationOptions smooth = raw;
  smooth.smoothing_window_frames = 15;
  const int n_raw = Segment(p, raw, 120.0).num_velocity_candidates;
  const int n_smooth = Segment(p, smooth, 120.0).num_velocity_candidates;
  // Measured 30 and 12: noise near each turn adds candidates; smoothed, the
  // 10 turning points of 5 periods (plus the two ends) are what remains.
  EXPECT_GE(n_raw, 20);
  EXPECT_GE(n_smooth, 10 + 2);
  EXPECT_LE(n_smooth, 10 + 2 + 2);
}

TEST(SegmentationTest, VarianceThresholdDropsWigglesKeepsSwings) {
  // 2 s of 0.3 m swings at 1 Hz, 2 s of 5 mm wiggles at 3 Hz, 2 s of swings.
  auto f = [](double t) {
    if (t >= 2 && t < 4) return 0.005 * std::sin(2 * kPi * 3 * (t - 2));
    return 0.3 * std::sin(2 * kPi * t);
  };
  const PointSequence p = Sampled(720, 120.0, f);
  SegmentationOptions options = LiteralSegmentationOptions();
  options.spatial_check = false;
  auto inside_wiggles = [](const std::vector<int>& bp) {
    int n = 0;
    // After the first wiggle turn (t = 2 + 1/12 s, frame 250).
    for (int b : bp) n += (b > 252 && b < 480) ? 1 : 0;
    return n;
  };
  const Segmentation literal = Segment(p, options, 120.0);
  EXPECT_GE(inside_wiggles(literal.breakpoints), 10);

  options.variance_threshold_m2 = 1e-3;
  const Segmentation filtered = Segment(p, options, 120.0);
  EXPECT_EQ(inside_wiggles(filtered.breakpoints), 0);
  // Every swing's turning point (t = 0.25, 0.75, ... s) keeps its breakpoint.
  for (double t : {0.25, 0.75, 1.25, 1.75, 4.25, 4.75, 5.25, 5.75}) {
    const int frame = static_cast<int>(std::lround(t * 120));
    int nearest = 1 << 20;
    for (int b : filtered.breakpoints) nearest = std::min(nearest, std::abs(b - frame));
    EXPECT_LE(nearest, 1) << "swing turn at frame " << frame;
  }
}

// A 3-D wrist-like movement: an arc up and down (x, y) with a sideways drift
// (z) and measurement noise.
PointSequence Arcs(int frames, double rate_hz, double noise_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-noise_m, noise_m);
  PointSequence p(frames, 3);
  for (int i = 0; i < frames; ++i) {
    const double t = i / rate_hz;
    const double phase = kPi * (0.5 - 0.5 * std::cos(2 * kPi * 0.8 * t));  // 0..pi..0
    p.row(i) << 0.6 * std::sin(phase) + u(rng), -0.6 * std::cos(phase) + u(rng),
        0.1 * std::sin(2 * kPi * 0.3 * t) + u(rng);
  }
  return p;
}

TEST(SegmentationTest, ConstantOffsetDoesNotChangeBreakpoints) {
  const PointSequence p = Arcs(600, 120.0, 1e-3, 7);
  PointSequence shifted = p;
  shifted.rowwise() += Eigen::RowVector3d(1.25, -3.5, 0.75);
  for (const auto& options : {LiteralSegmentationOptions(), DefaultSegmentationOptions()}) {
    const Segmentation a = Segment(p, options, 120.0);
    const Segmentation b = Segment(shifted, options, 120.0);
    EXPECT_EQ(a.velocity_candidates, b.velocity_candidates);
    EXPECT_EQ(a.num_after_variance_check, b.num_after_variance_check);
    EXPECT_EQ(a.breakpoints, b.breakpoints);
  }
}

TEST(SegmentationTest, DefaultsCutEachArcAtItsTopAndBottom) {
  // 0.8 Hz arcs: top at t = 0.625 s + k * 1.25 s, bottom in between.
  const PointSequence p = Arcs(600, 120.0, 1e-3, 3);
  const Segmentation s = Segment(p, DefaultSegmentationOptions(), 120.0);
  // 5 s = 4 arcs: 8 segments (up, down); x turning at the side is not
  // farthest from anything and goes. Measured: 0 76 142 219 294 369 444 519
  // 599. Tops and bottoms are slow (|V| below the tolerance for a few frames),
  // so the breakpoint sits where the hand comes to rest, up to ~8 frames
  // before the turn.
  EXPECT_EQ(s.Segments().size(), 8u);
  for (int k = 1; k <= 7; ++k) {
    const int turn = 75 * k;  // t = 0.625 s * k
    int nearest = 1 << 20;
    for (int b : s.breakpoints) nearest = std::min(nearest, std::abs(b - turn));
    EXPECT_LE(nearest, 10) << "turn at frame " << turn;
  }
}

TEST(SegmentationTest, ResamplingRoughlyKeepsTheSegmentCount) {
  SegmentationOptions at_120 = DefaultSegmentationOptions();
  SegmentationOptions at_240 = at_120;
  at_240.smoothing_window_frames = 2 * at_120.smoothing_window_frames + 1;
  const auto n_120 = Segment(Arcs(600, 120.0, 1e-3, 5), at_120, 120.0).Segments().size();
  const auto n_240 = Segment(Arcs(1200, 240.0, 1e-3, 5), at_240, 240.0).Segments().size();
  EXPECT_NEAR(static_cast<double>(n_240), static_cast<double>(n_120), 2.0);
}

TEST(SegmentationTest, SegmentsCoverTheTrajectory) {
  Segmentation s;
  s.breakpoints = {0, 4, 9, 20};
  EXPECT_THAT(s.Segments(), ElementsAre(FrameRange{0, 5}, FrameRange{4, 10}, FrameRange{9, 21}));
  EXPECT_TRUE(Segmentation{}.Segments().empty());
}

TEST(SegmentationTest, InvalidInputIsRejected) {
  const PointSequence ok = OneD({0, 1, 0});
  auto error = [](const PointSequence& p, double rate, const SegmentationOptions& o) {
    auto r = SegmentTrajectory(p, rate, o);
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), ErrorCode::kInvalidArgument);
    return r.status().message();
  };
  const SegmentationOptions literal = LiteralSegmentationOptions();
  EXPECT_THAT(error(OneD({1}), 120, literal), HasSubstr("at least 2 frames, got 1"));
  EXPECT_THAT(error(PointSequence(0, 3), 120, literal), HasSubstr("at least 2 frames"));
  EXPECT_THAT(error(PointSequence(4, 0), 120, literal), HasSubstr("no axes"));
  EXPECT_THAT(error(ok, 0, literal), HasSubstr("frame rate"));
  EXPECT_THAT(error(ok, -120, literal), HasSubstr("frame rate"));
  EXPECT_THAT(error(ok, std::nan(""), literal), HasSubstr("frame rate"));

  PointSequence missing(4, 3);
  missing.setZero();
  missing(2, 1) = std::nan("");
  EXPECT_THAT(error(missing, 120, literal), HasSubstr("frame 2, axis 1"));
  missing(2, 1) = kInf;
  EXPECT_THAT(error(missing, 120, literal), HasSubstr("frame 2, axis 1"));

  SegmentationOptions o = literal;
  o.smoothing_window_frames = 4;
  EXPECT_THAT(error(ok, 120, o), HasSubstr("smoothing_window_frames must be odd"));
  o.smoothing_window_frames = 0;
  EXPECT_THAT(error(ok, 120, o), HasSubstr("got 0"));
  o.smoothing_window_frames = -3;
  EXPECT_THAT(error(ok, 120, o), HasSubstr("smoothing_window_frames"));
  o = literal;
  o.zero_velocity_tolerance_m_per_s = -0.1;
  EXPECT_THAT(error(ok, 120, o), HasSubstr("zero_velocity_tolerance_m_per_s"));
  o.zero_velocity_tolerance_m_per_s = std::nan("");
  EXPECT_THAT(error(ok, 120, o), HasSubstr("zero_velocity_tolerance_m_per_s"));
  o = literal;
  o.variance_threshold_m2 = -1e-6;
  EXPECT_THAT(error(ok, 120, o), HasSubstr("variance_threshold_m2"));
  o.variance_threshold_m2 = kInf;
  EXPECT_THAT(error(ok, 120, o), HasSubstr("variance_threshold_m2"));

  // The smallest valid input: two frames, one segment.
  EXPECT_THAT(Segment(OneD({0, 1}), literal).breakpoints, ElementsAre(0, 1));
  // A window longer than the trajectory shrinks at the edges: 0, 1/3, 2/3, 1
  // rises throughout.
  o = literal;
  o.smoothing_window_frames = 99;
  EXPECT_THAT(Segment(OneD({0, 1, 0, 1}), o).breakpoints, ElementsAre(0, 3));
}

// Real data: CMU subject 13, trial 29 (4592 frames, 120 Hz, starting with
// ~3.5 jumping jacks in frames 0-467). Measured with the defaults (see
// DefaultSegmentationOptions): 41 left-wrist segments, 8 of them starting in
// the jumping jacks (breakpoints 0 63 129 194 270 331 402 461: top and bottom
// of each arm swing).
TEST(SegmentationTest, RealLeftWristOfCmu13_29) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(amc, "cmu_calisthenics/13_29.amc");
  auto loaded = ReadAsfAmc(asf, amc);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  auto trajectories = ComputeJointTrajectories(loaded->motion, TrajectoryFrame::kRoot);
  ASSERT_TRUE(trajectories.ok()) << trajectories.status();
  const auto parts = DetectBodyPartMap(loaded->motion.skeleton());
  ASSERT_TRUE(parts.has_value());
  const int joint = parts->Segment(BodyPart::kLeftWrist).value();
  const int n = trajectories->num_frames();
  ASSERT_EQ(n, 4592);
  const PointSequence wrist = trajectories->positions_m.middleCols(3 * joint, 3);

  const Segmentation s = Segment(wrist, DefaultSegmentationOptions(), trajectories->frame_rate_hz);
  const double seconds = n / trajectories->frame_rate_hz;
  const auto segments = s.Segments();
  // 41 measured = 1.07 per second; bounds 0.5-2.5 per second.
  EXPECT_GE(segments.size(), static_cast<std::size_t>(0.5 * seconds));
  EXPECT_LE(segments.size(), static_cast<std::size_t>(2.5 * seconds));
  ASSERT_GE(s.breakpoints.size(), 2u);
  EXPECT_EQ(s.breakpoints.front(), 0);
  EXPECT_EQ(s.breakpoints.back(), n - 1);
  for (std::size_t k = 1; k < s.breakpoints.size(); ++k) {
    EXPECT_LT(s.breakpoints[k - 1], s.breakpoints[k]);
  }
  for (const FrameRange& r : segments) EXPECT_GE(r.size(), 2);
  EXPECT_LE(s.breakpoints.size(), static_cast<std::size_t>(s.num_after_variance_check));
  EXPECT_LE(s.num_after_variance_check, s.num_velocity_candidates);

  // Jumping jacks (~130 frames a repetition): 2-4 segments per repetition.
  int in_jumping_jacks = 0;
  for (const FrameRange& r : segments) in_jumping_jacks += r.begin < 468 ? 1 : 0;
  EXPECT_GE(in_jumping_jacks, 6);
  EXPECT_LE(in_jumping_jacks, 14);
}

TEST(SegmentationTest, SpatialMatchNamesRoundTrip) {
  for (auto match : {SegmentationOptions::SpatialMatch::kExact,
                     SegmentationOptions::SpatialMatch::kNearestBreakpoint}) {
    EXPECT_EQ(ParseSpatialMatch(SpatialMatchName(match)), match);
  }
  EXPECT_EQ(SpatialMatchName(SegmentationOptions::SpatialMatch::kNearestBreakpoint), "nearest");
  EXPECT_EQ(ParseSpatialMatch(""), std::nullopt);
  EXPECT_EQ(ParseSpatialMatch("Exact"), std::nullopt);
}

TEST(SegmentationTest, JointPositionsTakeTheJointsColumnsAndNameTheFirstGap) {
  JointTrajectories t;
  t.frame_rate_hz = 4.0;
  t.joint_names = {"root", "knee"};
  t.positions_m.resize(3, 6);
  t.positions_m << 0, 0, 0, 1, 2, 3,  //
      0, 0, 0, 4, 5, 6,               //
      0, 0, 0, 7, 8, 9;
  auto knee = JointPositions(t, 1, "knee");
  ASSERT_TRUE(knee.ok()) << knee.status();
  ASSERT_EQ(knee->rows(), 3);
  ASSERT_EQ(knee->cols(), 3);
  EXPECT_EQ((*knee)(2, 0), 7);
  EXPECT_EQ((*knee)(1, 2), 6);
  t.positions_m(2, 4) = std::numeric_limits<double>::quiet_NaN();
  t.positions_m(1, 0) = std::numeric_limits<double>::quiet_NaN();  // another joint: no matter
  const auto gap = JointPositions(t, 1, "knee");
  ASSERT_FALSE(gap.ok());
  EXPECT_THAT(gap.status().message(),
              HasSubstr("segment 'knee' has no position at frame 2 (t = 0.500 s;"));
}

}  // namespace
}  // namespace mocap::analysis
