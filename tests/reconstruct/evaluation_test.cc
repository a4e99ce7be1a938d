// A reconstruction measured against the truth, on synthetic trajectories
// whose errors are known: noise, swapped labels, a ghost, gap-filled
// samples, a whole-frame and a sub-frame offset.
#include "mocap/reconstruct/evaluation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace mocap::reconstruct {
namespace {

using ::testing::HasSubstr;

constexpr double kRateHz = 100.0;
constexpr double kExposureS = 0.001;
constexpr int kTruthFrames = 300;

// Marker m at time t: slow loops half a metre apart (nearest is never
// ambiguous), rising, so that no two instants look alike.
Eigen::Vector3d TrueAt(int m, double t) {
  const double phase = 2.0 * M_PI * 0.5 * t + m;
  return Eigen::Vector3d(0.5 * m + 0.1 * std::sin(phase), 0.1 * std::cos(phase), 1.0 + 0.2 * t);
}

MarkerTruth Truth() {
  MarkerTruth truth;
  truth.names = {"a", "b", "c"};
  truth.exposure_s = kExposureS;
  for (int f = 0; f < kTruthFrames; ++f) {
    const double t = f / kRateHz + 0.5 * kExposureS;  // mid-exposure
    truth.frame_times_s.push_back(t);
    for (int m = 0; m < 3; ++m) {
      truth.positions_m.push_back(TrueAt(m, t));
      truth.views.push_back(m == 2 && f < 50 ? 1 : 3);  // c seen by one camera at first
    }
  }
  return truth;
}

// Result rows 0..199 are truth frames 20..219, stamped at exposure start.
MarkerTrajectories Result(double noise_m, double sub_frame = 0.0) {
  MarkerTrajectories result = MakeEmptyTrajectories({"a", "b", "c", "ghost"}, kRateHz, 200);
  result.first_time_s = 20 / kRateHz;
  result.source.assign(result.positions_m.size(), SampleSource::kMeasured);
  std::mt19937 random(7);
  std::normal_distribution<double> noise(0.0, noise_m);
  for (int r = 0; r < 200; ++r) {
    const double t = (r + 20 + sub_frame) / kRateHz + 0.5 * kExposureS;
    for (int m = 0; m < 3; ++m) {
      result.At(r, m) = TrueAt(m, t) + Eigen::Vector3d(noise(random), noise(random), noise(random));
    }
    result.source[result.Offset(r, 3)] = SampleSource::kMissing;
  }
  return result;
}

TEST(EvaluateReconstructionTest, CountsErrorsLabelsGhostsAndFilledSamples) {
  MarkerTrajectories result = Result(0.001);
  for (int r = 100; r < 110; ++r) std::swap(result.At(r, 0), result.At(r, 1));  // labels swapped
  for (int r = 150; r < 155; ++r) {  // gap-filled, exactly on the truth
    result.At(r, 0) = TrueAt(0, (r + 20) / kRateHz + 0.5 * kExposureS);
    result.source[result.Offset(r, 0)] = SampleSource::kFilled;
  }
  for (int r = 0; r < 5; ++r) {  // near no marker
    result.At(r, 3) = Eigen::Vector3d(5.0, 5.0, 5.0);
    result.source[result.Offset(r, 3)] = SampleSource::kMeasured;
  }

  auto eval = EvaluateReconstruction(Truth(), result, nullptr, nullptr);
  ASSERT_TRUE(eval.ok()) << eval.status();
  EXPECT_EQ(eval->frame_offset, 20);
  EXPECT_EQ(eval->ghosts, 5);
  EXPECT_EQ(eval->filled, 5);
  EXPECT_LT(eval->filled_rms_mm, 1e-6);
  EXPECT_EQ(eval->measured, 595);                 // 600 samples, 5 filled
  EXPECT_EQ(eval->correctly_labelled, 595 - 20);  // 10 rows of a and b swapped
  EXPECT_EQ(eval->single_ray, 0);
  // Truth samples seen by 2+ cameras over frames 20..219: a and b 200 each,
  // c from frame 50 on; the 5 filled ones are not reconstructed.
  EXPECT_EQ(eval->visible_samples, 570);
  EXPECT_EQ(eval->reconstructed_samples, 565);
  // 1 mm per axis: about sqrt(3) mm in distance.
  EXPECT_NEAR(eval->rms_error_mm, std::sqrt(3.0), 0.15);
  EXPECT_GT(eval->p95_error_mm, eval->rms_error_mm);
  EXPECT_GE(eval->max_error_mm, eval->p95_error_mm);
  EXPECT_TRUE(eval->joint_angles.empty());
}

TEST(EvaluateReconstructionTest, FreeRunningSetsAreFittedToASubFrameOffset) {
  // Sets 0.37 frame after the truth's instants, their times not carrying it.
  const MarkerTrajectories result = Result(0.0, 0.37);
  MarkerTruth truth = Truth();
  auto as_triggered = EvaluateReconstruction(truth, result, nullptr, nullptr);
  ASSERT_TRUE(as_triggered.ok()) << as_triggered.status();
  truth.free_running = true;
  auto fitted = EvaluateReconstruction(truth, result, nullptr, nullptr);
  ASSERT_TRUE(fitted.ok()) << fitted.status();
  EXPECT_EQ(fitted->frame_offset, 20);
  // Interpolating the truth to the fitted instant leaves a few micrometres;
  // taking the sets at the truth's own instants leaves the motion of 0.37 frame.
  EXPECT_LT(fitted->rms_error_mm, 0.05);
  EXPECT_GT(as_triggered->rms_error_mm, 1.0);
  EXPECT_EQ(fitted->correctly_labelled, fitted->measured);
}

TEST(EvaluateReconstructionTest, RefusesWhatCannotBeCompared) {
  MarkerTruth truth = Truth();
  MarkerTrajectories result = Result(0.0);
  MarkerTruth short_views = truth;
  short_views.views.pop_back();
  EXPECT_THAT(EvaluateReconstruction(short_views, result, nullptr, nullptr).status().message(),
              HasSubstr("do not match"));
  MarkerTrajectories other_rate = result;
  other_rate.frame_rate_hz = 120.0;
  EXPECT_THAT(EvaluateReconstruction(truth, other_rate, nullptr, nullptr).status().message(),
              HasSubstr("the result is at 120 Hz, the take's truth at 100 Hz"));
  MarkerTrajectories unnamed = result;
  unnamed.marker_names = {"w", "x", "y", "z"};
  EXPECT_THAT(EvaluateReconstruction(truth, unnamed, nullptr, nullptr).status().message(),
              HasSubstr("no marker of the result is named as in the take's truth"));
  MarkerTrajectories later = result;
  later.first_time_s = 100.0;  // 10000 frames after the truth ends
  EXPECT_THAT(EvaluateReconstruction(truth, later, nullptr, nullptr).status().message(),
              HasSubstr("do not overlap in time"));
}

}  // namespace
}  // namespace mocap::reconstruct
