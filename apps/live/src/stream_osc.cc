// The OSC output: liblo builds and serialises the bundles (docs/streams.md
// lists the addresses); a connected, non-blocking UDP socket of our own
// sends them. liblo's own sending uses an unconnected blocking socket, which
// neither reports an unreachable port nor promises not to wait.
#include <fmt/format.h>
#include <lo/lo.h>
#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <memory>
#include <string_view>
#include <utility>

#include "mocap/live/stream.h"
#include "stream_internal.h"

namespace mocap::live {
namespace {

// "#bundle\0" and the timetag; each element adds its int32 size.
constexpr std::size_t kBundleHeaderBytes = 16;
constexpr std::size_t kElementSizeBytes = 4;
// OSC's "immediately": LO_TT_IMMEDIATE, which is a C compound literal.
constexpr lo_timetag kImmediate{0U, 1U};

struct BundleFree {
  void operator()(void* bundle) const { lo_bundle_free_recursive(static_cast<lo_bundle>(bundle)); }
};
using BundlePtr = std::unique_ptr<void, BundleFree>;

std::int32_t Count(std::size_t n) { return static_cast<std::int32_t>(n); }

const std::string& NameOf(const std::vector<std::string>* names, int id) {
  static const std::string kNone;
  if (names == nullptr || id < 0 || static_cast<std::size_t>(id) >= names->size()) return kNone;
  return (*names)[id];
}

lo_message NewMessage() {
  lo_message message = lo_message_new();
  MOCAP_CHECK(message != nullptr, "lo_message_new: out of memory");
  return message;
}

void AddFloats(lo_message message, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) lo_message_add_float(message, static_cast<float>(v[i]));
}

lo_message FrameMessage(const StreamFrame& frame, std::int64_t sent_us) {
  lo_message message = NewMessage();
  for (std::int64_t us : {frame.frame, frame.exposure_us, frame.complete_us, sent_us}) {
    lo_message_add_int64(message, us);
  }
  lo_message_add_int32(message, Count(frame.markers.size()));
  lo_message_add_int32(message, Count(frame.bodies.size()));
  lo_message_add_int32(message, Count(frame.joints.size()));
  lo_message_add_int32(message, kStreamSchemaVersion);
  return message;
}

lo_message MarkerMessage(const StreamMarker& marker, std::size_t index) {
  lo_message message = NewMessage();
  lo_message_add_int32(message, Count(index));
  AddFloats(message, marker.position_m);
  lo_message_add_int32(message, marker.label);
  lo_message_add_int32(message, marker.body);
  return message;
}

lo_message BodyMessage(const StreamRigidBody& body, const std::string& name) {
  lo_message message = NewMessage();
  lo_message_add_int32(message, body.id);
  lo_message_add_string(message, name.c_str());
  lo_message_add_int32(message, body.state);
  lo_message_add_int32(message, body.markers_used);
  AddFloats(message, body.position_m);
  const Eigen::Quaterniond& q = body.orientation;
  for (double c : {q.w(), q.x(), q.y(), q.z(), body.residual_m}) {
    lo_message_add_float(message, static_cast<float>(c));
  }
  return message;
}

lo_message JointMessage(const StreamJoint& joint, const std::string& name) {
  lo_message message = NewMessage();
  lo_message_add_int32(message, joint.id);
  lo_message_add_string(message, name.c_str());
  AddFloats(message, joint.position_m);
  return message;
}

// Collects a frame set's messages into bundles of at most `max_bytes`, each
// opened by its own /mocap/frame.
class BundleSplitter {
 public:
  BundleSplitter(const StreamFrame& frame, std::int64_t sent_us, std::size_t max_bytes)
      : frame_(frame), sent_us_(sent_us), max_bytes_(max_bytes) {
    Open();
  }

  void Add(const char* path, lo_message message) {
    const std::size_t bytes = kElementSizeBytes + lo_message_length(message, path);
    if (bytes_ + bytes > max_bytes_ && messages_ > 1) {
      Close();
      Open();
    }
    Append(path, message, bytes);
  }

  std::vector<std::string> Finish() {
    Close();
    return std::move(bundles_);
  }

 private:
  void Open() {
    bundle_.reset(lo_bundle_new(kImmediate));
    MOCAP_CHECK(bundle_ != nullptr, "lo_bundle_new: out of memory");
    bytes_ = kBundleHeaderBytes;
    messages_ = 0;
    lo_message frame = FrameMessage(frame_, sent_us_);
    Append("/mocap/frame", frame, kElementSizeBytes + lo_message_length(frame, "/mocap/frame"));
  }

  void Append(const char* path, lo_message message, std::size_t bytes) {
    // The bundle takes a reference; freeing the bundle frees the message.
    if (lo_bundle_add_message(static_cast<lo_bundle>(bundle_.get()), path, message) != 0) {
      lo_message_free(message);
      MOCAP_CHECK(false, "lo_bundle_add_message: out of memory");
    }
    bytes_ += bytes;
    ++messages_;
  }

  void Close() {
    const auto bundle = static_cast<lo_bundle>(bundle_.get());
    std::string& out = bundles_.emplace_back(lo_bundle_length(bundle), '\0');
    std::size_t size = 0;
    lo_bundle_serialise(bundle, out.data(), &size);
    MOCAP_CHECK(size == out.size() && size == bytes_, "the OSC bundle's size");
    bundle_.reset();
  }

  const StreamFrame& frame_;
  const std::int64_t sent_us_;
  const std::size_t max_bytes_;
  BundlePtr bundle_;
  std::size_t bytes_ = 0;  // the open bundle's, serialised
  int messages_ = 0;       // in the open bundle
  std::vector<std::string> bundles_;
};

// Sends each frame set's bundles on a connected UDP socket.
class OscSender final : public internal::FrameSender {
 public:
  explicit OscSender(int fd) : fd_(fd) {}
  ~OscSender() override { ::close(fd_); }
  OscSender(const OscSender&) = delete;
  OscSender& operator=(const OscSender&) = delete;

  // ECONNREFUSED (no one at the port, learnt from the last datagram's
  // ICMP reply) or EAGAIN (the socket buffer is full) fail the frame.
  int Send(const StreamFrame& frame, std::int64_t sent_us) override {
    int error = 0;
    for (const std::string& bundle : EncodeOscBundles(frame, sent_us)) {
      if (::send(fd_, bundle.data(), bundle.size(), MSG_DONTWAIT | MSG_NOSIGNAL) < 0 &&
          error == 0) {
        error = errno;
      }
    }
    return error;
  }

 private:
  const int fd_;
};

struct HostPort {
  std::string host;
  std::string port;  // digits, 1-65535
};

Result<HostPort> ParseHostPort(const std::string& text) {
  const auto bad = [&](std::string_view why) {
    return InvalidArgumentError(
        fmt::format("--osc \"{}\": {} (expected HOST:PORT, e.g. 127.0.0.1:9000)", text, why));
  };
  HostPort target;
  if (!text.empty() && text.front() == '[') {
    const std::size_t close = text.find(']');
    if (close == std::string::npos || text.compare(close + 1, 1, ":") != 0) {
      return bad("an IPv6 address in brackets must be followed by :PORT");
    }
    target.host = text.substr(1, close - 1);
    target.port = text.substr(close + 2);
  } else {
    const std::size_t colon = text.rfind(':');
    if (colon == std::string::npos) return bad("no :PORT");
    target.host = text.substr(0, colon);
    target.port = text.substr(colon + 1);
    if (target.host.find(':') != std::string::npos) {
      return bad("an IPv6 address needs brackets, as in [::1]:9000");
    }
  }
  if (target.host.empty()) return bad("no host");
  const std::string& port = target.port;
  const bool digits =
      !port.empty() && port.size() <= 5 &&
      std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; });
  int number = 0;
  if (digits) std::from_chars(port.data(), port.data() + port.size(), number);
  if (number < 1 || number > 65535) {
    return bad(fmt::format("the port \"{}\" is not a number from 1 to 65535", port));
  }
  target.port = std::to_string(number);
  return target;
}

// A UDP socket connected to the first address of `target` that takes one.
Result<int> ConnectUdp(const std::string& text, const HostPort& target) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_flags = AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const int resolved = ::getaddrinfo(target.host.c_str(), target.port.c_str(), &hints, &found);
  if (resolved != 0) {
    return InvalidArgumentError(fmt::format("--osc \"{}\": cannot resolve the host \"{}\": {}",
                                            text, target.host, ::gai_strerror(resolved)));
  }
  const std::unique_ptr<addrinfo, decltype(&::freeaddrinfo)> addresses(found, &::freeaddrinfo);
  int error = 0;
  for (const addrinfo* a = found; a != nullptr; a = a->ai_next) {
    const int fd =
        ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol);
    if (fd >= 0 && ::connect(fd, a->ai_addr, a->ai_addrlen) == 0) return fd;
    error = errno;
    if (fd >= 0) ::close(fd);
  }
  return UnavailableError(
      fmt::format("--osc \"{}\": cannot open a UDP socket to it: {}", text, std::strerror(error)));
}

}  // namespace

std::vector<std::string> EncodeOscBundles(const StreamFrame& frame, std::int64_t sent_us,
                                          std::size_t max_bundle_bytes) {
  MOCAP_CHECK(max_bundle_bytes >= 512, "an OSC bundle limit below 512 bytes");
  const StreamDescription* names = frame.description.get();
  BundleSplitter splitter(frame, sent_us, max_bundle_bytes);
  for (std::size_t i = 0; i < frame.markers.size(); ++i) {
    splitter.Add("/mocap/marker", MarkerMessage(frame.markers[i], i));
  }
  for (const StreamRigidBody& body : frame.bodies) {
    splitter.Add("/mocap/rigidbody",
                 BodyMessage(body, NameOf(names ? &names->body_names : nullptr, body.id)));
  }
  for (const StreamJoint& joint : frame.joints) {
    splitter.Add("/mocap/joint",
                 JointMessage(joint, NameOf(names ? &names->joint_names : nullptr, joint.id)));
  }
  return splitter.Finish();
}

Result<std::unique_ptr<StreamOutput>> MakeOscOutput(const std::string& host_port) {
  MOCAP_ASSIGN_OR_RETURN(const HostPort target, ParseHostPort(host_port));
  MOCAP_ASSIGN_OR_RETURN(const int fd, ConnectUdp(host_port, target));
  return internal::MakeQueuedOutput("osc udp://" + host_port, std::make_unique<OscSender>(fd));
}

}  // namespace mocap::live
