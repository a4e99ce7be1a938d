// The frame-set synchroniser against the simulator's timing model: hardware
// trigger grouping, drops, free-running clock fits, dead cameras, bad
// sequences, clock jumps, options.
#include "mocap/capture/synchronizer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <utility>
#include <vector>

#include "mocap/simulators/timing_model.h"

namespace mocap::capture {
namespace {

using simulators::SimulatedFrameTiming;
using simulators::TimingOptions;
using simulators::TimingPlan;
using ::testing::HasSubstr;

HostTime ToHostTime(double s) {
  return HostTime(std::chrono::duration_cast<HostClock::duration>(Seconds(s)));
}
double HostSeconds(HostTime t) { return Seconds(t.time_since_epoch()).count(); }

// What a driver would report for a planned frame, with one blob that names
// the frame so tests can check the blobs travel with it.
FrameDetections ToDetections(const SimulatedFrameTiming& f) {
  FrameDetections d;
  d.camera = f.camera;
  d.sequence = f.sequence;
  d.exposure_start = f.exposure_start_sensor;
  d.arrival = ToHostTime(f.arrival_host_s);
  Blob blob;
  blob.centroid_px = Eigen::Vector2d(f.camera, static_cast<double>(f.sequence));
  d.blobs.push_back(blob);
  return d;
}

TimingPlan Plan(simulators::SyncMode mode, int cameras, double duration_s, double drop = 0.0,
                std::uint32_t seed = 7) {
  TimingOptions o;
  o.sync = mode;
  o.drop_probability = drop;
  o.seed = seed;
  Result<TimingPlan> plan = simulators::PlanTiming(cameras, duration_s, o);
  EXPECT_TRUE(plan.ok()) << plan.status();
  return std::move(plan).value();
}

SynchronizerOptions Options(SyncMode mode, int cameras) {
  SynchronizerOptions o;
  o.num_cameras = cameras;
  o.mode = mode;
  o.frame_rate_hz = 120.0;
  return o;
}

struct Collected {
  FrameSet set;
  double popped_at_s = 0.0;  // host time of the PopReady that returned it
};

// Pushes the frames in order, polling at each arrival, then flushes.
std::vector<Collected> Drive(FrameSetSynchronizer& sync,
                             const std::vector<SimulatedFrameTiming>& frames) {
  std::vector<Collected> sets;
  FrameSet out;
  double now_s = 0.0;
  for (const SimulatedFrameTiming& f : frames) {
    now_s = std::max(now_s, f.arrival_host_s);
    sync.Push(ToDetections(f));
    while (sync.PopReady(ToHostTime(now_s), out)) sets.push_back({out, now_s});
  }
  sync.Flush();
  while (sync.PopReady(ToHostTime(now_s), out)) sets.push_back({out, now_s});
  return sets;
}

// Truth for each delivered frame, by (camera, sequence as delivered).
using TruthMap = std::map<std::pair<int, std::int64_t>, SimulatedFrameTiming>;
TruthMap Truth(const std::vector<SimulatedFrameTiming>& frames) {
  TruthMap truth;
  for (const SimulatedFrameTiming& f : frames) truth[{f.camera, f.sequence}] = f;
  return truth;
}
const SimulatedFrameTiming& TruthOf(const TruthMap& truth, const CameraSlot& slot) {
  return truth.at({slot.detections.camera, slot.detections.sequence});
}

FrameSetSynchronizer MakeSync(const SynchronizerOptions& options) {
  Result<FrameSetSynchronizer> sync = FrameSetSynchronizer::Create(options);
  EXPECT_TRUE(sync.ok()) << sync.status();
  return std::move(sync).value();
}

// Every set's frames come from one trigger; returns the trigger index (the
// plan's sequence, which counts triggers) of each set.
std::vector<std::int64_t> CheckOneTriggerPerSet(const std::vector<Collected>& sets,
                                                const TruthMap& truth) {
  std::vector<std::int64_t> triggers;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    const FrameSet& set = sets[i].set;
    EXPECT_EQ(set.index, static_cast<std::int64_t>(i));
    const SimulatedFrameTiming* first = nullptr;
    for (std::size_t c = 0; c < set.cameras.size(); ++c) {
      const CameraSlot& slot = set.cameras[c];
      if (!slot.present) continue;
      EXPECT_EQ(slot.detections.camera, static_cast<int>(c));
      EXPECT_EQ(slot.skew_s, 0.0);
      const SimulatedFrameTiming& t = TruthOf(truth, slot);
      if (first == nullptr) first = &t;
      EXPECT_EQ(t.exposure_start_host_s, first->exposure_start_host_s)
          << "set " << set.index << " camera " << c;
    }
    EXPECT_NE(first, nullptr);
    triggers.push_back(first == nullptr ? -1 : std::llround(first->exposure_start_host_s * 120.0));
  }
  return triggers;
}

TEST(SynchronizerTest, HardwareSetsHoldExactlyOneTrigger) {
  TimingPlan plan = Plan(simulators::SyncMode::kHardwareTrigger, 6, 10.0);
  // Counters start at different values, and camera 4 joins after 1 s.
  std::vector<SimulatedFrameTiming> frames;
  for (SimulatedFrameTiming f : plan.frames) {
    if (f.camera == 4 && f.exposure_start_host_s < 1.0) continue;
    f.sequence += 1000 * f.camera + 17;
    frames.push_back(f);
  }
  const TruthMap truth = Truth(frames);
  FrameSetSynchronizer sync = MakeSync(Options(SyncMode::kHardwareTrigger, 6));
  const std::vector<Collected> sets = Drive(sync, frames);
  const std::vector<std::int64_t> triggers = CheckOneTriggerPerSet(sets, truth);
  ASSERT_EQ(sets.size(), 1200u);  // 10 s at 120 Hz, one set per trigger
  std::vector<double> time_error_s;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    EXPECT_EQ(triggers[i], static_cast<std::int64_t>(i));
    const FrameSet& set = sets[i].set;
    const double exposure_s = i / 120.0;
    // Sets had stopped waiting for camera 4 when it joined, so its first
    // frame may miss its set.
    if (exposure_s >= 1.0 + 1.5 / 120.0) {
      EXPECT_FALSE(set.partial()) << "set " << i;
    } else if (exposure_s >= 1.0) {
    } else {
      EXPECT_FALSE(set.cameras[4].present);
      EXPECT_EQ(set.present_count(), 5);
    }
    if (i > 0) {
      EXPECT_GT(set.time, sets[i - 1].set.time);
    }
    if (exposure_s >= 5.0) time_error_s.push_back(HostSeconds(set.time) - exposure_s);
  }
  // Set times follow the trigger up to a constant latency.
  const auto [lo, hi] = std::minmax_element(time_error_s.begin(), time_error_s.end());
  std::printf("hardware set time - trigger: %.3f..%.3f ms\n", 1e3 * *lo, 1e3 * *hi);
  EXPECT_LT(*hi - *lo, 0.1e-3);
  const SyncStats stats = sync.Stats();
  EXPECT_EQ(stats.sets_completed, 1200);
  EXPECT_EQ(stats.sets_discarded, 0);
  for (int c = 0; c < 6; ++c) {
    const CameraSyncStats& s = stats.cameras[c];
    EXPECT_EQ(s.dropped, 0) << c;
    EXPECT_EQ(s.realignments, 0) << c;
    EXPECT_EQ(s.clock_jumps, 0) << c;
    EXPECT_GE(s.frames_in_sets, s.frames_received - (c == 4 ? 1 : 0)) << c;
    // A 10 s window: a sanity check (the free-running test checks precision).
    EXPECT_NEAR(s.drift_ppm, plan.clocks[c].drift_ppm, 25.0) << c;
  }
  EXPECT_GE(stats.partial_sets, 120);  // camera 4's first second
  EXPECT_LE(stats.partial_sets, 121);
  std::printf("%s\n", stats.Summary().c_str());
}

TEST(SynchronizerTest, HardwareDropsAreCountedAndTheirSetsPartial) {
  TimingPlan plan = Plan(simulators::SyncMode::kHardwareTrigger, 6, 5.0, /*drop=*/0.02);
  ASSERT_GT(plan.dropped, 0);
  const TruthMap truth = Truth(plan.frames);
  FrameSetSynchronizer sync = MakeSync(Options(SyncMode::kHardwareTrigger, 6));
  const std::vector<Collected> sets = Drive(sync, plan.frames);
  const std::vector<std::int64_t> triggers = CheckOneTriggerPerSet(sets, truth);

  // Gaps the plan left between each camera's delivered sequences.
  std::vector<std::int64_t> gaps(6, 0), last(6, -1);
  std::map<std::int64_t, std::vector<bool>> delivered;  // trigger -> cameras
  for (const SimulatedFrameTiming& f : plan.frames) {
    if (last[f.camera] >= 0) gaps[f.camera] += f.sequence - last[f.camera] - 1;
    last[f.camera] = f.sequence;
    delivered.try_emplace(f.sequence, std::vector<bool>(6, false)).first->second[f.camera] = true;
  }
  const SyncStats stats = sync.Stats();
  for (int c = 0; c < 6; ++c) EXPECT_EQ(stats.cameras[c].dropped, gaps[c]) << c;

  ASSERT_EQ(sets.size(), delivered.size());
  int partial = 0;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    const std::vector<bool>& expected = delivered.at(triggers[i]);
    for (int c = 0; c < 6; ++c) {
      EXPECT_EQ(sets[i].set.cameras[c].present, expected[c]) << "trigger " << triggers[i];
    }
    const bool all = std::all_of(expected.begin(), expected.end(), [](bool b) { return b; });
    EXPECT_EQ(sets[i].set.partial(), !all);
    partial += all ? 0 : 1;
  }
  EXPECT_EQ(stats.partial_sets, partial);
  EXPECT_GT(partial, 0);
}

TEST(SynchronizerTest, FreeRunningClockFitAndPairing) {
  const double duration_s = 40.0;
  TimingPlan plan = Plan(simulators::SyncMode::kFreeRunning, 6, duration_s);
  const TruthMap truth = Truth(plan.frames);
  FrameSetSynchronizer sync = MakeSync(Options(SyncMode::kFreeRunning, 6));
  const std::vector<Collected> sets = Drive(sync, plan.frames);
  const double period_s = 1.0 / 120.0;

  // Mapped exposure (set time + skew) minus truth: a constant latency plus
  // the fit's error. The constant is the median after warm-up.
  std::vector<double> errors_s;
  for (const Collected& c : sets) {
    for (const CameraSlot& slot : c.set.cameras) {
      if (!slot.present) continue;
      EXPECT_LE(std::abs(slot.skew_s), 0.5 * period_s + 1e-9);
      if (HostSeconds(c.set.time) < 15.0) continue;
      errors_s.push_back(HostSeconds(c.set.time) + slot.skew_s -
                         TruthOf(truth, slot).exposure_start_host_s);
    }
  }
  ASSERT_GT(errors_s.size(), 1000u);
  std::vector<double> sorted = errors_s;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double latency_s = sorted[sorted.size() / 2];
  double max_error_s = 0.0, sum_sq = 0.0;
  for (double e : errors_s) {
    max_error_s = std::max(max_error_s, std::abs(e - latency_s));
    sum_sq += (e - latency_s) * (e - latency_s);
  }
  std::printf("free-running mapped exposure: latency %.3f ms, error rms %.1f us, max %.1f us\n",
              1e3 * latency_s, 1e6 * std::sqrt(sum_sq / errors_s.size()), 1e6 * max_error_s);
  EXPECT_LT(max_error_s, 0.1e-3);

  // In truth, each frame lies within half a period of its set's instant.
  int frames_in_sets = 0;
  for (const Collected& c : sets) {
    const double instant_s = HostSeconds(c.set.time) - latency_s;
    for (const CameraSlot& slot : c.set.cameras) {
      if (!slot.present) continue;
      ++frames_in_sets;
      EXPECT_LE(std::abs(TruthOf(truth, slot).exposure_start_host_s - instant_s),
                0.5 * period_s + 0.2e-3);
    }
  }
  // Rate differences make a camera skip or double an instant now and then;
  // almost every frame still lands in a set.
  EXPECT_GT(frames_in_sets, 0.99 * static_cast<double>(plan.frames.size()));

  const SyncStats stats = sync.Stats();
  double max_drift_error_ppm = 0.0;
  for (int c = 0; c < 6; ++c) {
    const CameraSyncStats& s = stats.cameras[c];
    EXPECT_TRUE(s.drift_fitted);
    EXPECT_EQ(s.clock_jumps, 0);
    EXPECT_EQ(s.dropped, 0);
    std::printf("camera %d: drift %+.2f ppm (truth %+.2f)\n", c, s.drift_ppm,
                plan.clocks[c].drift_ppm);
    max_drift_error_ppm =
        std::max(max_drift_error_ppm, std::abs(s.drift_ppm - plan.clocks[c].drift_ppm));
    // Offsets agree with truth up to the common latency (times 1 + drift).
    EXPECT_NEAR(s.offset_s - stats.cameras[0].offset_s,
                plan.clocks[c].offset_s - plan.clocks[0].offset_s, 0.2e-3)
        << c;
    EXPECT_GT(s.mean_abs_skew_s, 0.0);
    EXPECT_LE(s.max_abs_skew_s, 0.5 * period_s + 1e-9);
  }
  std::printf("free-running drift error: max %.2f ppm\n", max_drift_error_ppm);
  EXPECT_LT(max_drift_error_ppm, 3.0);
  std::printf("%s\n", stats.Summary().c_str());
}

// Free-running set instants are the rows of the take's output, which is
// written at the nominal rate: they stay on that rate's grid of the host
// clock even when the whole rig runs off it (here 300 ppm fast, each camera
// up to 100 ppm more), the rate difference showing as skew instead.
TEST(SynchronizerTest, FreeRunningSetsKeepTheNominalRateOnTheHostClock) {
  TimingOptions timing;
  timing.sync = simulators::SyncMode::kFreeRunning;
  timing.frame_rate_hz = 120.0 * (1.0 + 300e-6);
  timing.seed = 11;
  Result<TimingPlan> planned = simulators::PlanTiming(6, 30.0, timing);
  ASSERT_TRUE(planned.ok()) << planned.status();
  const TruthMap truth = Truth(planned->frames);
  FrameSetSynchronizer sync = MakeSync(Options(SyncMode::kFreeRunning, 6));
  const std::vector<Collected> sets = Drive(sync, planned->frames);
  ASSERT_GT(sets.size(), 3000u);
  const double period_s = 1.0 / 120.0;
  const double first_s = HostSeconds(sets.front().set.time);
  double max_grid_error_s = 0.0;
  std::vector<double> errors_s;  // set time + skew - exposure start: the latency
  int frames_in_sets = 0;
  for (const Collected& c : sets) {
    const double t_s = HostSeconds(c.set.time);
    const double k = std::round((t_s - first_s) / period_s);
    max_grid_error_s = std::max(max_grid_error_s, std::abs(t_s - first_s - k * period_s));
    for (const CameraSlot& slot : c.set.cameras) {
      if (!slot.present) continue;
      ++frames_in_sets;
      EXPECT_LE(std::abs(slot.skew_s), 0.5 * period_s + 1e-9);
      if (t_s - first_s > 15.0) {  // once the drift is fitted
        errors_s.push_back(t_s + slot.skew_s - TruthOf(truth, slot).exposure_start_host_s);
      }
    }
  }
  // Set instants one nominal period apart (to the host clock's nanoseconds);
  // a grid at the rig's cadence would be 9 ms off by the end.
  EXPECT_LT(max_grid_error_s, 1e-8);
  const double span_s = HostSeconds(sets.back().set.time) - first_s;
  EXPECT_NEAR(span_s / period_s, static_cast<double>(sets.size() - 1), 1.0);
  // Skews still place every frame's exposure: set time + skew is its
  // exposure start plus one common latency.
  ASSERT_GT(errors_s.size(), 1000u);
  const auto [lo, hi] = std::minmax_element(errors_s.begin(), errors_s.end());
  EXPECT_LT(*hi - *lo, 0.2e-3) << ::testing::Message() << "latency " << *lo << " to " << *hi;
  EXPECT_GT(frames_in_sets, 0.99 * static_cast<double>(planned->frames.size()));
}

TEST(SynchronizerTest, DeadCameraDoesNotBlockTheOthers) {
  for (SyncMode mode : {SyncMode::kHardwareTrigger, SyncMode::kFreeRunning}) {
    SCOPED_TRACE(mode == SyncMode::kHardwareTrigger ? "hardware" : "free-running");
    const bool hardware = mode == SyncMode::kHardwareTrigger;
    TimingPlan plan =
        Plan(hardware ? simulators::SyncMode::kHardwareTrigger : simulators::SyncMode::kFreeRunning,
             6, 4.0);
    const double death_s = 1.5;
    std::vector<SimulatedFrameTiming> frames;
    for (const SimulatedFrameTiming& f : plan.frames) {
      if (f.camera == 2 && f.exposure_start_host_s >= death_s) continue;
      frames.push_back(f);
    }
    const TruthMap truth = Truth(frames);
    const SynchronizerOptions options = Options(mode, 6);
    FrameSetSynchronizer sync = MakeSync(options);
    const std::vector<Collected> sets = Drive(sync, frames);
    if (hardware) {
      CheckOneTriggerPerSet(sets, truth);
      EXPECT_EQ(sets.size(), 480u);
    }
    int after_death = 0;
    const double wait_s = options.set_timeout_s + (hardware ? 0.0 : 0.5 / 120.0);
    for (const Collected& c : sets) {
      double first_exposure_s = 1e9, last_arrival_s = 0.0;
      for (const CameraSlot& slot : c.set.cameras) {
        if (!slot.present) continue;
        first_exposure_s = std::min(first_exposure_s, TruthOf(truth, slot).exposure_start_host_s);
        last_arrival_s = std::max(last_arrival_s, TruthOf(truth, slot).arrival_host_s);
      }
      if (first_exposure_s < death_s + 0.02 || c.popped_at_s >= 3.99) continue;
      ++after_death;
      EXPECT_TRUE(c.set.partial());
      EXPECT_FALSE(c.set.cameras[2].present);
      // Completed within the timeout (plus one frame interval of polling)
      // of the last frame that came.
      EXPECT_LE(c.popped_at_s - last_arrival_s, wait_s + 1.0 / 120.0) << c.set.index;
    }
    EXPECT_GT(after_death, 250);
    const SyncStats stats = sync.Stats();
    EXPECT_TRUE(stats.cameras[2].stalled);
    EXPECT_FALSE(stats.cameras[1].stalled);
    EXPECT_GE(stats.cameras[2].sets_missed, after_death);
    for (int c = 0; c < 6; ++c) {
      if (c != 2) {
        EXPECT_GT(stats.cameras[c].frames_in_sets, 470) << c;
      }
    }
  }
}

TEST(SynchronizerTest, OutOfOrderAndRepeatedSequencesAreRejectedAndCounted) {
  TimingPlan plan = Plan(simulators::SyncMode::kHardwareTrigger, 6, 3.0);
  std::vector<SimulatedFrameTiming> frames;
  int repeats = 0, swaps = 0;
  for (std::size_t i = 0; i < plan.frames.size(); ++i) {
    const SimulatedFrameTiming& f = plan.frames[i];
    frames.push_back(f);
    if (f.camera == 1 && f.sequence % 50 == 10) {
      frames.push_back(f);  // delivered twice
      ++repeats;
    }
  }
  // Camera 3 delivers some frames after their successor (seq k after k+1).
  std::vector<std::size_t> camera3;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].camera == 3) camera3.push_back(i);
  }
  std::vector<std::int64_t> swapped;
  for (std::size_t j = 20; j + 1 < camera3.size(); j += 37) {
    frames[camera3[j]].arrival_host_s = frames[camera3[j + 1]].arrival_host_s + 1e-6;
    swapped.push_back(frames[camera3[j]].sequence);
    ++swaps;
  }
  std::stable_sort(frames.begin(), frames.end(),
                   [](const SimulatedFrameTiming& a, const SimulatedFrameTiming& b) {
                     return a.arrival_host_s < b.arrival_host_s;
                   });
  // Camera 5 restarts its counter at 0 after 2 s.
  for (SimulatedFrameTiming& f : frames) {
    if (f.camera == 5 && f.exposure_start_host_s < 2.0) f.sequence += 10000;
  }
  const TruthMap truth = Truth(frames);
  FrameSetSynchronizer sync = MakeSync(Options(SyncMode::kHardwareTrigger, 6));
  const std::vector<Collected> sets = Drive(sync, frames);
  std::vector<std::int64_t> triggers;
  for (const Collected& c : sets) {
    const SimulatedFrameTiming* first = nullptr;
    for (const CameraSlot& slot : c.set.cameras) {
      if (!slot.present) continue;
      const SimulatedFrameTiming& t = TruthOf(truth, slot);
      if (first == nullptr) first = &t;
      EXPECT_EQ(t.exposure_start_host_s, first->exposure_start_host_s);
    }
    triggers.push_back(std::llround(first->exposure_start_host_s * 120.0));
  }
  const SyncStats stats = sync.Stats();
  ASSERT_EQ(sets.size(), 360u);
  EXPECT_EQ(stats.cameras[1].repeated, repeats);
  EXPECT_EQ(stats.cameras[1].out_of_order, 0);
  EXPECT_EQ(stats.cameras[1].dropped, 0);
  EXPECT_EQ(stats.cameras[3].out_of_order, swaps);
  EXPECT_EQ(stats.cameras[3].dropped, swaps);  // the rejected frames leave gaps
  EXPECT_EQ(stats.cameras[5].restarts, 1);
  for (std::int64_t k : swapped) {
    EXPECT_FALSE(sets[static_cast<std::size_t>(k)].set.cameras[3].present) << k;
    EXPECT_EQ(triggers[static_cast<std::size_t>(k)], k);
  }
  // After its restart, camera 5 is back in the sets.
  for (std::size_t i = 260; i < sets.size(); ++i) {
    EXPECT_TRUE(sets[i].set.cameras[5].present) << i;
  }
}

TEST(SynchronizerTest, ClockJumpIsDetectedAndSetsRecover) {
  for (SyncMode mode : {SyncMode::kFreeRunning, SyncMode::kHardwareTrigger}) {
    SCOPED_TRACE(mode == SyncMode::kHardwareTrigger ? "hardware" : "free-running");
    const bool hardware = mode == SyncMode::kHardwareTrigger;
    TimingPlan plan =
        Plan(hardware ? simulators::SyncMode::kHardwareTrigger : simulators::SyncMode::kFreeRunning,
             6, 20.0);
    const double jump_at_s = 10.0;
    for (SimulatedFrameTiming& f : plan.frames) {
      if (f.camera == 3 && f.exposure_start_host_s >= jump_at_s) {
        f.exposure_start_sensor += std::chrono::seconds(1);
      }
    }
    const TruthMap truth = Truth(plan.frames);
    FrameSetSynchronizer sync = MakeSync(Options(mode, 6));
    const std::vector<Collected> sets = Drive(sync, plan.frames);
    const SyncStats stats = sync.Stats();
    for (int c = 0; c < 6; ++c) EXPECT_EQ(stats.cameras[c].clock_jumps, c == 3 ? 1 : 0) << c;
    if (hardware) {
      CheckOneTriggerPerSet(sets, truth);
      EXPECT_EQ(stats.partial_sets, 0);
      continue;
    }
    // Latency constant from the cameras that did not jump, before the jump.
    std::vector<double> reference_s;
    for (const Collected& c : sets) {
      const double t = HostSeconds(c.set.time);
      if (t < 5.0 || t > jump_at_s) continue;
      for (const CameraSlot& slot : c.set.cameras) {
        if (!slot.present || slot.detections.camera == 3) continue;
        reference_s.push_back(t + slot.skew_s - TruthOf(truth, slot).exposure_start_host_s);
      }
    }
    std::nth_element(reference_s.begin(), reference_s.begin() + reference_s.size() / 2,
                     reference_s.end());
    const double latency_s = reference_s[reference_s.size() / 2];
    int with_camera3 = 0, after = 0;
    double max_error_s = 0.0;
    for (const Collected& c : sets) {
      const double t = HostSeconds(c.set.time);
      if (t < jump_at_s + 3.0) continue;
      ++after;
      const CameraSlot& slot = c.set.cameras[3];
      if (!slot.present) continue;
      ++with_camera3;
      max_error_s = std::max(max_error_s, std::abs(t + slot.skew_s - latency_s -
                                                   TruthOf(truth, slot).exposure_start_host_s));
    }
    std::printf("after clock jump: camera 3 in %d of %d sets, mapped error max %.1f us\n",
                with_camera3, after, 1e6 * max_error_s);
    EXPECT_GT(with_camera3, 0.98 * after);
    EXPECT_LT(max_error_s, 0.3e-3);
  }
}

TEST(SynchronizerTest, MovePushHandsBlobsOverAndRecyclesStorage) {
  FrameSetSynchronizer sync = MakeSync(Options(SyncMode::kHardwareTrigger, 2));
  FrameDetections frame;
  FrameSet out;
  int sets = 0;
  for (int k = 0; k < 50; ++k) {
    for (int c = 0; c < 2; ++c) {
      frame.camera = c;
      frame.sequence = k + 100 * c;
      frame.exposure_start =
          SensorTime(std::chrono::nanoseconds(8'333'333LL * k + 5'000'000'000LL * c));
      frame.arrival = ToHostTime(1.0 + k / 120.0 + 0.004 + 0.0001 * c);
      frame.blobs.clear();
      Blob blob;
      blob.area_px = static_cast<float>(k);
      frame.blobs.push_back(blob);
      if (c == 0) {
        EXPECT_EQ(sync.Push(std::move(frame)), PushOutcome::kAccepted);
        EXPECT_TRUE(frame.blobs.empty());
      } else {
        const FrameDetections copy = frame;
        EXPECT_EQ(sync.Push(copy), PushOutcome::kAccepted);
        EXPECT_EQ(copy.blobs.size(), 1u);
      }
    }
    while (sync.PopReady(frame.arrival, out)) {
      ++sets;
      ASSERT_FALSE(out.partial());
      for (const CameraSlot& slot : out.cameras) {
        ASSERT_EQ(slot.detections.blobs.size(), 1u);
        EXPECT_EQ(slot.detections.blobs[0].area_px, static_cast<float>(out.index));
      }
    }
  }
  EXPECT_EQ(sets, 50);
  frame.camera = 2;
  EXPECT_EQ(sync.Push(frame), PushOutcome::kInvalidCamera);
  frame.camera = 0;
  frame.sequence = 49;
  EXPECT_EQ(sync.Push(frame), PushOutcome::kRepeated);
  EXPECT_EQ(sync.Stats().invalid_camera_frames, 1);
}

TEST(SynchronizerTest, BadOptionsAreRejectedNamingTheField) {
  const std::vector<std::pair<const char*, std::function<void(SynchronizerOptions&)>>> cases = {
      {"num_cameras", [](SynchronizerOptions& o) { o.num_cameras = 0; }},
      {"frame_rate_hz", [](SynchronizerOptions& o) { o.frame_rate_hz = 0.0; }},
      {"frame_rate_hz", [](SynchronizerOptions& o) { o.frame_rate_hz = std::nan(""); }},
      {"set_timeout_s", [](SynchronizerOptions& o) { o.set_timeout_s = -0.001; }},
      {"clock_fit_window_s", [](SynchronizerOptions& o) { o.clock_fit_window_s = 0.01; }},
      {"min_drift_fit_span_s", [](SynchronizerOptions& o) { o.min_drift_fit_span_s = 100.0; }},
      {"envelope_fraction", [](SynchronizerOptions& o) { o.envelope_fraction = 0.0; }},
      {"envelope_fraction", [](SynchronizerOptions& o) { o.envelope_fraction = 1.5; }},
      {"clock_jump_gate_s", [](SynchronizerOptions& o) { o.clock_jump_gate_s = 0.0; }},
      {"min_latency_s", [](SynchronizerOptions& o) { o.min_latency_s = -1.0; }},
      {"stall_after_missed_sets", [](SynchronizerOptions& o) { o.stall_after_missed_sets = 0; }},
      {"max_uncollected_sets", [](SynchronizerOptions& o) { o.max_uncollected_sets = 0; }},
      {"skew_history_sets", [](SynchronizerOptions& o) { o.skew_history_sets = 0; }},
  };
  const SynchronizerOptions good = Options(SyncMode::kFreeRunning, 6);
  EXPECT_TRUE(ValidateSynchronizerOptions(good).ok());
  for (const auto& [field, mutate] : cases) {
    SynchronizerOptions o = good;
    mutate(o);
    Result<FrameSetSynchronizer> sync = FrameSetSynchronizer::Create(o);
    ASSERT_FALSE(sync.ok()) << field;
    EXPECT_EQ(sync.status().code(), ErrorCode::kInvalidArgument);
    EXPECT_THAT(sync.status().message(), HasSubstr(field));
  }
}

}  // namespace
}  // namespace mocap::capture
