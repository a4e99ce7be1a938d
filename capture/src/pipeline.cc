#include "mocap/capture/pipeline.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

#include "mocap/capture/internal/spsc_queue.h"

namespace mocap::capture {
namespace {

// Idle threads nap this long between polls: short against a frame period
// (8 ms at 120 Hz) and the 1 ms latency aim, long enough not to spin a core.
constexpr auto kIdleNap = std::chrono::microseconds(50);
// Dequeue times remembered per camera, for the latency of sets.
constexpr int kDequeueRing = 256;
// Latency samples kept for the median and 99th percentile.
constexpr std::size_t kLatencySamples = 4096;

struct FrameItem {
  Frame frame;
  HostTime dequeued;
};

struct DetectionsItem {
  FrameDetections detections;
  HostTime dequeued;
};

}  // namespace

struct CapturePipeline::Impl {
  // Everything one camera's frames pass through. Each queue has exactly one
  // producer thread and one consumer thread.
  struct Lane {
    Lane(std::unique_ptr<FrameSource> camera, std::optional<MarkerDetector> marker_detector,
         int queue_capacity, int buffers)
        : source(std::move(camera)),
          detector(std::move(marker_detector)),
          frames(static_cast<std::size_t>(queue_capacity)),
          releases(static_cast<std::size_t>(buffers) + 1),
          detections(static_cast<std::size_t>(queue_capacity)),
          recycled(static_cast<std::size_t>(queue_capacity) + 2) {}
    std::unique_ptr<FrameSource> source;
    std::optional<MarkerDetector> detector;  // none when the camera failed at start
    bool failed_at_start = false;
    SpscQueue<FrameItem> frames;           // capture thread -> worker
    SpscQueue<int> releases;               // worker -> capture thread (buffer slots)
    SpscQueue<DetectionsItem> detections;  // worker -> set thread
    SpscQueue<FrameDetections> recycled;   // set thread -> worker (blob storage)
    std::atomic<std::int64_t> frame_count{0};
    // Frames passed on to the set thread or dropped: with `ended`, says that
    // no frame of the lane is still inside a worker.
    std::atomic<std::int64_t> frames_settled{0};
    std::atomic<std::int64_t> queue_drops{0};
    std::atomic<std::int64_t> detect_errors{0};
    std::atomic<std::int64_t> blob_total{0};
    std::atomic<bool> ended{false};
    // Latest frame arrival (ns since the host clock epoch), for keeping
    // sources on their own timeline in step.
    std::atomic<std::int64_t> last_arrival_ns{0};
    mutable std::mutex error_mutex;
    std::string error;
    std::thread capture_thread;
    std::array<HostTime, kDequeueRing> dequeued{};  // set thread only
    HostTime last_arrival{};                        // set thread only

    void SetError(const Status& status) {
      std::lock_guard<std::mutex> lock(error_mutex);
      error = status.ToString();
    }
    // Left out of the session: it could not be opened, configured or started.
    void Fail(const Status& status) {
      SetError(status);
      failed_at_start = true;
      ended.store(true, std::memory_order_release);
    }
  };

  PipelineOptions options;
  FrameSetSink sink;
  std::vector<std::unique_ptr<Lane>> lanes;
  std::optional<FrameSetSynchronizer> synchronizer;
  std::vector<std::thread> workers;
  std::thread set_thread;
  std::atomic<bool> stop_capture{false};
  std::atomic<int> capture_running{0};
  std::atomic<int> workers_running{0};
  std::atomic<bool> set_thread_done{false};
  bool started = false;

  mutable std::mutex stats_mutex;
  SyncStats sync_stats;
  std::int64_t sets = 0;
  std::int64_t sink_errors = 0;
  std::string sink_error;
  std::vector<double> latencies_us;
  std::size_t next_latency = 0;

  void CaptureLoop(Lane& lane);
  void WorkerLoop(std::vector<Lane*> owned);
  void SetLoop();
  void Deliver(const FrameSet& set);
};

// Sources on their own timeline (simulated_time) would otherwise run as far
// ahead of each other as the threads are scheduled, where live cameras keep
// step; a lane waits while it is more than this many frame periods ahead of
// the slowest lane still delivering.
constexpr double kMaxLeadFrames = 6.0;

void CapturePipeline::Impl::CaptureLoop(Lane& lane) {
  const auto max_lead_ns =
      static_cast<std::int64_t>(kMaxLeadFrames * 1e9 / std::max(1.0, options.sync.frame_rate_hz));
  while (!stop_capture.load(std::memory_order_acquire)) {
    if (options.simulated_time) {
      std::int64_t slowest = std::numeric_limits<std::int64_t>::max();
      for (const auto& other : lanes) {
        if (other.get() != &lane && !other->ended.load(std::memory_order_acquire)) {
          slowest = std::min(slowest, other->last_arrival_ns.load(std::memory_order_acquire));
        }
      }
      const std::int64_t mine = lane.last_arrival_ns.load(std::memory_order_relaxed);
      if (mine != 0 && slowest != std::numeric_limits<std::int64_t>::max() &&
          mine - slowest > max_lead_ns) {
        int returned = -1;
        while (lane.releases.TryPop(returned)) {
          Frame frame;
          frame.buffer = returned;
          lane.source->Release(frame);
        }
        std::this_thread::sleep_for(kIdleNap);
        continue;
      }
    }
    int buffer = -1;
    while (lane.releases.TryPop(buffer)) {
      Frame returned;
      returned.buffer = buffer;
      lane.source->Release(returned);
    }
    Result<Frame> next = lane.source->Next(options.frame_timeout);
    if (!next.ok()) {
      const ErrorCode code = next.status().code();
      if (code == ErrorCode::kTimeout) continue;
      if (code == ErrorCode::kFailedPrecondition) {
        // Every buffer is in flight: wait for detection to hand some back.
        std::this_thread::sleep_for(kIdleNap);
        continue;
      }
      if (code != ErrorCode::kNotFound) lane.SetError(next.status());
      break;
    }
    lane.frame_count.fetch_add(1, std::memory_order_relaxed);
    lane.last_arrival_ns.store(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   next.value().arrival.time_since_epoch())
                                   .count(),
                               std::memory_order_release);
    FrameItem item{next.value(), HostClock::now()};
    bool queued = lane.frames.TryPush(item);
    // A source on its own timeline loses nothing by waiting; a live camera
    // would lose later frames, so there the frame is dropped instead.
    while (!queued && options.simulated_time && !stop_capture.load(std::memory_order_acquire)) {
      std::this_thread::sleep_for(kIdleNap);
      queued = lane.frames.TryPush(item);
    }
    if (!queued) {
      lane.queue_drops.fetch_add(1, std::memory_order_relaxed);
      lane.source->Release(item.frame);
      lane.frames_settled.fetch_add(1, std::memory_order_release);
    }
  }
  lane.ended.store(true, std::memory_order_release);
  capture_running.fetch_sub(1, std::memory_order_acq_rel);
}

void CapturePipeline::Impl::WorkerLoop(std::vector<Lane*> owned) {
  FrameItem item;
  while (true) {
    bool worked = false;
    for (Lane* lane : owned) {
      if (!lane->frames.TryPop(item)) continue;
      worked = true;
      DetectionsItem out;
      lane->recycled.TryPop(out.detections);  // reuse blob storage when there is some
      out.detections.camera = item.frame.camera;
      out.detections.sequence = item.frame.sequence;
      out.detections.exposure_start = item.frame.exposure_start;
      out.detections.arrival = item.frame.arrival;
      out.dequeued = item.dequeued;
      const Status detected = lane->detector->Detect(item.frame, out.detections.blobs);
      if (detected.ok() && options.frame_tap) options.frame_tap(item.frame, out.detections);
      int buffer = item.frame.buffer;
      lane->releases.TryPush(buffer);  // sized for every buffer: never full
      if (!detected.ok()) {
        lane->detect_errors.fetch_add(1, std::memory_order_relaxed);
        lane->SetError(detected);
        lane->frames_settled.fetch_add(1, std::memory_order_release);
        continue;
      }
      lane->blob_total.fetch_add(static_cast<std::int64_t>(out.detections.blobs.size()),
                                 std::memory_order_relaxed);
      bool queued = lane->detections.TryPush(out);
      while (!queued && options.simulated_time) {
        std::this_thread::sleep_for(kIdleNap);  // the set thread always drains
        queued = lane->detections.TryPush(out);
      }
      if (!queued) lane->queue_drops.fetch_add(1, std::memory_order_relaxed);
      lane->frames_settled.fetch_add(1, std::memory_order_release);
    }
    if (worked) continue;
    if (capture_running.load(std::memory_order_acquire) == 0) {
      bool empty = true;
      for (Lane* lane : owned) empty = empty && lane->frames.size() == 0;
      if (empty) break;
    }
    std::this_thread::sleep_for(kIdleNap);
  }
  workers_running.fetch_sub(1, std::memory_order_acq_rel);
}

void CapturePipeline::Impl::Deliver(const FrameSet& set) {
  // Latency: the set is ready now; its last frame came off a camera when the
  // latest of its frames was dequeued.
  const HostTime ready = HostClock::now();
  HostTime last{};
  for (const CameraSlot& slot : set.cameras) {
    if (!slot.present) continue;
    const Lane& lane = *lanes[static_cast<std::size_t>(slot.detections.camera)];
    last = std::max(
        last, lane.dequeued[static_cast<std::size_t>(
                  ((slot.detections.sequence % kDequeueRing) + kDequeueRing) % kDequeueRing)]);
  }
  const Status sunk = sink ? sink(set) : Status::Ok();
  std::lock_guard<std::mutex> lock(stats_mutex);
  ++sets;
  if (!sunk.ok()) {
    ++sink_errors;
    sink_error = sunk.ToString();
  }
  if (last != HostTime{}) {
    const double latency_us = std::chrono::duration<double, std::micro>(ready - last).count();
    if (latencies_us.size() < kLatencySamples) {
      latencies_us.push_back(latency_us);
    } else {
      latencies_us[next_latency] = latency_us;
      next_latency = (next_latency + 1) % kLatencySamples;
    }
  }
}

void CapturePipeline::Impl::SetLoop() {
  FrameSet set;
  DetectionsItem item;
  auto last_stats = HostClock::now();
  while (true) {
    bool worked = false;
    for (auto& lane : lanes) {
      while (lane->detections.TryPop(item)) {
        worked = true;
        const std::int64_t sequence = item.detections.sequence;
        lane->dequeued[static_cast<std::size_t>(((sequence % kDequeueRing) + kDequeueRing) %
                                                kDequeueRing)] = item.dequeued;
        lane->last_arrival = std::max(lane->last_arrival, item.detections.arrival);
        synchronizer->Push(std::move(item.detections));
        // Accepted or not, what `item` holds now is storage to reuse.
        item.detections.blobs.clear();
        if (!lane->recycled.TryPush(item.detections)) item.detections = FrameDetections{};
      }
    }
    // Sources on a timeline of their own run at their own pace each: their
    // time is where the slowest camera still delivering is.
    HostTime slowest = HostTime::max();
    for (const auto& lane : lanes) {
      // A lane is done once its last frame is through detection: a frame
      // still in a worker would otherwise come after its set was closed.
      const bool done = lane->ended.load(std::memory_order_acquire) &&
                        lane->frames_settled.load(std::memory_order_acquire) ==
                            lane->frame_count.load(std::memory_order_relaxed) &&
                        lane->detections.size() == 0;
      if (!done) slowest = std::min(slowest, lane->last_arrival);
    }
    const HostTime sources_now = slowest == HostTime::max() ? HostTime{} : slowest;
    const HostTime now =
        options.simulated_time ? sources_now : std::max(HostClock::now(), sources_now);
    while (synchronizer->PopReady(now, set)) Deliver(set);
    if (HostClock::now() - last_stats > std::chrono::milliseconds(50)) {
      SyncStats stats = synchronizer->Stats();
      std::lock_guard<std::mutex> lock(stats_mutex);
      sync_stats = std::move(stats);
      last_stats = HostClock::now();
    }
    if (worked) continue;
    if (workers_running.load(std::memory_order_acquire) == 0) {
      bool empty = true;
      for (auto& lane : lanes) empty = empty && lane->detections.size() == 0;
      if (empty) break;
    }
    std::this_thread::sleep_for(kIdleNap);
  }
  synchronizer->Flush();
  while (synchronizer->PopReady(HostTime::max(), set)) Deliver(set);
  {
    SyncStats stats = synchronizer->Stats();
    std::lock_guard<std::mutex> lock(stats_mutex);
    sync_stats = std::move(stats);
  }
  set_thread_done.store(true, std::memory_order_release);
}

Status ValidatePipelineOptions(const PipelineOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateDetectorOptions(options.detector));
  if (options.detection_threads < 0 || options.detection_threads > 64) {
    return InvalidArgumentError("pipeline: detection_threads must be 0-64");
  }
  if (options.frame_queue_capacity < 1 || options.frame_queue_capacity > 1024) {
    return InvalidArgumentError("pipeline: frame_queue_capacity must be 1-1024");
  }
  if (options.buffers_per_camera < options.frame_queue_capacity + 2 ||
      options.buffers_per_camera > 64) {
    return InvalidArgumentError(
        "pipeline: buffers_per_camera must be at least frame_queue_capacity + 2 and at most 64");
  }
  if (options.frame_timeout <= std::chrono::milliseconds(0)) {
    return InvalidArgumentError("pipeline: frame_timeout must be positive");
  }
  return Status::Ok();
}

CapturePipeline::CapturePipeline(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

CapturePipeline::~CapturePipeline() { Stop(); }

Result<std::unique_ptr<CapturePipeline>> CapturePipeline::Create(
    std::vector<std::unique_ptr<FrameSource>> cameras, const PipelineOptions& options,
    FrameSetSink sink) {
  MOCAP_RETURN_IF_ERROR(ValidatePipelineOptions(options));
  if (cameras.empty()) return InvalidArgumentError("pipeline: no cameras");
  if (!options.static_masks.empty() && options.static_masks.size() != cameras.size()) {
    return InvalidArgumentError("pipeline: static_masks must be empty or one per camera");
  }
  if (!options.camera_formats.empty() && options.camera_formats.size() != cameras.size()) {
    return InvalidArgumentError("pipeline: camera_formats must be empty or one per camera");
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->options.sync.num_cameras = static_cast<int>(cameras.size());
  impl->sink = std::move(sink);
  MOCAP_ASSIGN_OR_RETURN(FrameSetSynchronizer synchronizer,
                         FrameSetSynchronizer::Create(impl->options.sync));
  impl->synchronizer.emplace(std::move(synchronizer));
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    FrameSource& camera = *cameras[c];
    auto prepared = [&]() -> Result<MarkerDetector> {
      MOCAP_RETURN_IF_ERROR(camera.Open());
      StreamConfig config;
      config.frame_rate_hz = options.sync.frame_rate_hz;
      config.exposure_us = options.exposure_us;
      if (!options.camera_formats.empty()) config.format = options.camera_formats[c];
      config.buffer_count = options.buffers_per_camera;
      MOCAP_RETURN_IF_ERROR(camera.Configure(config));
      if (!options.camera_formats.empty()) {
        const FrameFormat& got = camera.config().format;
        const FrameFormat& asked = options.camera_formats[c];
        if (got.width_px != asked.width_px || got.height_px != asked.height_px) {
          return InvalidArgumentError(
              "camera " + camera.id().str() + " delivers " + std::to_string(got.width_px) + "x" +
              std::to_string(got.height_px) + " frames, not the " + std::to_string(asked.width_px) +
              "x" + std::to_string(asked.height_px) + " asked for (the rig's size for it)");
        }
      }
      auto detector = MarkerDetector::Create(camera.config().format, options.detector);
      if (!detector.ok()) return detector.status().WithContext("camera " + camera.id().str());
      if (!options.static_masks.empty()) {
        MOCAP_RETURN_IF_ERROR(detector.value()
                                  .SetStaticMask(options.static_masks[c])
                                  .WithContext("camera " + camera.id().str()));
      }
      return detector;
    }();
    if (!prepared.ok() && !options.continue_without_failed_cameras) return prepared.status();
    std::optional<MarkerDetector> detector;
    if (prepared.ok()) {
      detector.emplace(std::move(prepared).value());
    } else if (camera.state() != SourceState::kClosed) {
      (void)camera.Close();
    }
    auto lane =
        std::make_unique<Impl::Lane>(std::move(cameras[c]), std::move(detector),
                                     options.frame_queue_capacity, options.buffers_per_camera);
    if (!prepared.ok()) lane->Fail(prepared.status());
    impl->lanes.push_back(std::move(lane));
  }
  // None working is reported by Start, with every camera's error in Stats.
  return std::unique_ptr<CapturePipeline>(new CapturePipeline(std::move(impl)));
}

Status CapturePipeline::Start() {
  Impl& impl = *impl_;
  if (impl.started) return FailedPreconditionError("pipeline: already started");
  int live = 0;
  for (auto& lane : impl.lanes) {
    if (lane->failed_at_start) continue;
    const Status started = lane->source->Start();
    if (started.ok()) {
      ++live;
      continue;
    }
    if (impl.options.continue_without_failed_cameras) {
      lane->Fail(started);
      (void)lane->source->Close();
      continue;
    }
    for (auto& other : impl.lanes) {
      if (other->source->state() == SourceState::kStreaming) (void)other->source->Stop();
    }
    return started;
  }
  if (live == 0) {
    return UnavailableError("pipeline: no camera could be started; first error: " +
                            impl.lanes.front()->error);
  }
  impl.started = true;
  const int cameras = static_cast<int>(impl.lanes.size());
  const int threads =
      std::min(cameras, impl.options.detection_threads > 0 ? impl.options.detection_threads
                                                           : std::max(1, (cameras + 1) / 2));
  impl.capture_running.store(live);
  impl.workers_running.store(threads);
  for (int w = 0; w < threads; ++w) {
    std::vector<Impl::Lane*> owned;
    for (int c = w; c < cameras; c += threads)
      owned.push_back(impl.lanes[static_cast<std::size_t>(c)].get());
    impl.workers.emplace_back([&impl, owned] { impl.WorkerLoop(owned); });
  }
  impl.set_thread = std::thread([&impl] { impl.SetLoop(); });
  for (auto& lane : impl.lanes) {
    if (lane->failed_at_start) continue;
    Impl::Lane* l = lane.get();
    lane->capture_thread = std::thread([&impl, l] { impl.CaptureLoop(*l); });
  }
  return Status::Ok();
}

void CapturePipeline::Stop() {
  Impl& impl = *impl_;
  if (!impl.started) return;
  impl.stop_capture.store(true, std::memory_order_release);
  for (auto& lane : impl.lanes) {
    if (lane->capture_thread.joinable()) lane->capture_thread.join();
  }
  for (auto& worker : impl.workers) {
    if (worker.joinable()) worker.join();
  }
  if (impl.set_thread.joinable()) impl.set_thread.join();
  for (auto& lane : impl.lanes) {
    if (lane->source->state() != SourceState::kClosed) (void)lane->source->Close();
  }
  impl.started = false;
}

bool CapturePipeline::finished() const {
  return impl_->set_thread_done.load(std::memory_order_acquire);
}

PipelineStats CapturePipeline::Stats() const {
  const Impl& impl = *impl_;
  PipelineStats stats;
  for (const auto& lane : impl.lanes) {
    CameraPipelineStats camera;
    camera.frames = lane->frame_count.load(std::memory_order_relaxed);
    camera.queue_drops = lane->queue_drops.load(std::memory_order_relaxed);
    camera.detect_errors = lane->detect_errors.load(std::memory_order_relaxed);
    camera.blobs_per_frame =
        camera.frames > 0 ? static_cast<double>(lane->blob_total.load(std::memory_order_relaxed)) /
                                static_cast<double>(camera.frames)
                          : 0.0;
    camera.ended = lane->ended.load(std::memory_order_acquire);
    camera.failed_at_start = lane->failed_at_start;
    {
      std::lock_guard<std::mutex> lock(lane->error_mutex);
      camera.error = lane->error;
    }
    stats.cameras.push_back(std::move(camera));
  }
  std::lock_guard<std::mutex> lock(impl.stats_mutex);
  stats.sync = impl.sync_stats;
  stats.sets = impl.sets;
  stats.sink_errors = impl.sink_errors;
  stats.sink_error = impl.sink_error;
  if (!impl.latencies_us.empty()) {
    std::vector<double> sorted = impl.latencies_us;
    std::sort(sorted.begin(), sorted.end());
    stats.latency_median_us = sorted[sorted.size() / 2];
    stats.latency_p99_us = sorted[std::min(sorted.size() - 1, sorted.size() * 99 / 100)];
  }
  return stats;
}

}  // namespace mocap::capture
