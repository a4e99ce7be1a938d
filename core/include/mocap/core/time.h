// Time types. Durations are std::chrono; instants name their clock, because
// a camera's sensor clock and the host's monotonic clock are different clocks
// that later stages must map onto each other explicitly.
#pragma once

#include <chrono>
#include <cstdint>

namespace mocap {

// Floating-point seconds, for motion sample times and frame periods.
using Seconds = std::chrono::duration<double>;

// The host's monotonic clock (arrival times, timeouts).
using HostClock = std::chrono::steady_clock;
using HostTime = HostClock::time_point;

// A camera's own clock, as its driver reports exposure timestamps. Each camera
// has its own epoch and rate; only differences within one camera are
// meaningful until the synchroniser has estimated offset and drift.
struct SensorClock {
  using rep = std::int64_t;
  using period = std::nano;
  using duration = std::chrono::nanoseconds;
  using time_point = std::chrono::time_point<SensorClock>;
  static constexpr bool is_steady = true;
};
using SensorTime = SensorClock::time_point;

// Time of sample `frame_index` of a recording that starts at 0 s.
inline Seconds SampleTime(std::int64_t frame_index, double frame_rate_hz) {
  return Seconds(static_cast<double>(frame_index) / frame_rate_hz);
}

}  // namespace mocap
