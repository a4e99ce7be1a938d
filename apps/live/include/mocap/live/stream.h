// Real-time streams: each frame set, once reconstructed, goes out to other
// programs (OSC over UDP, ZeroMQ PUB) as one StreamFrame. Each output has a
// small queue and a sender thread of its own: Publish never waits, a full
// queue drops the frame for that output (counted), so a slow or absent
// consumer never delays capture. Schemas: docs/streams.md.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mocap/core/status.h"

namespace mocap::live {

// Version of the stream schemas (OSC addresses and arguments, the ZeroMQ
// binary layout, the WebSocket frame message): a change that breaks a
// client raises it.
inline constexpr int kStreamSchemaVersion = 1;

// Names that do not change from frame to frame.
struct StreamDescription {
  std::vector<std::string> marker_names;  // the performer's marker set: label -> name
  std::vector<std::string> body_names;    // rigid bodies, by id
  std::vector<std::string> joint_names;   // skeleton segments, by index
};

struct StreamMarker {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // world frame
  int label = -1;                                        // the performer's marker index, or -1
  int body = -1;                                         // the rigid body it belongs to, or -1
};

struct StreamRigidBody {
  int id = 0;     // index into StreamDescription::body_names
  int state = 0;  // 0 lost, 1 tracked, 2 two markers, 3 predicted (RigidBodyState)
  int markers_used = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();             // world_from_body
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // world_from_body
  double residual_m = 0.0;
};

struct StreamJoint {
  int id = 0;  // index into StreamDescription::joint_names
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
};

struct StreamFrame {
  std::int64_t frame = 0;  // frame-set index
  // Host monotonic clock (CLOCK_MONOTONIC, microseconds): the set's
  // exposure instant, and the set being complete (all cameras, or the
  // timeout). The send instant is stamped by each output as it sends.
  std::int64_t exposure_us = 0;
  std::int64_t complete_us = 0;
  std::vector<StreamMarker> markers;
  std::vector<StreamRigidBody> bodies;
  std::vector<StreamJoint> joints;                       // segments with a position this frame
  std::shared_ptr<const StreamDescription> description;  // may be null: no names
};

// CLOCK_MONOTONIC now, microseconds (HostClock's epoch: std::chrono::
// steady_clock is CLOCK_MONOTONIC on Linux, so a client on the same host
// compares these with its own clock_gettime(CLOCK_MONOTONIC)).
std::int64_t MonotonicMicros();

struct StreamCounters {
  std::int64_t published = 0;  // frames offered
  std::int64_t sent = 0;
  std::int64_t dropped = 0;  // queue full (the output was behind)
  std::int64_t errors = 0;   // send failed (e.g. host unreachable)
  // sent + dropped + errors <= published; equal once the queue is empty.
};

// Destroying an output stops its sender thread and joins it; frames still
// queued are discarded.
class StreamOutput {
 public:
  virtual ~StreamOutput() = default;
  virtual const std::string& name() const = 0;  // e.g. "osc udp://127.0.0.1:9000"
  // Never blocks: the frame is queued or dropped. Not null.
  virtual void Publish(std::shared_ptr<const StreamFrame> frame) = 0;
  virtual StreamCounters Counters() const = 0;
};

// OSC over UDP to "HOST:PORT" ("[::1]:9000" for IPv6), one bundle per frame
// set (liblo builds the bundles; the output's own connected, non-blocking
// UDP socket sends them, so an unreachable port is reported). The host is
// resolved once, here: an unknown host is an error now, an unreachable one
// later only counts send errors (a warning on stderr at most every 10 s).
Result<std::unique_ptr<StreamOutput>> MakeOscOutput(const std::string& host_port);

// ZeroMQ PUB bound at `endpoint` (e.g. "tcp://127.0.0.1:5555"; a port "*"
// picks a free one, which name() then shows); messages of two parts, topic
// "frame" and the binary v1 payload, and topic "description" with the
// names as JSON on the first frame, when they change and every second
// (docs/streams.md). A subscriber that does not read loses messages (the
// socket's send limit), never holds the sender.
Result<std::unique_ptr<StreamOutput>> MakeZmqOutput(const std::string& endpoint);

// The encodings, for the outputs and their tests. `sent_us` is the send
// instant written into the message.
std::string EncodeZmqFrame(const StreamFrame& frame, std::int64_t sent_us);
// The same into `out`, whose capacity is reused from frame to frame.
void EncodeZmqFrame(const StreamFrame& frame, std::int64_t sent_us, std::string* out);
// The "description" message: {"schema":1,"markers":[..],"bodies":[..],"joints":[..]};
// empty lists for a null description.
std::string EncodeZmqDescription(const StreamDescription* description);

// Largest OSC bundle sent in one UDP datagram: a frame set that needs more
// goes out as several bundles, each starting with its own /mocap/frame.
inline constexpr std::size_t kOscMaxBundleBytes = 60000;
// The frame set's OSC bundles (serialised, each at most `max_bundle_bytes`
// unless one message alone is larger).
std::vector<std::string> EncodeOscBundles(const StreamFrame& frame, std::int64_t sent_us,
                                          std::size_t max_bundle_bytes = kOscMaxBundleBytes);

}  // namespace mocap::live
