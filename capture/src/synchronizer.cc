#include "mocap/capture/synchronizer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <utility>

#include "mocap/core/text.h"

namespace mocap::capture {
namespace {

// A fit with this many points is trusted enough to gate arrivals against.
constexpr int kMinPointsForGate = 16;
// Consecutive frames that confirm a suspicion, so that one unlucky arrival
// (jitter well below the envelope) or one bad frame does not reset a camera.
constexpr int kJumpConfirmFrames = 3;
constexpr int kRealignConfirmFrames = 3;
// A rising run of sequences below the last accepted one: the counter restarted
// (camera re-opened) rather than a few frames coming out of order.
constexpr int kRestartConfirmFrames = 8;
// Sensor frame period tracking: smoothing, steps before it counts as learned,
// and the relative rate tolerance before and after (sensor periods are
// crystal-exact, so after learning only the jump gate matters).
constexpr double kPeriodSmoothing = 1.0 / 64.0;
constexpr int kPeriodLearnSteps = 64;
constexpr double kRateToleranceLearning = 0.05;
constexpr double kRateToleranceLearned = 1e-6;
// Trimmed least-squares passes toward the lower envelope.
constexpr int kEnvelopeIterations = 2;
// Refit when the window has grown or turned over by this fraction.
constexpr int kRefitDivisor = 32;
constexpr std::int64_t kNoKey = std::numeric_limits<std::int64_t>::min();

bool Finite(double v) { return std::isfinite(v); }

Status BadOption(const char* field, const char* requirement, double value) {
  return InvalidArgumentError(std::string("synchronizer options: ") + field + " " + requirement +
                              ", got " + text::FormatSignificant(value, 6));
}

// Host arrival time as a function of sensor exposure time for one camera,
// fitted to the lower envelope of the points in a sliding window: arrival is
// exposure plus latency plus non-negative jitter, so the lowest-latency
// points follow the clock mapping and the rest only add noise. Least squares
// is repeated on the points whose residual is within the lowest
// `fraction` (a trimmed fit toward a low quantile of latency), which is far
// less noisy than the extreme minima a convex hull rests on.
class ClockFit {
 public:
  void Init(int capacity, double window_s, double min_slope_span_s, double fraction) {
    points_.assign(static_cast<std::size_t>(capacity), Point{});
    scratch_.assign(static_cast<std::size_t>(capacity), 0.0);
    window_s_ = window_s;
    min_slope_span_s_ = min_slope_span_s;
    fraction_ = fraction;
    Reset();
  }

  void Reset() {
    head_ = 0;
    count_ = 0;
    added_since_fit_ = 0;
    a_ = 0.0;
    m_ = 0.0;
    x0_ = 0.0;
    slope_fitted_ = false;
  }

  int size() const { return count_; }
  bool slope_fitted() const { return slope_fitted_; }
  // Host seconds per sensor second.
  double slope() const { return 1.0 + m_; }

  void Add(std::int64_t sensor_ns, double host_s) {
    if (count_ == 0) {
      ref_sensor_ns_ = sensor_ns;
      ref_host_s_ = host_s;
    }
    const double x = 1e-9 * static_cast<double>(sensor_ns - ref_sensor_ns_);
    // y is the deviation from slope 1, so sums stay small and well conditioned.
    const Point p{x, host_s - ref_host_s_ - x};
    const int capacity = static_cast<int>(points_.size());
    if (count_ == capacity) {
      head_ = (head_ + 1) % capacity;
      --count_;
    }
    points_[static_cast<std::size_t>((head_ + count_) % capacity)] = p;
    ++count_;
    while (count_ > 2 && x - At(0).x > window_s_) {
      head_ = (head_ + 1) % capacity;
      --count_;
    }
    if (++added_since_fit_ >= std::max(1, count_ / kRefitDivisor)) Refit();
  }

  // The envelope's host time (seconds, same origin as Add's) for a sensor time.
  double Map(std::int64_t sensor_ns) const {
    const double x = 1e-9 * static_cast<double>(sensor_ns - ref_sensor_ns_);
    return ref_host_s_ + x + a_ + m_ * (x - x0_);
  }

  // Inverse of Map, in sensor seconds.
  double SensorAt(double host_s) const {
    const double x = (host_s - ref_host_s_ - a_ + m_ * x0_) / (1.0 + m_);
    return 1e-9 * static_cast<double>(ref_sensor_ns_) + x;
  }

 private:
  struct Point {
    double x = 0.0;  // sensor seconds since the reference point
    double y = 0.0;  // host seconds since the reference, minus x
  };

  const Point& At(int i) const {
    return points_[static_cast<std::size_t>((head_ + i) % static_cast<int>(points_.size()))];
  }

  // Least squares of y on x over the points whose residual under the
  // current fit is at most `threshold`; the slope stays 0 when not fitted.
  void Solve(double threshold, bool fit_slope) {
    const double a = a_, m = m_;
    double n = 0.0, sx = 0.0, sy = 0.0;
    for (int i = 0; i < count_; ++i) {
      const Point& p = At(i);
      const double x = p.x - x0_;
      if (p.y - a - m * x > threshold) continue;
      n += 1.0;
      sx += x;
      sy += p.y;
    }
    if (n == 0.0) return;
    const double mx = sx / n, my = sy / n;
    double sxx = 0.0, sxy = 0.0;
    if (fit_slope) {
      for (int i = 0; i < count_; ++i) {
        const Point& p = At(i);
        const double x = p.x - x0_;
        if (p.y - a - m * x > threshold) continue;
        sxx += (x - mx) * (x - mx);
        sxy += (x - mx) * (p.y - my);
      }
    }
    m_ = (fit_slope && sxx > 0.0) ? sxy / sxx : 0.0;
    a_ = my - m_ * mx;
  }

  void Refit() {
    added_since_fit_ = 0;
    const double new_x0 = At(0).x;
    // Keep the current line while moving its origin to the oldest point.
    a_ += m_ * (new_x0 - x0_);
    x0_ = new_x0;
    const bool fit_slope = count_ >= 3 && At(count_ - 1).x - At(0).x >= min_slope_span_s_;
    if (!fit_slope) m_ = 0.0;
    Solve(std::numeric_limits<double>::infinity(), fit_slope);
    const int keep = std::min(
        count_, std::max(fit_slope ? 3 : 1,
                         static_cast<int>(std::ceil(fraction_ * static_cast<double>(count_)))));
    for (int iteration = 0; iteration < kEnvelopeIterations; ++iteration) {
      for (int i = 0; i < count_; ++i) {
        const Point& p = At(i);
        scratch_[static_cast<std::size_t>(i)] = p.y - a_ - m_ * (p.x - x0_);
      }
      std::nth_element(scratch_.begin(), scratch_.begin() + (keep - 1), scratch_.begin() + count_);
      Solve(scratch_[static_cast<std::size_t>(keep - 1)], fit_slope);
    }
    slope_fitted_ = fit_slope;
  }

  std::vector<Point> points_;  // ring buffer, oldest at head_
  std::vector<double> scratch_;
  int head_ = 0;
  int count_ = 0;
  int added_since_fit_ = 0;
  double window_s_ = 0.0;
  double min_slope_span_s_ = 0.0;
  double fraction_ = 1.0;
  std::int64_t ref_sensor_ns_ = 0;
  double ref_host_s_ = 0.0;
  // y = a_ + m_ * (x - x0_)
  double a_ = 0.0;
  double m_ = 0.0;
  double x0_ = 0.0;
  bool slope_fitted_ = false;
};

struct CameraState {
  ClockFit fit;
  bool has_last = false;
  std::int64_t last_sequence = 0;
  std::int64_t last_sensor_ns = 0;
  double period_sensor_s = 0.0;  // sensor seconds per sequence step
  int period_steps = 0;
  bool aligned = false;         // hardware: seq_offset valid
  std::int64_t seq_offset = 0;  // hardware: trigger key = sequence - seq_offset
  std::int64_t last_key = kNoKey;
  int early_run = 0;
  int misaligned_run = 0;
  int backward_run = 0;
  std::int64_t backward_last_sequence = 0;
  int missed_run = 0;
  std::vector<double> skew_history_s;  // ring of |skew|
  int skew_next = 0;
  int skew_count = 0;
  CameraSyncStats stats;
};

// Instants of set k: anchor_s + (k - anchor_key) * period_s, host seconds.
struct Grid {
  bool started = false;
  std::int64_t anchor_key = 0;
  double anchor_s = 0.0;
  double period_s = 0.0;
  std::int64_t KeyOf(double t_s) const {
    return anchor_key + std::llround((t_s - anchor_s) / period_s);
  }
  double TimeOf(std::int64_t key) const {
    return anchor_s + static_cast<double>(key - anchor_key) * period_s;
  }
};

struct PendingSet {
  std::int64_t key = kNoKey;
  double time_s = 0.0;      // grid instant, envelope host seconds
  double deadline_s = 0.0;  // completes without missing cameras after this
  int present = 0;
  FrameSet set;
  std::vector<double> mapped_s;  // per camera: envelope host seconds
};

}  // namespace

Status ValidateSynchronizerOptions(const SynchronizerOptions& o) {
  if (o.num_cameras < 1 || o.num_cameras > 4096) {
    return BadOption("num_cameras", "must be in [1, 4096]", o.num_cameras);
  }
  if (!Finite(o.frame_rate_hz) || !(o.frame_rate_hz > 0.0) || o.frame_rate_hz > 1e5) {
    return BadOption("frame_rate_hz", "must be in (0, 1e5]", o.frame_rate_hz);
  }
  if (!Finite(o.set_timeout_s) || !(o.set_timeout_s >= 0.0) || o.set_timeout_s > 60.0) {
    return BadOption("set_timeout_s", "must be in [0, 60]", o.set_timeout_s);
  }
  const double period_s = 1.0 / o.frame_rate_hz;
  if (!Finite(o.clock_fit_window_s) || !(o.clock_fit_window_s >= 4.0 * period_s)) {
    return BadOption("clock_fit_window_s", "must be at least 4 frame periods",
                     o.clock_fit_window_s);
  }
  if (o.clock_fit_window_s * o.frame_rate_hz > 1e6) {
    return BadOption("clock_fit_window_s", "must hold at most 1e6 frames at frame_rate_hz",
                     o.clock_fit_window_s);
  }
  if (!Finite(o.min_drift_fit_span_s) || !(o.min_drift_fit_span_s >= 0.0) ||
      o.min_drift_fit_span_s > o.clock_fit_window_s) {
    return BadOption("min_drift_fit_span_s", "must be in [0, clock_fit_window_s]",
                     o.min_drift_fit_span_s);
  }
  if (!Finite(o.envelope_fraction) || !(o.envelope_fraction > 0.0) || o.envelope_fraction > 1.0) {
    return BadOption("envelope_fraction", "must be in (0, 1]", o.envelope_fraction);
  }
  if (!Finite(o.clock_jump_gate_s) || !(o.clock_jump_gate_s > 0.0)) {
    return BadOption("clock_jump_gate_s", "must be positive", o.clock_jump_gate_s);
  }
  if (!Finite(o.min_latency_s) || !(o.min_latency_s >= 0.0)) {
    return BadOption("min_latency_s", "must be non-negative", o.min_latency_s);
  }
  if (o.stall_after_missed_sets < 1) {
    return BadOption("stall_after_missed_sets", "must be at least 1", o.stall_after_missed_sets);
  }
  if (o.max_uncollected_sets < 1 || o.max_uncollected_sets > 1 << 16) {
    return BadOption("max_uncollected_sets", "must be in [1, 65536]", o.max_uncollected_sets);
  }
  if (o.skew_history_sets < 1 || o.skew_history_sets > 1 << 20) {
    return BadOption("skew_history_sets", "must be in [1, 1048576]", o.skew_history_sets);
  }
  return Status::Ok();
}

struct FrameSetSynchronizer::Impl {
  SynchronizerOptions options;
  double nominal_period_s = 0.0;
  double wait_s = 0.0;  // deadline past a set's instant
  std::vector<CameraState> cameras;
  std::vector<PendingSet> ring;  // set `key` lives at ring[key mod size]
  Grid grid;
  bool have_epoch = false;
  HostTime epoch;             // host seconds below are relative to this
  std::int64_t base_key = 0;  // oldest set not yet handed out
  std::int64_t max_key = -1;  // newest set initialised
  std::int64_t flush_until_key = kNoKey;
  std::int64_t next_index = 0;
  SyncStats counters;  // without per-camera entries

  explicit Impl(const SynchronizerOptions& o) : options(o) {
    const int n = o.num_cameras;
    nominal_period_s = 1.0 / o.frame_rate_hz;
    const bool free_running = o.mode == SyncMode::kFreeRunning;
    wait_s = o.set_timeout_s + (free_running ? 0.5 * nominal_period_s : 0.0);
    const int capacity =
        static_cast<int>(std::ceil(o.clock_fit_window_s * o.frame_rate_hz * 1.25)) + 8;
    cameras.resize(static_cast<std::size_t>(n));
    for (CameraState& cam : cameras) {
      cam.fit.Init(capacity, o.clock_fit_window_s, o.min_drift_fit_span_s, o.envelope_fraction);
      cam.period_sensor_s = nominal_period_s;
      cam.skew_history_s.assign(static_cast<std::size_t>(o.skew_history_sets), 0.0);
    }
    // Open sets span the wait plus a couple of periods of arrival order;
    // completed ones wait for the caller beyond that.
    const int open_sets = static_cast<int>(std::ceil(wait_s / nominal_period_s)) + 4;
    ring.resize(static_cast<std::size_t>(open_sets + o.max_uncollected_sets));
    for (PendingSet& p : ring) {
      p.mapped_s.assign(static_cast<std::size_t>(n), 0.0);
      Clear(p);
    }
    grid.period_s = nominal_period_s;
  }

  double HostS(HostTime t) const { return Seconds(t - epoch).count(); }
  HostTime ToHost(double s) const {
    return epoch + std::chrono::duration_cast<HostClock::duration>(Seconds(s));
  }

  PendingSet& At(std::int64_t key) {
    const auto size = static_cast<std::int64_t>(ring.size());
    return ring[static_cast<std::size_t>(((key % size) + size) % size)];
  }

  void Clear(PendingSet& p) const {
    p.key = kNoKey;
    p.present = 0;
    p.set.cameras.resize(static_cast<std::size_t>(options.num_cameras));
    for (CameraSlot& slot : p.set.cameras) {
      slot.present = false;
      slot.skew_s = 0.0;
      slot.detections.blobs.clear();
    }
  }

  void RestartCamera(CameraState& cam) {
    cam.has_last = false;
    cam.aligned = false;
    cam.fit.Reset();
    cam.early_run = 0;
    cam.misaligned_run = 0;
    cam.backward_run = 0;
    cam.last_key = kNoKey;
  }

  // Makes set `key` open, discarding the oldest sets if the ring is full.
  void EnsureSet(std::int64_t key) {
    if (key <= max_key) return;
    const auto size = static_cast<std::int64_t>(ring.size());
    if (key - base_key >= size) {
      const std::int64_t new_base = key - size + 1;
      for (std::int64_t k = base_key; k < new_base && k <= max_key; ++k) {
        PendingSet& p = At(k);
        if (p.present > 0) ++counters.sets_discarded;
        Clear(p);
      }
      base_key = new_base;
    }
    for (std::int64_t k = std::max(max_key + 1, base_key); k <= key; ++k) {
      PendingSet& p = At(k);
      p.key = k;
      p.time_s = grid.TimeOf(k);
      p.deadline_s = p.time_s + wait_s;
    }
    max_key = key;
  }

  // Every camera has contributed, moved past the set, or is stalled.
  bool AllAccountedFor(const PendingSet& p) const {
    for (std::size_t c = 0; c < cameras.size(); ++c) {
      if (p.set.cameras[c].present) continue;
      const CameraState& cam = cameras[c];
      if (cam.last_key > p.key) continue;
      if (cam.missed_run >= options.stall_after_missed_sets) continue;
      return false;
    }
    return true;
  }

  // Hardware: the grid period from the cameras' own periods on the host
  // clock, so the predicted next trigger follows the trigger's real rate.
  // Free-running sets stay at the nominal rate on the host clock: their
  // instants are the rows of the take's output (written at the nominal rate),
  // so a grid at the rig's mean cadence (tens of ppm off) would put row r
  // milliseconds away from the instant its skews are measured from by the
  // end of a minute-long take. Rate differences still show as skew.
  void UpdateGridPeriod() {
    if (options.mode == SyncMode::kFreeRunning) return;
    double sum = 0.0;
    int n = 0;
    for (const CameraState& cam : cameras) {
      if (!cam.fit.slope_fitted() || cam.period_steps < kPeriodLearnSteps) continue;
      sum += cam.period_sensor_s * cam.fit.slope();
      ++n;
    }
    if (n == 0) return;
    grid.period_s = sum / n;
  }

  void Emit(PendingSet& p, FrameSet& out) {
    const bool hardware = options.mode == SyncMode::kHardwareTrigger;
    double time_s = p.time_s;
    if (hardware) {
      double sum = 0.0;
      for (std::size_t c = 0; c < cameras.size(); ++c) {
        if (p.set.cameras[c].present) sum += p.mapped_s[c];
      }
      time_s = sum / p.present;
    }
    for (std::size_t c = 0; c < cameras.size(); ++c) {
      CameraState& cam = cameras[c];
      if (!p.set.cameras[c].present) {
        ++cam.stats.sets_missed;
        cam.missed_run = std::min(cam.missed_run + 1, options.stall_after_missed_sets);
        continue;
      }
      ++cam.stats.frames_in_sets;
      // Hardware: the clock fits' disagreement on a common exposure.
      const double skew_s = hardware ? p.mapped_s[c] - time_s : p.set.cameras[c].skew_s;
      cam.skew_history_s[static_cast<std::size_t>(cam.skew_next)] = std::abs(skew_s);
      cam.skew_next = (cam.skew_next + 1) % static_cast<int>(cam.skew_history_s.size());
      cam.skew_count = std::min(cam.skew_count + 1, static_cast<int>(cam.skew_history_s.size()));
    }
    ++counters.sets_completed;
    if (p.present < options.num_cameras) ++counters.partial_sets;
    p.set.index = next_index++;
    p.set.time = ToHost(time_s - options.min_latency_s);
    const std::int64_t key = p.key;
    std::swap(out, p.set);
    Clear(p);
    if (hardware) {
      // Follow the trigger: the next sets are predicted from this one.
      grid.anchor_key = key;
      grid.anchor_s = time_s;
    }
    UpdateGridPeriod();
  }

  // Repeated and out-of-order frames (nullopt: go on); a run of backward
  // sequence numbers is a restarted camera.
  std::optional<PushOutcome> CheckSequence(CameraState& cam, const FrameDetections& frame) {
    if (cam.has_last && frame.sequence <= cam.last_sequence) {
      if (frame.sequence == cam.last_sequence) {
        ++cam.stats.repeated;
        return PushOutcome::kRepeated;
      }
      const bool rising = cam.backward_run > 0 && frame.sequence > cam.backward_last_sequence;
      cam.backward_run = rising ? cam.backward_run + 1 : 1;
      cam.backward_last_sequence = frame.sequence;
      if (cam.backward_run < kRestartConfirmFrames) {
        ++cam.stats.out_of_order;
        return PushOutcome::kOutOfOrder;
      }
      ++cam.stats.restarts;
      RestartCamera(cam);
    }
    cam.backward_run = 0;
    return std::nullopt;
  }

  // Adds the frame to the camera's sensor-to-host fit, first resetting the
  // fit when the sensor clock jumped.
  void TrackSensorClock(CameraState& cam, std::int64_t sequence, std::int64_t sensor_ns,
                        double arrival_s) {
    const double gate_s = options.clock_jump_gate_s;
    // A step in the sensor clock shows against the camera's own counter and
    // period far more precisely than against the noisy arrival times.
    bool jumped = false;
    if (cam.has_last) {
      const std::int64_t steps = sequence - cam.last_sequence;
      const double dsensor_s = 1e-9 * static_cast<double>(sensor_ns - cam.last_sensor_ns);
      const double expected_s = static_cast<double>(steps) * cam.period_sensor_s;
      const double tolerance =
          cam.period_steps < kPeriodLearnSteps ? kRateToleranceLearning : kRateToleranceLearned;
      if (std::abs(dsensor_s - expected_s) > gate_s + tolerance * std::abs(expected_s)) {
        jumped = true;
      } else {
        cam.period_sensor_s +=
            kPeriodSmoothing * (dsensor_s / static_cast<double>(steps) - cam.period_sensor_s);
        ++cam.period_steps;
      }
      cam.stats.dropped += steps - 1;
    }
    // A frame cannot arrive before it was exposed: well below the envelope
    // means the mapping no longer holds (a drifting step the counter check
    // missed, or a changed latency).
    // A single early frame is jitter and keeps the current mapping.
    if (!jumped && cam.fit.size() >= kMinPointsForGate) {
      if (arrival_s - cam.fit.Map(sensor_ns) < -gate_s) {
        jumped = ++cam.early_run >= kJumpConfirmFrames;
      } else {
        cam.early_run = 0;
      }
    }
    if (jumped) {
      ++cam.stats.clock_jumps;
      cam.fit.Reset();
      cam.early_run = 0;
    }
    cam.has_last = true;
    cam.last_sequence = sequence;
    cam.last_sensor_ns = sensor_ns;
    cam.fit.Add(sensor_ns, arrival_s);
  }

  // The set the frame belongs to, by its mapped exposure time; nullopt with
  // the outcome in *refused when it is held out or late.
  std::optional<std::int64_t> KeyOfFrame(CameraState& cam, const FrameDetections& frame,
                                         double mapped_s, PushOutcome* refused) {
    if (!grid.started) {
      grid.started = true;
      grid.anchor_key = 0;
      grid.anchor_s = mapped_s;
      base_key = 0;
      max_key = -1;
    }
    std::int64_t key = 0;
    if (options.mode == SyncMode::kHardwareTrigger) {
      // Counters start anywhere: align once by time, then follow the counter,
      // which drops cannot confuse.
      if (!cam.aligned) {
        cam.seq_offset = frame.sequence - grid.KeyOf(mapped_s);
        cam.aligned = true;
        cam.misaligned_run = 0;
      }
      key = frame.sequence - cam.seq_offset;
      if (std::abs(mapped_s - grid.TimeOf(key)) > 0.5 * grid.period_s) {
        if (++cam.misaligned_run < kRealignConfirmFrames) {
          ++cam.stats.held_out;
          *refused = PushOutcome::kHeldOut;
          return std::nullopt;
        }
        key = grid.KeyOf(mapped_s);
        cam.seq_offset = frame.sequence - key;
        ++cam.stats.realignments;
      }
      cam.misaligned_run = 0;
    } else {
      key = grid.KeyOf(mapped_s);
    }
    if (key < base_key) {
      ++cam.stats.late;
      *refused = PushOutcome::kLate;
      return std::nullopt;
    }
    return key;
  }

  // Puts the frame into slot c of set `key`.
  PushOutcome StoreFrame(std::size_t c, std::int64_t key, const FrameDetections& frame,
                         double mapped_s, std::vector<Blob>* movable_blobs) {
    CameraState& cam = cameras[c];
    EnsureSet(key);
    cam.last_key = std::max(cam.last_key, key);
    cam.missed_run = 0;
    PendingSet& p = At(key);
    CameraSlot& slot = p.set.cameras[c];
    const double skew_s = options.mode == SyncMode::kFreeRunning ? mapped_s - p.time_s : 0.0;
    if (slot.present) {
      // Two frames of one camera nearest the same instant (it runs faster than
      // the cadence): keep the nearer.
      ++cam.stats.displaced;
      if (std::abs(skew_s) >= std::abs(slot.skew_s)) return PushOutcome::kDisplaced;
    } else {
      slot.present = true;
      ++p.present;
    }
    slot.skew_s = skew_s;
    p.mapped_s[c] = mapped_s;
    FrameDetections& stored = slot.detections;
    stored.camera = frame.camera;
    stored.sequence = frame.sequence;
    stored.exposure_start = frame.exposure_start;
    stored.arrival = frame.arrival;
    if (movable_blobs != nullptr) {
      std::swap(stored.blobs, *movable_blobs);
      movable_blobs->clear();  // recycled storage for the caller's next frame
    } else {
      stored.blobs.assign(frame.blobs.begin(), frame.blobs.end());
    }
    return PushOutcome::kAccepted;
  }

  // Takes the blobs from `movable_blobs` when given, else copies them.
  PushOutcome Push(const FrameDetections& frame, std::vector<Blob>* movable_blobs) {
    if (frame.camera < 0 || frame.camera >= options.num_cameras) {
      ++counters.invalid_camera_frames;
      return PushOutcome::kInvalidCamera;
    }
    const auto c = static_cast<std::size_t>(frame.camera);
    CameraState& cam = cameras[c];
    ++cam.stats.frames_received;
    if (!have_epoch) {
      epoch = frame.arrival;
      have_epoch = true;
    }
    const double arrival_s = HostS(frame.arrival);
    const std::int64_t sensor_ns = frame.exposure_start.time_since_epoch().count();
    if (const std::optional<PushOutcome> refused = CheckSequence(cam, frame)) return *refused;
    TrackSensorClock(cam, frame.sequence, sensor_ns, arrival_s);
    const double mapped_s = cam.fit.Map(sensor_ns);
    PushOutcome refused = PushOutcome::kAccepted;
    const std::optional<std::int64_t> key = KeyOfFrame(cam, frame, mapped_s, &refused);
    if (!key) return refused;
    return StoreFrame(c, *key, frame, mapped_s, movable_blobs);
  }

  bool PopReady(HostTime now, FrameSet& out) {
    if (!have_epoch) return false;
    const double now_s = HostS(now);
    while (base_key <= max_key) {
      PendingSet& p = At(base_key);
      const bool due = base_key <= flush_until_key || now_s >= p.deadline_s || AllAccountedFor(p);
      if (!due) return false;
      ++base_key;
      if (p.present == 0) {  // no camera exposed for this instant
        Clear(p);
        continue;
      }
      Emit(p, out);
      return true;
    }
    return false;
  }

  SyncStats Stats() const {
    SyncStats s = counters;
    s.cameras.reserve(cameras.size());
    const double epoch_host_s = Seconds(epoch.time_since_epoch()).count();
    for (const CameraState& cam : cameras) {
      CameraSyncStats cs = cam.stats;
      cs.stalled = cam.missed_run >= options.stall_after_missed_sets;
      cs.fit_points = cam.fit.size();
      cs.drift_fitted = cam.fit.slope_fitted();
      if (cam.fit.size() > 0) {
        cs.drift_ppm = (1.0 / cam.fit.slope() - 1.0) * 1e6;
        // Host time zero, as an exposure start, on the envelope's time base.
        cs.offset_s = cam.fit.SensorAt(options.min_latency_s - epoch_host_s);
      }
      double sum = 0.0, max = 0.0;
      for (int i = 0; i < cam.skew_count; ++i) {
        const double v = cam.skew_history_s[static_cast<std::size_t>(i)];
        sum += v;
        max = std::max(max, v);
      }
      if (cam.skew_count > 0) cs.mean_abs_skew_s = sum / cam.skew_count;
      cs.max_abs_skew_s = max;
      s.cameras.push_back(cs);
    }
    return s;
  }
};

std::string SyncStats::Summary() const {
  char buffer[160];
  std::snprintf(buffer, sizeof(buffer), "sets %lld (partial %lld, discarded %lld)",
                static_cast<long long>(sets_completed), static_cast<long long>(partial_sets),
                static_cast<long long>(sets_discarded));
  std::string line = buffer;
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    const CameraSyncStats& s = cameras[c];
    std::snprintf(
        buffer, sizeof(buffer),
        " | c%zu%s drop %lld late %lld rej %lld jump %lld skew %.2f/%.2f ms drift %+.1f ppm", c,
        s.stalled ? " STALLED" : "", static_cast<long long>(s.dropped),
        static_cast<long long>(s.late),
        static_cast<long long>(s.out_of_order + s.repeated + s.held_out),
        static_cast<long long>(s.clock_jumps), 1e3 * s.mean_abs_skew_s, 1e3 * s.max_abs_skew_s,
        s.drift_ppm);
    line += buffer;
  }
  return line;
}

Result<FrameSetSynchronizer> FrameSetSynchronizer::Create(const SynchronizerOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateSynchronizerOptions(options));
  return FrameSetSynchronizer(std::make_unique<Impl>(options));
}

FrameSetSynchronizer::FrameSetSynchronizer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FrameSetSynchronizer::FrameSetSynchronizer(FrameSetSynchronizer&&) noexcept = default;
FrameSetSynchronizer& FrameSetSynchronizer::operator=(FrameSetSynchronizer&&) noexcept = default;
FrameSetSynchronizer::~FrameSetSynchronizer() = default;

PushOutcome FrameSetSynchronizer::Push(FrameDetections&& frame) {
  return impl_->Push(frame, &frame.blobs);
}

PushOutcome FrameSetSynchronizer::Push(const FrameDetections& frame) {
  return impl_->Push(frame, nullptr);
}

bool FrameSetSynchronizer::PopReady(HostTime now, FrameSet& out) {
  return impl_->PopReady(now, out);
}

void FrameSetSynchronizer::Flush() {
  if (impl_->max_key >= impl_->base_key) impl_->flush_until_key = impl_->max_key;
}

SyncStats FrameSetSynchronizer::Stats() const { return impl_->Stats(); }

const SynchronizerOptions& FrameSetSynchronizer::options() const { return impl_->options; }

}  // namespace mocap::capture
