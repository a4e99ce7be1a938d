#include "mocap/simulators/timing_model.h"

#include <map>

#include <gtest/gtest.h>

namespace mocap::simulators {
namespace {

double SensorSeconds(const SimulatedFrameTiming& f) {
  return std::chrono::duration<double>(f.exposure_start_sensor.time_since_epoch()).count();
}

TEST(TimingModelTest, HardwareTriggerExposesTogetherWithConfiguredDrift) {
  TimingOptions o;
  o.frame_rate_hz = 240.0;
  auto plan = PlanTiming(6, 2.0, o);
  ASSERT_TRUE(plan.ok()) << plan.status();
  EXPECT_EQ(plan->frames.size(), 6u * 480u);
  EXPECT_EQ(plan->dropped, 0);
  std::map<std::int64_t, std::vector<const SimulatedFrameTiming*>> by_sequence;
  for (const auto& f : plan->frames) by_sequence[f.sequence].push_back(&f);
  for (const auto& [sequence, frames] : by_sequence) {
    ASSERT_EQ(frames.size(), 6u);
    for (const auto* f : frames) {
      EXPECT_DOUBLE_EQ(f->exposure_start_host_s, sequence / 240.0);
      EXPECT_GT(f->arrival_host_s, f->exposure_start_host_s);
    }
  }
  // Each camera's sensor clock runs at 1 + drift: the spacing of its stamps
  // over the take shows exactly the drift the plan says.
  for (int c = 0; c < 6; ++c) {
    const CameraClock& clock = plan->clocks[c];
    EXPECT_LE(std::abs(clock.drift_ppm), o.clock_drift_max_ppm);
    EXPECT_LE(std::abs(clock.offset_s), o.clock_offset_max_s);
    const SimulatedFrameTiming* first = nullptr;
    const SimulatedFrameTiming* last = nullptr;
    for (const auto& f : plan->frames) {
      if (f.camera != c) continue;
      if (!first || f.sequence < first->sequence) first = &f;
      if (!last || f.sequence > last->sequence) last = &f;
    }
    const double sensor_span = SensorSeconds(*last) - SensorSeconds(*first);
    const double host_span = last->exposure_start_host_s - first->exposure_start_host_s;
    EXPECT_NEAR((sensor_span / host_span - 1.0) * 1e6, clock.drift_ppm, 0.01);
    EXPECT_NEAR(SensorSeconds(*first), clock.offset_s, 1e-9);
  }
}

TEST(TimingModelTest, FreeRunningCamerasHaveTheirOwnPhaseAndRate) {
  TimingOptions o;
  o.sync = SyncMode::kFreeRunning;
  o.seed = 7;
  auto plan = PlanTiming(4, 1.0, o);
  ASSERT_TRUE(plan.ok());
  for (const CameraClock& clock : plan->clocks) {
    EXPECT_NE(clock.phase_s, 0.0);
    EXPECT_LT(clock.phase_s, 1.0 / o.frame_rate_hz);
    EXPECT_NEAR(clock.rate_hz, o.frame_rate_hz, o.frame_rate_hz * 1e-4);
    EXPECT_NE(clock.rate_hz, o.frame_rate_hz);
  }
  EXPECT_NE(plan->clocks[0].phase_s, plan->clocks[1].phase_s);
}

TEST(TimingModelTest, DropsLeaveSequenceGapsAtTheConfiguredRate) {
  TimingOptions o;
  o.drop_probability = 0.1;
  o.seed = 3;
  auto plan = PlanTiming(6, 10.0, o);
  ASSERT_TRUE(plan.ok());
  const double total = 6 * 1200.0;
  EXPECT_EQ(plan->frames.size() + plan->dropped, 7200u);
  EXPECT_NEAR(plan->dropped / total, 0.1, 0.015);
  // Gaps show in the sequence numbers of each camera.
  std::map<int, std::int64_t> seen;
  for (const auto& f : plan->frames) ++seen[f.camera];
  for (const auto& [camera, count] : seen) EXPECT_LT(count, 1200);
  // Arrival order.
  for (std::size_t i = 1; i < plan->frames.size(); ++i) {
    EXPECT_LE(plan->frames[i - 1].arrival_host_s, plan->frames[i].arrival_host_s);
  }
}

TEST(TimingModelTest, DeterministicBySeed) {
  TimingOptions o;
  o.sync = SyncMode::kFreeRunning;
  o.drop_probability = 0.05;
  auto a = PlanTiming(3, 1.0, o);
  auto b = PlanTiming(3, 1.0, o);
  ASSERT_EQ(a->frames.size(), b->frames.size());
  for (std::size_t i = 0; i < a->frames.size(); ++i) {
    EXPECT_EQ(a->frames[i].exposure_start_sensor, b->frames[i].exposure_start_sensor);
  }
  o.seed = 2;
  auto c = PlanTiming(3, 1.0, o);
  EXPECT_NE(a->clocks[0].offset_s, c->clocks[0].offset_s);
}

TEST(TimingModelTest, RejectsBadOptions) {
  TimingOptions o;
  o.exposure_us = 1e5;  // longer than a 120 Hz period
  EXPECT_EQ(PlanTiming(6, 1.0, o).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(PlanTiming(0, 1.0, {}).status().code(), ErrorCode::kInvalidArgument);
  TimingOptions p;
  p.drop_probability = 1.5;
  EXPECT_FALSE(PlanTiming(1, 1.0, p).ok());
}

}  // namespace
}  // namespace mocap::simulators
