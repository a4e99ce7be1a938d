// The ZeroMQ output: a PUB socket, the binary v1 frame payload and the JSON
// description (docs/streams.md has the layout table).
#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <string_view>
#include <utility>
#include <zmq.hpp>

#include "mocap/live/stream.h"
#include "stream_internal.h"

namespace mocap::live {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the payload is little-endian and written as the host stores it");

constexpr std::size_t kHeaderBytes = 56;
constexpr std::size_t kMarkerBytes = 16;
constexpr std::size_t kBodyBytes = 36;
constexpr std::size_t kJointBytes = 16;
// Messages queued per subscriber before the PUB socket drops for it.
constexpr int kSendHighWaterMark = 64;
constexpr std::int64_t kDescriptionIntervalUs = 1'000'000;

// Out-of-range values are clamped to the field's type, not wrapped.
template <typename T, typename V>
T Clamped(V value) {
  using Limits = std::numeric_limits<T>;
  return static_cast<T>(std::clamp<std::int64_t>(value, Limits::min(), Limits::max()));
}

class Writer {
 public:
  explicit Writer(char* at) : at_(at) {}
  template <typename T>
  void Put(T value) {
    std::memcpy(at_, &value, sizeof(value));
    at_ += sizeof(value);
  }
  void PutFloats(const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) Put(static_cast<float>(v[i]));
  }
  const char* at() const { return at_; }

 private:
  char* at_;
};

void PutHeader(const StreamFrame& frame, std::int64_t sent_us, Writer& out) {
  for (char c : std::string_view("MCAP")) out.Put(c);
  out.Put(static_cast<std::uint16_t>(kStreamSchemaVersion));
  out.Put(static_cast<std::uint16_t>(kHeaderBytes));
  out.Put(static_cast<std::int64_t>(frame.frame));
  out.Put(static_cast<std::int64_t>(frame.exposure_us));
  out.Put(static_cast<std::int64_t>(frame.complete_us));
  out.Put(static_cast<std::int64_t>(sent_us));
  out.Put(static_cast<std::uint32_t>(frame.markers.size()));
  out.Put(static_cast<std::uint32_t>(frame.bodies.size()));
  out.Put(static_cast<std::uint32_t>(frame.joints.size()));
  out.Put(std::uint32_t{0});  // reserved
}

void PutBody(const StreamRigidBody& body, Writer& out) {
  out.Put(Clamped<std::uint16_t>(body.id));
  out.Put(Clamped<std::uint8_t>(body.state));
  out.Put(Clamped<std::uint8_t>(body.markers_used));
  out.PutFloats(body.position_m);
  const Eigen::Quaterniond& q = body.orientation;
  for (double c : {q.w(), q.x(), q.y(), q.z(), body.residual_m}) out.Put(static_cast<float>(c));
}

// Sends the frames (and now and then the names) on its PUB socket.
class ZmqSender final : public internal::FrameSender {
 public:
  ZmqSender(zmq::context_t context, zmq::socket_t socket)
      : context_(std::move(context)), socket_(std::move(socket)) {}

  int Send(const StreamFrame& frame, std::int64_t sent_us) override {
    try {
      int error = 0;
      if (DescriptionDue(frame, sent_us)) {
        error = SendMessage("description", EncodeZmqDescription(frame.description.get()));
      }
      EncodeZmqFrame(frame, sent_us, &payload_);
      const int frame_error = SendMessage("frame", payload_);
      return frame_error != 0 ? frame_error : error;
    } catch (const zmq::error_t& e) {
      return e.num();
    }
  }

  std::string ErrorText(int error) const override { return zmq_strerror(error); }

 private:
  bool DescriptionDue(const StreamFrame& frame, std::int64_t now_us) {
    if (described_ && frame.description == description_ &&
        now_us - described_us_ < kDescriptionIntervalUs) {
      return false;
    }
    described_ = true;
    description_ = frame.description;
    described_us_ = now_us;
    return true;
  }

  // A PUB socket drops rather than blocks, so EAGAIN does not come; it
  // would be an error like any other.
  int SendMessage(std::string_view topic, const std::string& payload) {
    if (!socket_.send(zmq::buffer(topic), zmq::send_flags::dontwait | zmq::send_flags::sndmore)) {
      return EAGAIN;
    }
    if (!socket_.send(zmq::buffer(payload), zmq::send_flags::dontwait)) return EAGAIN;
    return 0;
  }

  zmq::context_t context_;  // before the socket: outlives it
  zmq::socket_t socket_;
  std::string payload_;
  bool described_ = false;
  std::shared_ptr<const StreamDescription> description_;  // the one last described
  std::int64_t described_us_ = 0;
};

}  // namespace

void EncodeZmqFrame(const StreamFrame& frame, std::int64_t sent_us, std::string* out) {
  const std::size_t bytes = kHeaderBytes + frame.markers.size() * kMarkerBytes +
                            frame.bodies.size() * kBodyBytes + frame.joints.size() * kJointBytes;
  out->resize(bytes);
  Writer writer(out->data());
  PutHeader(frame, sent_us, writer);
  for (const StreamMarker& marker : frame.markers) {
    writer.PutFloats(marker.position_m);
    writer.Put(Clamped<std::int16_t>(marker.label));
    writer.Put(Clamped<std::int16_t>(marker.body));
  }
  for (const StreamRigidBody& body : frame.bodies) PutBody(body, writer);
  for (const StreamJoint& joint : frame.joints) {
    writer.Put(Clamped<std::uint16_t>(joint.id));
    writer.Put(std::uint16_t{0});  // reserved
    writer.PutFloats(joint.position_m);
  }
  MOCAP_CHECK(writer.at() == out->data() + bytes, "the ZeroMQ payload's size");
}

std::string EncodeZmqFrame(const StreamFrame& frame, std::int64_t sent_us) {
  std::string out;
  EncodeZmqFrame(frame, sent_us, &out);
  return out;
}

std::string EncodeZmqDescription(const StreamDescription* description) {
  static const std::vector<std::string> kNone;
  nlohmann::ordered_json json;
  json["schema"] = kStreamSchemaVersion;
  json["markers"] = description != nullptr ? description->marker_names : kNone;
  json["bodies"] = description != nullptr ? description->body_names : kNone;
  json["joints"] = description != nullptr ? description->joint_names : kNone;
  // A name that is not UTF-8 gets U+FFFD rather than an exception.
  return json.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

Result<std::unique_ptr<StreamOutput>> MakeZmqOutput(const std::string& endpoint) {
  try {
    zmq::context_t context(1);
    zmq::socket_t socket(context, zmq::socket_type::pub);
    socket.set(zmq::sockopt::sndhwm, kSendHighWaterMark);
    socket.set(zmq::sockopt::linger, 0);
    socket.bind(endpoint);
    const std::string bound = socket.get(zmq::sockopt::last_endpoint);
    auto sender = std::make_unique<ZmqSender>(std::move(context), std::move(socket));
    return internal::MakeQueuedOutput("zmq " + bound, std::move(sender));
  } catch (const zmq::error_t& e) {
    std::string message = fmt::format("--zmq \"{}\": cannot bind: {}", endpoint, e.what());
    if (e.num() == EADDRINUSE || e.num() == EADDRNOTAVAIL) return UnavailableError(message);
    return InvalidArgumentError(message + " (expected e.g. tcp://127.0.0.1:5555)");
  }
}

}  // namespace mocap::live
