// When each simulated camera exposes and what its driver reports: sequence
// numbers, sensor timestamps on the camera's own clock (offset and drift from
// the host's), dropped frames and delivery jitter. Hardware-triggered rigs
// expose together; free-running cameras each run at their own phase and a
// slightly different rate.
#pragma once

#include <cstdint>
#include <vector>

#include "mocap/capture/detection.h"
#include "mocap/core/status.h"
#include "mocap/core/time.h"

namespace mocap::simulators {

// The capture module's sync modes: what the simulated rig does is what the
// synchroniser is told.
using capture::SyncMode;

struct TimingOptions {
  SyncMode sync = SyncMode::kHardwareTrigger;
  double frame_rate_hz = 120.0;        // nominal rate (trigger rate)
  double exposure_us = 500.0;          // exposure time
  double clock_offset_max_s = 10.0;    // |sensor clock epoch - host epoch| up to this
  double clock_drift_max_ppm = 50.0;   // |sensor clock rate error| up to this
  double rate_error_max_ppm = 100.0;   // free-running: |actual rate - nominal| / nominal
  double drop_probability = 0.0;       // per frame, independent
  double delivery_latency_s = 0.004;   // exposure end to host arrival, mean
  double delivery_jitter_s = 0.0005;   // standard deviation of that latency
  std::uint32_t seed = 1;
};

struct CameraClock {
  double offset_s = 0.0;     // sensor time at host time 0
  double drift_ppm = 0.0;    // sensor seconds per host second = 1 + drift_ppm 1e-6
  double rate_hz = 0.0;      // actual frame rate of this camera
  double phase_s = 0.0;      // host time of its first exposure start
};

// One frame as a driver reports it.
struct SimulatedFrameTiming {
  int camera = 0;
  std::int64_t sequence = 0;           // counts every exposure, dropped or not
  double exposure_start_host_s = 0.0;  // truth, host clock
  SensorTime exposure_start_sensor;    // what the camera stamps
  double arrival_host_s = 0.0;         // when the host gets it
};

// Plans `num_cameras` cameras over [0, duration_s) host seconds. Frames the
// model drops are absent from the result (their sequence numbers are
// skipped), so a consumer sees gaps as a real driver does. Deterministic for
// a given seed. Sorted by arrival time.
struct TimingPlan {
  std::vector<CameraClock> clocks;
  std::vector<SimulatedFrameTiming> frames;
  std::int64_t dropped = 0;
};
Result<TimingPlan> PlanTiming(int num_cameras, double duration_s, const TimingOptions& options);

}  // namespace mocap::simulators
