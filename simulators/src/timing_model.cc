#include "mocap/simulators/timing_model.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace mocap::simulators {

Result<TimingPlan> PlanTiming(int num_cameras, double duration_s, const TimingOptions& o) {
  if (num_cameras < 1) return InvalidArgumentError("timing: need at least one camera");
  if (!(duration_s >= 0.0) || !(o.frame_rate_hz > 0.0) || !(o.exposure_us >= 0.0) ||
      !(o.exposure_us * 1e-6 < 1.0 / o.frame_rate_hz) || !(o.drop_probability >= 0.0) ||
      !(o.drop_probability <= 1.0) || !(o.delivery_latency_s >= 0.0) ||
      !(o.delivery_jitter_s >= 0.0) || !(o.clock_drift_max_ppm >= 0.0) ||
      !(o.rate_error_max_ppm >= 0.0) || !(o.clock_offset_max_s >= 0.0)) {
    return InvalidArgumentError(
        "timing: rates, durations and probabilities must be non-negative, the exposure shorter "
        "than the frame period");
  }
  if (duration_s * o.frame_rate_hz * num_cameras > 1e8) {
    return InvalidArgumentError("timing: more than 1e8 frames requested");
  }
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> zero_one(0.0, 1.0);
  std::normal_distribution<double> jitter(0.0, 1.0);
  TimingPlan plan;
  const double period = 1.0 / o.frame_rate_hz;
  for (int c = 0; c < num_cameras; ++c) {
    CameraClock clock;
    clock.offset_s = o.clock_offset_max_s * unit(rng);
    clock.drift_ppm = o.clock_drift_max_ppm * unit(rng);
    if (o.sync == SyncMode::kHardwareTrigger) {
      clock.rate_hz = o.frame_rate_hz;  // the trigger paces every camera
      clock.phase_s = 0.0;
    } else {
      clock.rate_hz = o.frame_rate_hz * (1.0 + 1e-6 * o.rate_error_max_ppm * unit(rng));
      clock.phase_s = period * zero_one(rng);
    }
    plan.clocks.push_back(clock);
  }
  for (int c = 0; c < num_cameras; ++c) {
    const CameraClock& clock = plan.clocks[c];
    for (std::int64_t s = 0;; ++s) {
      const double start = clock.phase_s + static_cast<double>(s) / clock.rate_hz;
      if (start >= duration_s) break;
      if (zero_one(rng) < o.drop_probability) {
        ++plan.dropped;
        continue;
      }
      SimulatedFrameTiming f;
      f.camera = c;
      f.sequence = s;
      f.exposure_start_host_s = start;
      const double sensor_s = clock.offset_s + start * (1.0 + 1e-6 * clock.drift_ppm);
      f.exposure_start_sensor =
          SensorTime(std::chrono::nanoseconds(static_cast<std::int64_t>(std::llround(sensor_s * 1e9))));
      const double latency = std::max(0.0, o.delivery_latency_s + o.delivery_jitter_s * jitter(rng));
      f.arrival_host_s = start + o.exposure_us * 1e-6 + latency;
      plan.frames.push_back(f);
    }
  }
  std::stable_sort(plan.frames.begin(), plan.frames.end(),
                   [](const SimulatedFrameTiming& a, const SimulatedFrameTiming& b) {
                     return a.arrival_host_s < b.arrival_host_s;
                   });
  return plan;
}

}  // namespace mocap::simulators
