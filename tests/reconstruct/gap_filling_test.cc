#include "mocap/reconstruct/gap_filling.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <random>

#include "mocap/testing/performer_scene.h"
#include "mocap/testing/validation.h"

namespace mocap::reconstruct {
namespace {

constexpr double kPi = 3.14159265358979323846;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

using mocap::testing::PerformerScene;

const PerformerScene& Scene(double start_s) {
  return mocap::testing::SharedPerformerScene(start_s, 2.0);
}

// The scene's true trajectories with noise on every sample, as measured.
MarkerTrajectories Measured(const PerformerScene& scene, double noise_m, std::uint32_t seed) {
  MarkerTrajectories t = scene.truth;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_m);
  for (Eigen::Vector3d& p : t.positions_m) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  t.residual_m.assign(t.positions_m.size(), 0.0005f);
  t.camera_mask.assign(t.positions_m.size(), 0x3f);
  t.source.assign(t.positions_m.size(), SampleSource::kMeasured);
  return t;
}

void Punch(MarkerTrajectories& t, int marker, int first, int length) {
  for (int f = first; f < first + length; ++f) {
    t.At(f, marker) = Eigen::Vector3d::Constant(kNaN);
    t.source[t.Offset(f, marker)] = SampleSource::kMissing;
  }
}

struct FillError {
  double max_m = 0.0;
  double rms_m = 0.0;
  int samples = 0;
};

FillError ErrorOfFills(const MarkerTrajectories& filled, const MarkerTrajectories& truth,
                       const std::vector<int>& markers) {
  FillError e;
  double sum = 0.0;
  for (int f = 0; f < filled.num_frames; ++f) {
    for (const int m : markers) {
      if (filled.source[filled.Offset(f, m)] != SampleSource::kFilled) continue;
      const double d = (filled.At(f, m) - truth.At(f, m)).norm();
      e.max_m = std::max(e.max_m, d);
      sum += d * d;
      ++e.samples;
    }
  }
  e.rms_m = e.samples > 0 ? std::sqrt(sum / e.samples) : 0.0;
  return e;
}

TEST(GapFilling, OptionsAreValidated) {
  using Spoil = testing::SpoiledField<GapFillOptions>;
  testing::ExpectErrorsNameFields(
      GapFillOptions{}, ValidateGapFillOptions,
      {
          Spoil{"max_gap_frames", [](GapFillOptions& o) { o.max_gap_frames = 0; }},
          Spoil{"spline_support_frames", [](GapFillOptions& o) { o.spline_support_frames = 0; }},
      });
  MarkerTrajectories t = MakeEmptyTrajectories({"A"}, 100.0, 10);
  t.positions_m.pop_back();  // sizes disagree
  EXPECT_FALSE(FillGaps(t, nullptr).ok());
  EXPECT_FALSE(LowPassFilter(t, 5.0).ok());
}

// Gaps in markers of segments with at least four markers: the other three
// place the marker from the segment's pose, to well under a millimetre.
TEST(GapFilling, RigidNeighboursPlaceTheMarker) {
  const PerformerScene& scene = Scene(46.0);  // jumping jacks: fast motion
  const MarkerSet& set = scene.marker_set;
  for (const double noise_m : {0.0, 0.0003}) {
    MarkerTrajectories t = Measured(scene, noise_m, 3);
    const MarkerTrajectories measured = t;
    std::vector<int> punched;
    int first = 20;
    for (const char* name : {"LFHD", "RBHD", "STRN", "RBAK", "LASI", "RPSI"}) {
      const int m = set.FindMarker(name);
      punched.push_back(m);
      Punch(t, m, first, 20);
      first += 25;
    }
    const MarkerTrajectories before = t;
    auto stats = FillGaps(t, &set);
    ASSERT_TRUE(stats.ok()) << stats.status();
    EXPECT_EQ(stats->filled_rigid, 6 * 20);
    EXPECT_EQ(stats->filled_spline, 0);
    EXPECT_EQ(stats->gaps_left, 0);
    const FillError e = ErrorOfFills(t, scene.truth, punched);
    EXPECT_EQ(e.samples, 120);
    std::printf("[ figures  ] rigid fill, %.1f mm noise per axis: max error %.4f mm, rms %.4f mm;",
                noise_m * 1000, e.max_m * 1000, e.rms_m * 1000);
    for (const int m : punched) {
      std::printf(" %s %.2f", set.markers[m].name.c_str(),
                  ErrorOfFills(t, scene.truth, {m}).rms_m * 1000);
    }
    std::printf(" mm rms\n");
    if (noise_m == 0.0) {
      EXPECT_LT(e.max_m, 1e-6);  // exact with clean neighbours
    } else {
      // Three noisy neighbours a few centimetres apart tilt the pose: the
      // error grows with the lever from them to the marker (worst: LASI from
      // the two close PSIs and RASI).
      EXPECT_LT(e.rms_m, 0.0015);
      EXPECT_LT(e.max_m, 0.004);
    }
    // Measured samples untouched; filled ones flagged, without residual or cameras.
    for (std::size_t k = 0; k < t.positions_m.size(); ++k) {
      if (before.source[k] == SampleSource::kMeasured) {
        EXPECT_EQ(t.positions_m[k], measured.positions_m[k]);
        EXPECT_EQ(t.source[k], SampleSource::kMeasured);
        EXPECT_EQ(t.residual_m[k], 0.0005f);
      } else {
        EXPECT_EQ(t.source[k], SampleSource::kFilled);
        EXPECT_EQ(t.residual_m[k], -1.0f);
        EXPECT_EQ(t.camera_mask[k], 0);
      }
    }
  }
}

// Markers without three neighbours on their segment (legs, hands): a cubic
// spline through the samples either side.
TEST(GapFilling, SplineFillsShortGaps) {
  for (const double start : {2.0, 46.0}) {
    const PerformerScene& scene = Scene(start);
    const MarkerSet& set = scene.marker_set;
    for (const int length : {3, 6, 12}) {
      MarkerTrajectories t = Measured(scene, 0.0003, 4);
      std::vector<int> punched;
      int first = 10;
      for (const char* name : {"LKNE", "RTIB", "LTOE", "RFIN", "LELB", "T10"}) {
        const int m = set.FindMarker(name);
        punched.push_back(m);
        Punch(t, m, first, length);
        first += 30;
      }
      auto stats = FillGaps(t, &set);
      ASSERT_TRUE(stats.ok()) << stats.status();
      EXPECT_EQ(stats->filled_spline, 6 * length);
      EXPECT_EQ(stats->filled_rigid, 0);
      const FillError e = ErrorOfFills(t, scene.truth, punched);
      std::printf(
          "[ figures  ] spline fill, start %.0f s, %d-frame gaps at 120 Hz: max error %.2f mm, "
          "rms %.2f mm\n",
          start, length, e.max_m * 1000, e.rms_m * 1000);
      // A fraction of the distance the marker travels over the gap.
      EXPECT_LT(e.rms_m, length <= 6 ? 0.004 : 0.02);
    }
  }
}

TEST(GapFilling, LongGapsAndGapsAtTheEndsStayMissing) {
  const PerformerScene& scene = Scene(2.0);
  const MarkerSet& set = scene.marker_set;
  MarkerTrajectories t = Measured(scene, 0.0, 5);
  t.source.clear();  // FillGaps creates it
  t.residual_m.clear();
  t.camera_mask.clear();
  const int knee = set.FindMarker("LKNE");
  const int head = set.FindMarker("LFHD");
  for (int f = 0; f < 5; ++f) t.At(f, knee) = Eigen::Vector3d::Constant(kNaN);      // start
  for (int f = 40; f < 70; ++f) t.At(f, knee) = Eigen::Vector3d::Constant(kNaN);    // 30 > 24
  for (int f = 100; f < 124; ++f) t.At(f, head) = Eigen::Vector3d::Constant(kNaN);  // 24: filled
  for (int f = t.num_frames - 3; f < t.num_frames; ++f)
    t.At(f, head) = Eigen::Vector3d::Constant(kNaN);
  auto stats = FillGaps(t, &set);
  ASSERT_TRUE(stats.ok()) << stats.status();
  EXPECT_EQ(stats->gaps_left, 3);
  EXPECT_EQ(stats->filled_rigid, 24);
  ASSERT_EQ(t.source.size(), t.positions_m.size());
  EXPECT_TRUE(t.residual_m.empty());
  for (int f = 0; f < 5; ++f) EXPECT_EQ(t.source[t.Offset(f, knee)], SampleSource::kMissing);
  for (int f = 40; f < 70; ++f) EXPECT_FALSE(t.Present(f, knee));
  for (int f = 100; f < 124; ++f) EXPECT_EQ(t.source[t.Offset(f, head)], SampleSource::kFilled);
  EXPECT_FALSE(t.Present(t.num_frames - 1, head));
  EXPECT_EQ(t.source[t.Offset(10, knee)], SampleSource::kMeasured);
  // A shorter limit leaves the 24-frame gap open too.
  MarkerTrajectories u = Measured(scene, 0.0, 5);
  Punch(u, head, 100, 24);
  GapFillOptions options;
  options.max_gap_frames = 10;
  stats = FillGaps(u, &set, options);
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->gaps_left, 1);
  EXPECT_EQ(stats->filled_rigid + stats->filled_spline, 0);
}

// Without the marker set (or with rigid neighbours off, or a marker the set
// does not name) every fill is a spline fill.
TEST(GapFilling, WithoutTheModelSplinesFillEverything) {
  const PerformerScene& scene = Scene(2.0);
  const MarkerSet& set = scene.marker_set;
  const int head = set.FindMarker("LFHD");
  for (int variant = 0; variant < 3; ++variant) {
    MarkerTrajectories t = Measured(scene, 0.0, 6);
    Punch(t, head, 50, 8);
    GapFillOptions options;
    const MarkerSet* model = &set;
    if (variant == 0) model = nullptr;
    if (variant == 1) options.rigid_neighbours = false;
    if (variant == 2) t.marker_names[head] = "SOMETHING_ELSE";
    auto stats = FillGaps(t, model, options);
    ASSERT_TRUE(stats.ok()) << stats.status();
    EXPECT_EQ(stats->filled_spline, 8) << variant;
    EXPECT_EQ(stats->filled_rigid, 0) << variant;
  }
}

// A smooth curve: the spline through the samples around a gap follows it.
TEST(GapFilling, SplineFollowsASmoothCurve) {
  MarkerTrajectories t = MakeEmptyTrajectories({"M"}, 100.0, 60);
  const auto curve = [](int f) {
    const double s = f / 100.0;
    return Eigen::Vector3d(std::sin(2 * kPi * 0.8 * s), 0.3 * s * s, 1.0 - 0.2 * s);
  };
  for (int f = 0; f < 60; ++f) t.At(f, 0) = curve(f);
  for (int f = 25; f < 33; ++f) t.At(f, 0) = Eigen::Vector3d::Constant(kNaN);
  auto stats = FillGaps(t, nullptr);
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->filled_spline, 8);
  for (int f = 25; f < 33; ++f) EXPECT_LT((t.At(f, 0) - curve(f)).norm(), 2e-3) << f;
  // One sample each side: a straight line between them.
  MarkerTrajectories u = MakeEmptyTrajectories({"M"}, 100.0, 5);
  u.At(0, 0) = Eigen::Vector3d(0, 0, 0);
  u.At(4, 0) = Eigen::Vector3d(4, 8, -4);
  ASSERT_TRUE(FillGaps(u, nullptr).ok());
  for (int f = 1; f < 4; ++f) EXPECT_LT((u.At(f, 0) - Eigen::Vector3d(f, 2 * f, -f)).norm(), 1e-12);
}

MarkerTrajectories Signal(double rate_hz, int frames, const std::function<double(int)>& x) {
  MarkerTrajectories t = MakeEmptyTrajectories({"M"}, rate_hz, frames);
  for (int f = 0; f < frames; ++f) t.At(f, 0) = Eigen::Vector3d(x(f), 0.5 * x(f), 1.0);
  return t;
}

// Below the cutoff a sinusoid passes unchanged in amplitude and phase.
TEST(LowPass, SinusoidBelowCutoffPasses) {
  const double rate = 120.0, f0 = 2.0, cutoff = 8.0;
  const auto x = [&](int f) { return 0.1 * std::sin(2 * kPi * f0 * f / rate + 0.3); };
  MarkerTrajectories t = Signal(rate, 600, x);
  ASSERT_TRUE(LowPassFilter(t, cutoff).ok());
  // Amplitude (by projection on sine and cosine over whole periods, away
  // from the ends) and phase.
  double s = 0, c = 0;
  for (int f = 60; f < 540; ++f) {
    s += t.At(f, 0).x() * std::sin(2 * kPi * f0 * f / rate + 0.3);
    c += t.At(f, 0).x() * std::cos(2 * kPi * f0 * f / rate + 0.3);
  }
  const double amplitude = 2.0 * std::hypot(s, c) / 480.0;
  const double phase_rad = std::atan2(c, s);
  EXPECT_NEAR(amplitude, 0.1, 0.001);
  EXPECT_NEAR(phase_rad, 0.0, 1e-3);
  for (int f = 0; f < 600; ++f) EXPECT_NEAR(t.At(f, 0).x(), x(f), 0.002) << f;  // ends too
  EXPECT_DOUBLE_EQ(t.At(300, 0).z(), 1.0);
}

// At the cutoff the combined (forward-backward) response is -3 dB.
TEST(LowPass, CutoffIsMinusThreeDecibels) {
  const double rate = 200.0, cutoff = 10.0;
  MarkerTrajectories t =
      Signal(rate, 2000, [&](int f) { return std::sin(2 * kPi * cutoff * f / rate); });
  ASSERT_TRUE(LowPassFilter(t, cutoff).ok());
  double peak = 0.0;
  for (int f = 500; f < 1500; ++f) peak = std::max(peak, std::abs(t.At(f, 0).x()));
  EXPECT_NEAR(peak, std::sqrt(0.5), 0.01);
}

// White noise keeps the share of its power the filter's squared response
// passes: |H|^4 of a second-order Butterworth run twice, mean over 0..Nyquist.
TEST(LowPass, WhiteNoiseVarianceDropsAsExpected) {
  const double rate = 120.0, cutoff = 6.0;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> input(40000);
  for (double& v : input) v = noise(rng);
  MarkerTrajectories t =
      Signal(rate, static_cast<int>(input.size()), [&](int f) { return input[f]; });
  ASSERT_TRUE(LowPassFilter(t, cutoff).ok());
  double var_in = 0, var_out = 0;
  for (int f = 100; f < t.num_frames - 100; ++f) {
    var_in += input[f] * input[f];
    var_out += t.At(f, 0).x() * t.At(f, 0).x();
  }
  const double measured = var_out / var_in;
  // Prewarped bilinear Butterworth: |H(w)|^2 = 1 / (1 + (tan(w/2) / K)^4),
  // K = tan(pi fc / fs) / 0.802 (the per-pass cutoff that makes the pair
  // -3 dB at fc).
  const double k = std::tan(kPi * cutoff / rate) / std::pow(std::sqrt(2.0) - 1.0, 0.25);
  double expected = 0.0;
  const int steps = 100000;
  for (int i = 0; i < steps; ++i) {
    const double w = kPi * (i + 0.5) / steps;
    const double h2 = 1.0 / (1.0 + std::pow(std::tan(w / 2) / k, 4));
    expected += h2 * h2 / steps;
  }
  std::printf(
      "[ figures  ] white noise through the %.0f Hz low-pass at %.0f Hz: variance x %.4f "
      "(expected %.4f)\n",
      cutoff, rate, measured, expected);
  EXPECT_NEAR(measured / expected, 1.0, 0.05);
}

TEST(LowPass, RunsAreFilteredSeparatelyAndShortOnesLeftAlone) {
  const double rate = 100.0, cutoff = 10.0;  // a period: 10 frames
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 1.0);
  MarkerTrajectories t = Signal(rate, 200, [&](int) { return noise(rng); });
  t.At(100, 0) = Eigen::Vector3d::Constant(kNaN);
  for (int f = 150; f < 200; ++f) {
    if (f != 155 && f != 156 && f != 157 && f != 158 && f != 159 && f != 160 && f != 161 &&
        f != 162 && f != 163) {
      t.At(f, 0) = Eigen::Vector3d::Constant(kNaN);
    }
  }
  const MarkerTrajectories before = t;
  ASSERT_TRUE(LowPassFilter(t, cutoff).ok());
  EXPECT_FALSE(t.Present(100, 0));
  for (int f = 155; f < 164; ++f) EXPECT_EQ(t.At(f, 0), before.At(f, 0)) << f;  // 9 < 10 frames
  int changed = 0;
  for (int f = 0; f < 150; ++f) changed += f != 100 && t.At(f, 0) != before.At(f, 0);
  EXPECT_EQ(changed, 149);
  // A constant and a straight line pass unchanged (the filter starts from
  // the signal's own level, and the ends are extended along their slope).
  MarkerTrajectories flat = Signal(rate, 80, [](int) { return 0.7; });
  MarkerTrajectories ramp = Signal(rate, 80, [](int f) { return 0.01 * f - 0.2; });
  ASSERT_TRUE(LowPassFilter(flat, cutoff).ok());
  ASSERT_TRUE(LowPassFilter(ramp, cutoff).ok());
  for (int f = 0; f < 80; ++f) {
    EXPECT_NEAR(flat.At(f, 0).x(), 0.7, 1e-12);
    EXPECT_NEAR(ramp.At(f, 0).x(), 0.01 * f - 0.2, 1e-4) << f;
  }
}

TEST(LowPass, CutoffMustBeBelowNyquist) {
  MarkerTrajectories t = Signal(100.0, 50, [](int f) { return f; });
  EXPECT_FALSE(LowPassFilter(t, 0.0).ok());
  EXPECT_FALSE(LowPassFilter(t, 50.0).ok());
  EXPECT_FALSE(LowPassFilter(t, -1.0).ok());
  EXPECT_FALSE(LowPassFilter(t, kNaN).ok());
  EXPECT_TRUE(LowPassFilter(t, 49.0).ok());
}

}  // namespace
}  // namespace mocap::reconstruct
