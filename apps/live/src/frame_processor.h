// The console's frame thread: frame sets copied off the pipeline's set
// thread into a small ring (full: the set is dropped for the console and
// counted, never waited for), then reconstructed in real time (markers,
// skeleton, rigid bodies), added to the wand coverage, published on the
// streams (OSC, ZeroMQ) and encoded as `frame` messages for the browsers
// and WebSocket data clients.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/capture/detection.h"
#include "mocap/core/time.h"
#include "mocap/live/coverage.h"
#include "mocap/live/live_server.h"
#include "mocap/live/stream.h"
#include "mocap/reconstruct/live_skeleton.h"
#include "mocap/reconstruct/reconstruction.h"
#include "mocap/reconstruct/rigid_body_tracker.h"

namespace mocap::live {

// What reconstruction needs for one rig; swapped in whole when the rig changes.
struct FrameSetup {
  std::vector<std::string> camera_ids;
  std::vector<Eigen::Vector2i> image_sizes_px;
  std::optional<reconstruct::RealtimeReconstructor> reconstructor;  // the performer's
  std::optional<reconstruct::MarkerTracker> tracker;  // no marker set: markers unlabelled
  std::optional<reconstruct::LiveSkeleton> skeleton;
  std::optional<reconstruct::RigidBodyTracker> rigid_bodies;
  std::shared_ptr<const StreamDescription> description = std::make_shared<StreamDescription>();
  int wand_markers = 3;
};

// Markers of one object held still: each cluster point's mean position
// over a number of sets, for a new rigid body.
struct StaticCapture {
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
  int sets_wanted = 0;
  int sets = 0;
  std::vector<Eigen::Vector3d> sums_m;  // per marker of the first set
  std::vector<int> counts;
};

struct CameraLive {         // per camera, from the recent sets
  double latency_us = 0.0;  // its frame's arrival to the set being ready
  double skew_us = 0.0;
  double blobs = 0.0;
};

class FrameProcessor {
 public:
  FrameProcessor(int ring_sets, double message_hz);
  // Where frame messages go (none: counted only); before Start.
  void set_server(LiveServer* server) { server_ = server; }
  ~FrameProcessor();  // stops

  void Start();
  void Stop();
  // The pipeline's set thread: copies the set, never blocks for long.
  void Offer(const capture::FrameSet& set, HostTime ready);
  // The control thread: used from the next set on.
  void SetSetup(std::unique_ptr<FrameSetup> setup);
  void SetShowLabels(bool show) { show_labels_.store(show); }
  // The wand coverage is followed only while the wand is waved (it costs a
  // search per blob).
  void SetCoverageActive(bool active) { coverage_active_.store(active); }
  void ResetCoverage();
  // The streams every set goes out on; before Start.
  void SetOutputs(std::vector<std::shared_ptr<StreamOutput>> outputs) {
    outputs_ = std::move(outputs);
  }
  std::vector<std::pair<std::string, StreamCounters>> OutputCounters() const;
  // The markers within `radius_m` of `centre_m`, averaged over `sets`
  // frame sets; TakeStaticCapture gives them once done (in the first set's
  // order; markers seen in under half of the sets left out).
  void StartStaticCapture(const Eigen::Vector3d& centre_m, double radius_m, int sets);
  std::optional<std::vector<Eigen::Vector3d>> TakeStaticCapture();

  // Snapshots for the status message.
  std::vector<CameraLive> Cameras() const;
  std::optional<CoverageGrid> Coverage() const;
  std::int64_t sets_seen() const { return sets_seen_.load(); }
  std::int64_t sets_dropped() const { return sets_dropped_.load(); }
  std::int64_t frames_sent() const { return frames_sent_.load(); }
  // Set ready to its message queued (the console's own latency).
  void Latency(double* median_us, double* p99_us) const;
  // The last frame of a set arriving to its message queued, recent sets, us.
  std::vector<double> TotalLatencies() const;

 private:
  struct Slot {
    std::int64_t index = 0;
    double time_s = 0.0;
    HostTime exposure;  // the set's instant
    HostTime ready;
    std::vector<bool> present;
    std::vector<std::vector<Eigen::Vector2d>> blobs_px;
    std::vector<double> latency_us, skew_us;
  };
  void Run();
  void Process(const Slot& slot);
  void Reconstruct(const Slot& slot);
  void AddToStaticCapture();
  void Publish(const Slot& slot);
  void Encode(const Slot& slot, bool display);
  void EncodeBodies();

  LiveServer* server_ = nullptr;
  double message_period_s_;
  std::vector<Slot> ring_;
  std::size_t head_ = 0, count_ = 0;  // under mutex_
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread thread_;
  std::optional<HostTime> first_set_;

  std::mutex setup_mutex_;
  std::unique_ptr<FrameSetup> pending_setup_;
  std::unique_ptr<FrameSetup> setup_;  // the frame thread's own
  std::atomic<bool> show_labels_{true};
  std::atomic<bool> reset_coverage_{false};
  std::atomic<bool> coverage_active_{true};

  // The frame thread's state.
  calib::BlobFrame blob_frame_;
  reconstruct::LabelledFrame labelled_;
  std::vector<std::optional<Eigen::Vector3d>> joints_;
  std::vector<bool> exclude_;  // performer's markers, for the rigid bodies
  std::vector<reconstruct::RigidBodyPose> poses_;
  std::vector<int> point_body_;  // per point: its rigid body, or -1
  std::vector<std::shared_ptr<StreamOutput>> outputs_;
  double last_sent_s_ = -1e9;
  std::string buffer_;

  std::mutex static_mutex_;
  std::optional<StaticCapture> static_capture_;
  std::optional<std::vector<Eigen::Vector3d>> static_result_;

  mutable std::mutex stats_mutex_;
  std::optional<CoverageGrid> coverage_;
  std::optional<StaticBlobFilter> static_filter_;  // the frame thread's
  std::vector<Eigen::Vector2d> moving_;
  std::vector<CameraLive> cameras_;
  std::vector<std::string> quoted_ids_;  // camera ids as JSON strings
  std::vector<double> latencies_us_;     // ring of the recent ones
  std::vector<double> totals_us_;        // the same sets, from the last frame's arrival
  std::size_t latency_next_ = 0;
  std::atomic<std::int64_t> sets_seen_{0}, sets_dropped_{0}, frames_sent_{0};
};

}  // namespace mocap::live
