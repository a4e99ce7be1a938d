#include "frame_processor.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>

namespace mocap::live {
namespace {

constexpr std::size_t kLatencyWindow = 1024;

double Micros(HostClock::duration d) {
  return std::chrono::duration<double, std::micro>(d).count();
}

std::int64_t HostMicros(HostTime t) {
  return std::chrono::duration_cast<std::chrono::microseconds>(t.time_since_epoch()).count();
}

// Centroids to 2 decimals of a pixel and positions to 0.1 mm: what a view
// can show, and a third of the full digits' bytes.
void AppendNumber(std::string& out, double value, int decimals) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  fmt::format_to(std::back_inserter(out), "{:.{}f}", value, decimals);
}

}  // namespace

FrameProcessor::FrameProcessor(int ring_sets, double message_hz)
    : message_period_s_(message_hz > 0 ? 1.0 / message_hz : 0.0),
      ring_(static_cast<std::size_t>(std::max(1, ring_sets))) {
  latencies_us_.reserve(kLatencyWindow);
}

FrameProcessor::~FrameProcessor() { Stop(); }

void FrameProcessor::Start() {
  {
    std::lock_guard lock(mutex_);
    stop_ = false;
  }
  thread_ = std::thread([this] { Run(); });
}

void FrameProcessor::Stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
}

void FrameProcessor::Offer(const capture::FrameSet& set, HostTime ready) {
  sets_seen_.fetch_add(1, std::memory_order_relaxed);
  {
    std::lock_guard lock(mutex_);
    if (count_ == ring_.size()) {
      sets_dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (!first_set_) first_set_ = set.time;
    Slot& slot = ring_[(head_ + count_) % ring_.size()];
    slot.index = set.index;
    slot.exposure = set.time;
    slot.time_s = std::chrono::duration<double>(set.time - *first_set_).count();
    slot.ready = ready;
    const std::size_t n = set.cameras.size();
    slot.present.assign(n, false);
    slot.blobs_px.resize(n);
    slot.latency_us.assign(n, 0.0);
    slot.skew_us.assign(n, 0.0);
    for (std::size_t c = 0; c < n; ++c) {
      const capture::CameraSlot& camera = set.cameras[c];
      slot.present[c] = camera.present;
      slot.blobs_px[c].clear();
      if (!camera.present) continue;
      for (const capture::Blob& blob : camera.detections.blobs) {
        slot.blobs_px[c].push_back(blob.centroid_px);
      }
      slot.latency_us[c] = Micros(ready - camera.detections.arrival);
      slot.skew_us[c] = camera.skew_s * 1e6;
    }
    ++count_;
  }
  wake_.notify_one();
}

void FrameProcessor::SetSetup(std::unique_ptr<FrameSetup> setup) {
  std::lock_guard lock(setup_mutex_);
  pending_setup_ = std::move(setup);
}

void FrameProcessor::ResetCoverage() { reset_coverage_.store(true); }

void FrameProcessor::Run() {
  for (;;) {
    Slot* slot = nullptr;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || count_ > 0; });
      if (stop_) return;
      slot = &ring_[head_];
    }
    // The slot stays ours until it is released below: Offer only writes
    // slots beyond count_.
    {
      std::lock_guard lock(setup_mutex_);
      if (pending_setup_) {
        setup_ = std::move(pending_setup_);
        quoted_ids_.clear();
        for (const std::string& id : setup_->camera_ids)
          quoted_ids_.push_back(nlohmann::json(id).dump());
        std::lock_guard stats(stats_mutex_);
        coverage_.emplace(setup_->image_sizes_px, setup_->wand_markers);
        static_filter_.emplace(static_cast<int>(setup_->camera_ids.size()));
        cameras_.assign(setup_->camera_ids.size(), {});
      }
    }
    if (setup_) Process(*slot);
    std::lock_guard lock(mutex_);
    head_ = (head_ + 1) % ring_.size();
    --count_;
  }
}

void FrameProcessor::Process(const Slot& slot) {
  const std::size_t n = std::min(slot.present.size(), setup_->camera_ids.size());
  blob_frame_.frame = slot.index;
  blob_frame_.views.resize(0);
  for (std::size_t c = 0; c < n; ++c) {
    if (!slot.present[c]) continue;
    calib::CameraBlobs& view = blob_frame_.views.emplace_back();
    view.camera = static_cast<int>(c);
    view.blobs_px = slot.blobs_px[c];
    view.time_offset_s = slot.skew_us[c] * 1e-6;
  }
  Reconstruct(slot);
  AddToStaticCapture();
  Publish(slot);
  {
    std::lock_guard lock(stats_mutex_);
    if (reset_coverage_.exchange(false) && coverage_) {
      coverage_->Reset();
      // Set indices start again at 0 with each session.
      static_filter_.emplace(static_cast<int>(setup_->camera_ids.size()));
    }
    for (std::size_t c = 0; c < n; ++c) {
      if (!slot.present[c]) continue;
      if (coverage_ && static_filter_ && coverage_active_.load()) {
        static_filter_->Filter(static_cast<int>(c), slot.index, slot.blobs_px[c], &moving_);
        coverage_->Add(static_cast<int>(c), moving_);
      }
      // Smoothed over ~30 sets: steady for the eye, quick to show a change.
      CameraLive& live = cameras_[c];
      live.latency_us += (slot.latency_us[c] - live.latency_us) / 30.0;
      live.skew_us += (slot.skew_us[c] - live.skew_us) / 30.0;
      live.blobs += (static_cast<double>(slot.blobs_px[c].size()) - live.blobs) / 30.0;
    }
  }
  const bool display =
      slot.time_s - last_sent_s_ >= message_period_s_ * 0.999 || slot.time_s < last_sent_s_;
  if (!display) {
    // Only data clients take every set.
    if (server_ != nullptr && server_->WantsEveryFrame()) Encode(slot, false);
  } else {
    last_sent_s_ = slot.time_s;
    Encode(slot, true);
    const double latency = Micros(HostClock::now() - slot.ready);
    // The last frame's arrival to the message: the pipeline's share (the
    // present camera that arrived last waited least) plus the console's.
    double pipeline_us = 1e300;
    for (std::size_t c = 0; c < n; ++c) {
      if (slot.present[c]) pipeline_us = std::min(pipeline_us, slot.latency_us[c]);
    }
    if (pipeline_us == 1e300) pipeline_us = 0.0;
    std::lock_guard lock(stats_mutex_);
    if (latencies_us_.size() < kLatencyWindow) {
      latencies_us_.push_back(latency);
      totals_us_.push_back(latency + pipeline_us);
    } else {
      latencies_us_[latency_next_] = latency;
      totals_us_[latency_next_] = latency + pipeline_us;
      latency_next_ = (latency_next_ + 1) % kLatencyWindow;
    }
  }
}

void FrameProcessor::Encode(const Slot& slot, bool display) {
  std::string& out = buffer_;
  out.clear();
  const std::int64_t sent_us = MonotonicMicros();
  fmt::format_to(std::back_inserter(out),
                 R"({{"type":"frame","schema":{},"frame":{},"exposure_us":{},"complete_us":{},)"
                 R"("sent_us":{},"time_s":)",
                 kStreamSchemaVersion, slot.index, HostMicros(slot.exposure),
                 HostMicros(slot.ready), sent_us);
  AppendNumber(out, slot.time_s, 4);
  out += R"(,"latency_us":)";
  AppendNumber(out, Micros(HostClock::now() - slot.ready), 1);
  out += R"(,"cameras":[)";
  for (std::size_t c = 0; c < slot.present.size() && c < setup_->camera_ids.size(); ++c) {
    if (c > 0) out += ',';
    fmt::format_to(std::back_inserter(out), R"({{"id":{},"present":{},"blobs":[)", quoted_ids_[c],
                   slot.present[c] ? "true" : "false");
    for (std::size_t b = 0; b < slot.blobs_px[c].size(); ++b) {
      if (b > 0) out += ',';
      out += '[';
      AppendNumber(out, slot.blobs_px[c][b].x(), 2);
      out += ',';
      AppendNumber(out, slot.blobs_px[c][b].y(), 2);
      out += ']';
    }
    out += "]}";
  }
  out += R"(],"markers":[)";
  for (std::size_t p = 0; p < labelled_.points.size(); ++p) {
    if (p > 0) out += ',';
    const Eigen::Vector3d& at = labelled_.points[p].position_in_world_m;
    out += '[';
    for (int k = 0; k < 3; ++k) {
      AppendNumber(out, at[k], 4);
      out += ',';
    }
    fmt::format_to(std::back_inserter(out), "{},{}]",
                   p < labelled_.labels.size() ? labelled_.labels[p] : -1,
                   p < point_body_.size() ? point_body_[p] : -1);
  }
  EncodeBodies();
  out += R"(,"joints":[)";
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    if (j > 0) out += ',';
    if (!joints_[j]) {
      out += "null";
      continue;
    }
    out += '[';
    for (int k = 0; k < 3; ++k) {
      if (k > 0) out += ',';
      AppendNumber(out, (*joints_[j])[k], 4);
    }
    out += ']';
  }
  out += "]}";
  if (server_ != nullptr)
    server_->BroadcastFrame(std::make_shared<const std::string>(out), display);
  if (display) frames_sent_.fetch_add(1, std::memory_order_relaxed);
}

void FrameProcessor::EncodeBodies() {
  std::string& out = buffer_;
  out += R"(],"bodies":[)";
  const StreamDescription& names = *setup_->description;
  for (std::size_t b = 0; b < poses_.size(); ++b) {
    const reconstruct::RigidBodyPose& pose = poses_[b];
    if (b > 0) out += ',';
    fmt::format_to(
        std::back_inserter(out), R"({{"id":{},"name":{},"state":"{}","markers":{},"p":[)", b,
        b < names.body_names.size() ? nlohmann::json(names.body_names[b]).dump() : "\"\"",
        reconstruct::RigidBodyStateName(pose.state), pose.markers_used);
    const Eigen::Vector3d& p = pose.world_from_body.translation_m();
    const Eigen::Quaterniond& q = pose.world_from_body.rotation();
    for (int k = 0; k < 3; ++k) {
      if (k > 0) out += ',';
      AppendNumber(out, p[k], 5);
    }
    out += R"(],"q":[)";
    const double wxyz[4] = {q.w(), q.x(), q.y(), q.z()};
    for (int k = 0; k < 4; ++k) {
      if (k > 0) out += ',';
      AppendNumber(out, wxyz[k], 6);
    }
    out += R"(],"residual_mm":)";
    AppendNumber(out, pose.residual_m * 1e3, 3);
    out += '}';
  }
  out += ']';
}

// Markers (the performer's labelled, or all tracked when there is no
// marker set), the skeleton's joints and the rigid bodies of one set.
void FrameProcessor::Reconstruct(const Slot& slot) {
  labelled_.points.clear();
  labelled_.labels.clear();
  if (setup_->reconstructor) {
    setup_->reconstructor->Process(blob_frame_, slot.time_s, labelled_);
  } else if (setup_->tracker) {
    setup_->tracker->Process(blob_frame_, slot.time_s, labelled_.points);
    labelled_.labels.assign(labelled_.points.size(), -1);
  }
  // The performer's markers are never a rigid body's, whatever the view
  // shows.
  exclude_.assign(labelled_.points.size(), false);
  for (std::size_t p = 0; p < labelled_.labels.size(); ++p) exclude_[p] = labelled_.labels[p] >= 0;
  if (!show_labels_.load()) std::fill(labelled_.labels.begin(), labelled_.labels.end(), -1);
  if (setup_->skeleton && show_labels_.load()) {
    setup_->skeleton->Solve(labelled_, &joints_);
  } else {
    joints_.clear();
  }
  point_body_.assign(labelled_.points.size(), -1);
  poses_.clear();
  if (!setup_->rigid_bodies) return;
  setup_->rigid_bodies->Process(labelled_.points, exclude_, slot.time_s, poses_);
  for (std::size_t b = 0; b < poses_.size(); ++b) {
    for (const int p : poses_[b].point_of_marker) {
      if (p >= 0) point_body_[static_cast<std::size_t>(p)] = static_cast<int>(b);
    }
  }
}

void FrameProcessor::Publish(const Slot& slot) {
  if (outputs_.empty()) return;
  auto frame = std::make_shared<StreamFrame>();
  frame->frame = slot.index;
  frame->exposure_us = HostMicros(slot.exposure);
  frame->complete_us = HostMicros(slot.ready);
  frame->description = setup_->description;
  for (std::size_t p = 0; p < labelled_.points.size(); ++p) {
    frame->markers.push_back({labelled_.points[p].position_in_world_m,
                              p < labelled_.labels.size() ? labelled_.labels[p] : -1,
                              point_body_[p]});
  }
  for (std::size_t b = 0; b < poses_.size(); ++b) {
    const reconstruct::RigidBodyPose& pose = poses_[b];
    frame->bodies.push_back({static_cast<int>(b), static_cast<int>(pose.state), pose.markers_used,
                             pose.world_from_body.translation_m(), pose.world_from_body.rotation(),
                             pose.residual_m});
  }
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    if (joints_[j]) frame->joints.push_back({static_cast<int>(j), *joints_[j]});
  }
  std::shared_ptr<const StreamFrame> shared = std::move(frame);
  for (const auto& output : outputs_) output->Publish(shared);
}

std::vector<std::pair<std::string, StreamCounters>> FrameProcessor::OutputCounters() const {
  std::vector<std::pair<std::string, StreamCounters>> out;
  for (const auto& output : outputs_) out.emplace_back(output->name(), output->Counters());
  return out;
}

void FrameProcessor::StartStaticCapture(const Eigen::Vector3d& centre_m, double radius_m,
                                        int sets) {
  std::lock_guard lock(static_mutex_);
  static_result_.reset();
  static_capture_ = StaticCapture{centre_m, radius_m, std::max(1, sets), 0, {}, {}};
}

std::optional<std::vector<Eigen::Vector3d>> FrameProcessor::TakeStaticCapture() {
  std::lock_guard lock(static_mutex_);
  auto out = std::move(static_result_);
  static_result_.reset();
  return out;
}

// Each point in the region joins the first set's nearest marker within
// 10 mm (the object is still: markers do not move between sets).
void FrameProcessor::AddToStaticCapture() {
  std::lock_guard lock(static_mutex_);
  if (!static_capture_) return;
  StaticCapture& c = *static_capture_;
  for (const reconstruct::TrackedPoint& point : labelled_.points) {
    const Eigen::Vector3d& at = point.position_in_world_m;
    if ((at - c.centre_m).norm() > c.radius_m) continue;
    int nearest = -1;
    double best = 0.010;
    for (std::size_t m = 0; m < c.sums_m.size(); ++m) {
      const double d = (c.sums_m[m] / c.counts[m] - at).norm();
      if (d < best) {
        best = d;
        nearest = static_cast<int>(m);
      }
    }
    if (nearest < 0 && c.sets == 0) {
      c.sums_m.push_back(at);
      c.counts.push_back(1);
    } else if (nearest >= 0) {
      c.sums_m[static_cast<std::size_t>(nearest)] += at;
      ++c.counts[static_cast<std::size_t>(nearest)];
    }
  }
  if (++c.sets < c.sets_wanted) return;
  std::vector<Eigen::Vector3d> means;
  for (std::size_t m = 0; m < c.sums_m.size(); ++m) {
    if (2 * c.counts[m] >= c.sets) means.push_back(c.sums_m[m] / c.counts[m]);
  }
  static_result_ = std::move(means);
  static_capture_.reset();
}

std::vector<CameraLive> FrameProcessor::Cameras() const {
  std::lock_guard lock(stats_mutex_);
  return cameras_;
}

std::optional<CoverageGrid> FrameProcessor::Coverage() const {
  std::lock_guard lock(stats_mutex_);
  return coverage_;
}

std::vector<double> FrameProcessor::TotalLatencies() const {
  std::lock_guard lock(stats_mutex_);
  return totals_us_;
}

void FrameProcessor::Latency(double* median_us, double* p99_us) const {
  std::vector<double> sorted;
  {
    std::lock_guard lock(stats_mutex_);
    sorted = latencies_us_;
  }
  *median_us = *p99_us = 0.0;
  if (sorted.empty()) return;
  std::sort(sorted.begin(), sorted.end());
  *median_us = sorted[sorted.size() / 2];
  *p99_us = sorted[std::min(sorted.size() - 1, sorted.size() * 99 / 100)];
}

}  // namespace mocap::live
