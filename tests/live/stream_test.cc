#include "mocap/live/stream.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <lo/lo.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <bit>
#include <chrono>
#include <cstring>
#include <functional>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

namespace mocap::live {
namespace {

using std::chrono::seconds;

// Little-endian bytes built with shifts, independently of the encoder's
// memcpy.
class Bytes {
 public:
  Bytes& U(std::uint64_t value, int bytes) {
    for (int i = 0; i < bytes; ++i) text_.push_back(static_cast<char>((value >> (8 * i)) & 0xff));
    return *this;
  }
  Bytes& Zeros(int bytes) {
    text_.append(bytes, '\0');
    return *this;
  }
  Bytes& F(float value) { return U(std::bit_cast<std::uint32_t>(value), 4); }
  Bytes& Text(const char* text) {
    text_ += text;
    return *this;
  }
  const std::string& str() const { return text_; }

 private:
  std::string text_;
};

StreamFrame SmallFrame() {
  StreamFrame frame;
  frame.frame = 7;
  frame.exposure_us = 1'000'000;
  frame.complete_us = 1'000'700;
  StreamMarker marker;
  marker.position_m = {1.5, -2.25, 0.125};
  marker.label = 3;
  marker.body = -1;
  frame.markers.push_back(marker);
  StreamRigidBody body;
  body.id = 2;
  body.state = 1;
  body.markers_used = 4;
  body.position_m = {0.5, 0.25, -1.0};
  body.orientation = Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5);
  body.residual_m = 0.0009765625;
  frame.bodies.push_back(body);
  StreamJoint joint;
  joint.id = 5;
  joint.position_m = {-0.5, 2.0, 3.0};
  frame.joints.push_back(joint);
  auto description = std::make_shared<StreamDescription>();
  description->marker_names = {"a", "b", "c", "d"};
  description->body_names = {"wand", "head", "hand"};
  description->joint_names = {"j0", "j1", "j2", "j3", "j4", "neck"};
  frame.description = description;
  return frame;
}

TEST(StreamZmqTest, FrameLayoutByteForByte) {
  Bytes expected;
  expected.Text("MCAP").U(1, 2).U(56, 2);
  expected.U(7, 8).U(1'000'000, 8).U(1'000'700, 8).U(1'234'567, 8);
  expected.U(1, 4).U(1, 4).U(1, 4).U(0, 4);
  expected.F(1.5f).F(-2.25f).F(0.125f).U(3, 2).U(0xffff, 2);  // label 3, body -1
  expected.U(2, 2).U(1, 1).U(4, 1).F(0.5f).F(0.25f).F(-1.0f);
  expected.F(0.5f).F(0.5f).F(-0.5f).F(0.5f).F(0.0009765625f);  // qw qx qy qz, residual
  expected.U(5, 2).U(0, 2).F(-0.5f).F(2.0f).F(3.0f);
  ASSERT_EQ(expected.str().size(), 56u + 16u + 36u + 16u);
  EXPECT_EQ(EncodeZmqFrame(SmallFrame(), 1'234'567), expected.str());

  std::string reused(1000, 'x');  // a larger buffer shrinks to the payload
  EncodeZmqFrame(SmallFrame(), 1'234'567, &reused);
  EXPECT_EQ(reused, expected.str());
}

TEST(StreamZmqTest, EmptyFrameIsTheHeaderAlone) {
  StreamFrame frame;
  frame.frame = -1;
  const std::string payload = EncodeZmqFrame(frame, 0);
  EXPECT_EQ(payload, Bytes().Text("MCAP").U(1, 2).U(56, 2).U(~0ull, 8).Zeros(40).str());
}

TEST(StreamZmqTest, DescriptionJson) {
  EXPECT_EQ(EncodeZmqDescription(SmallFrame().description.get()),
            R"({"schema":1,"markers":["a","b","c","d"],"bodies":["wand","head","hand"],)"
            R"("joints":["j0","j1","j2","j3","j4","neck"]})");
  EXPECT_EQ(EncodeZmqDescription(nullptr), R"({"schema":1,"markers":[],"bodies":[],"joints":[]})");
}

// One OSC message of a bundle, decoded by liblo.
struct OscMessage {
  std::string path;
  std::string types;
  std::vector<double> numbers;  // i, h and f arguments in order
  std::vector<std::string> strings;
};

std::int32_t BigEndian32(const char* at) {
  std::uint32_t value;
  std::memcpy(&value, at, 4);
  return static_cast<std::int32_t>(ntohl(value));
}

template <typename T>
T Copied(const char* at) {
  T value;
  std::memcpy(&value, at, sizeof(value));
  return value;
}

std::vector<OscMessage> DecodeBundle(std::string bundle) {
  std::vector<OscMessage> messages;
  EXPECT_EQ(bundle.compare(0, 8, std::string("#bundle\0", 8)), 0);
  for (std::size_t at = 16; at + 4 <= bundle.size();) {
    const std::int32_t size = BigEndian32(&bundle[at]);
    int result = 0;
    lo_message message = lo_message_deserialise(&bundle[at + 4], size, &result);
    EXPECT_NE(message, nullptr) << "liblo error " << result;
    if (message == nullptr) return messages;
    OscMessage& decoded = messages.emplace_back();
    decoded.path = &bundle[at + 4];
    decoded.types = lo_message_get_types(message);
    lo_arg** argv = lo_message_get_argv(message);
    for (std::size_t i = 0; i < decoded.types.size(); ++i) {
      // liblo's arguments are 4-byte aligned, its lo_arg union 8: copy them out.
      const char* arg = reinterpret_cast<const char*>(argv[i]);
      const char type = decoded.types[i];
      if (type == 'i') decoded.numbers.push_back(Copied<std::int32_t>(arg));
      if (type == 'h') decoded.numbers.push_back(static_cast<double>(Copied<std::int64_t>(arg)));
      if (type == 'f') decoded.numbers.push_back(Copied<float>(arg));
      if (type == 's') decoded.strings.emplace_back(arg);
    }
    lo_message_free(message);
    at += 4 + size;
  }
  return messages;
}

TEST(StreamOscTest, OneBundleWithEveryMessage) {
  const std::vector<std::string> bundles = EncodeOscBundles(SmallFrame(), 1'234'567);
  ASSERT_EQ(bundles.size(), 1u);
  const std::vector<OscMessage> messages = DecodeBundle(bundles[0]);
  ASSERT_EQ(messages.size(), 4u);
  EXPECT_EQ(messages[0].path, "/mocap/frame");
  EXPECT_EQ(messages[0].types, "hhhhiiii");
  EXPECT_EQ(messages[0].numbers,
            (std::vector<double>{7, 1'000'000, 1'000'700, 1'234'567, 1, 1, 1, 1}));
  EXPECT_EQ(messages[1].path, "/mocap/marker");
  EXPECT_EQ(messages[1].types, "ifffii");
  EXPECT_EQ(messages[1].numbers, (std::vector<double>{0, 1.5, -2.25, 0.125, 3, -1}));
  EXPECT_EQ(messages[2].path, "/mocap/rigidbody");
  EXPECT_EQ(messages[2].types, "isiiffffffff");
  EXPECT_EQ(messages[2].strings, std::vector<std::string>{"hand"});
  EXPECT_EQ(messages[2].numbers,
            (std::vector<double>{2, 1, 4, 0.5, 0.25, -1.0, 0.5, 0.5, -0.5, 0.5, 0.0009765625}));
  EXPECT_EQ(messages[3].path, "/mocap/joint");
  EXPECT_EQ(messages[3].types, "isfff");
  EXPECT_EQ(messages[3].strings, std::vector<std::string>{"neck"});
  EXPECT_EQ(messages[3].numbers, (std::vector<double>{5, -0.5, 2.0, 3.0}));
}

TEST(StreamOscTest, NamesOutOfRangeOrMissingAreEmpty) {
  StreamFrame frame = SmallFrame();
  frame.bodies[0].id = 9;
  frame.description = nullptr;
  const std::vector<OscMessage> messages = DecodeBundle(EncodeOscBundles(frame, 0).at(0));
  ASSERT_EQ(messages.size(), 4u);
  EXPECT_EQ(messages[2].strings, std::vector<std::string>{""});
  EXPECT_EQ(messages[3].strings, std::vector<std::string>{""});
}

TEST(StreamOscTest, LargeFrameSplitsIntoBundlesEachWithItsFrameMessage) {
  StreamFrame frame = SmallFrame();
  frame.markers.assign(3000, frame.markers[0]);
  const std::vector<std::string> bundles = EncodeOscBundles(frame, 5);
  ASSERT_GE(bundles.size(), 3u);
  std::vector<int> seen(3000, 0);
  int bodies = 0;
  int joints = 0;
  for (const std::string& bundle : bundles) {
    EXPECT_LE(bundle.size(), kOscMaxBundleBytes);
    const std::vector<OscMessage> messages = DecodeBundle(bundle);
    ASSERT_FALSE(messages.empty());
    EXPECT_EQ(messages[0].path, "/mocap/frame");
    EXPECT_EQ(messages[0].numbers[4], 3000);  // the frame set's counts, not the bundle's
    for (std::size_t i = 1; i < messages.size(); ++i) {
      EXPECT_NE(messages[i].path, "/mocap/frame");
      if (messages[i].path == "/mocap/marker") ++seen.at(static_cast<int>(messages[i].numbers[0]));
      bodies += messages[i].path == "/mocap/rigidbody";
      joints += messages[i].path == "/mocap/joint";
    }
  }
  EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), 3000);
  EXPECT_EQ(bodies, 1);
  EXPECT_EQ(joints, 1);
}

void ExpectOscError(const std::string& text, const std::string& why) {
  const auto output = MakeOscOutput(text);
  ASSERT_FALSE(output.ok()) << text;
  EXPECT_NE(output.status().message().find("--osc \"" + text + "\""), std::string::npos)
      << output.status();
  EXPECT_NE(output.status().message().find(why), std::string::npos) << output.status();
}

TEST(StreamOscTest, HostPortParsing) {
  ExpectOscError("", "no :PORT");
  ExpectOscError("127.0.0.1", "no :PORT");
  ExpectOscError(":9000", "no host");
  ExpectOscError("[::1]9000", "brackets");
  ExpectOscError("::1:9000", "brackets");
  for (const char* port : {"", "0", "65536", "99999", "-1", "+9000", "9000x", " 9000", "123456"}) {
    ExpectOscError(std::string("127.0.0.1:") + port, "is not a number from 1 to 65535");
  }
  ExpectOscError("no-such-host.invalid:9000", "cannot resolve the host \"no-such-host.invalid\"");

  const auto output = MakeOscOutput("127.0.0.1:9");
  ASSERT_TRUE(output.ok()) << output.status();
  EXPECT_EQ((*output)->name(), "osc udp://127.0.0.1:9");
  EXPECT_TRUE(MakeOscOutput("localhost:65535").ok());
}

// Waits, with a generous deadline (the suite runs under load too), until
// `done` holds.
bool WaitFor(const std::function<bool()>& done, seconds deadline = seconds(60)) {
  const auto until = std::chrono::steady_clock::now() + deadline;
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

bool Drained(const StreamOutput& output) {
  const StreamCounters c = output.Counters();
  return c.sent + c.dropped + c.errors == c.published;
}

// A UDP port on 127.0.0.1 that was free a moment ago (bound, then closed).
struct UdpSocket {
  UdpSocket() : fd(socket(AF_INET, SOCK_DGRAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
    socklen_t size = sizeof(address);
    getsockname(fd, reinterpret_cast<sockaddr*>(&address), &size);
    port = ntohs(address.sin_port);
    timeval timeout{30, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  }
  ~UdpSocket() { Close(); }
  void Close() {
    if (fd >= 0) close(fd);
    fd = -1;
  }
  int fd;
  int port = 0;
};

TEST(StreamOscTest, SendsTheBundlesToARealSocket) {
  UdpSocket receiver;
  const auto output = MakeOscOutput("127.0.0.1:" + std::to_string(receiver.port));
  ASSERT_TRUE(output.ok()) << output.status();
  auto frame = std::make_shared<StreamFrame>(SmallFrame());
  (*output)->Publish(frame);
  std::string datagram(65536, '\0');
  const ssize_t size = recv(receiver.fd, datagram.data(), datagram.size(), 0);
  ASSERT_GT(size, 0);
  datagram.resize(size);
  const std::vector<OscMessage> messages = DecodeBundle(datagram);
  ASSERT_EQ(messages.size(), 4u);
  EXPECT_EQ(messages[0].numbers[0], 7);
  EXPECT_GE(messages[0].numbers[3], frame->complete_us);  // sent_us: stamped now
  ASSERT_TRUE(WaitFor([&] { return Drained(**output); }));
  EXPECT_EQ((*output)->Counters().sent, 1);
}

TEST(StreamOscTest, UnreachablePortCountsErrorsAndGoesOn) {
  UdpSocket closed;
  closed.Close();  // nobody listens there now: ICMP port unreachable
  const auto output = MakeOscOutput("127.0.0.1:" + std::to_string(closed.port));
  ASSERT_TRUE(output.ok()) << output.status();
  auto frame = std::make_shared<StreamFrame>(SmallFrame());
  ASSERT_TRUE(WaitFor([&] {
    (*output)->Publish(frame);
    return (*output)->Counters().errors >= 3;
  }));
  ASSERT_TRUE(WaitFor([&] { return Drained(**output); }));
  const StreamCounters counters = (*output)->Counters();
  EXPECT_GE(counters.errors, 3);
  EXPECT_EQ(counters.sent + counters.dropped + counters.errors, counters.published);
}

TEST(StreamZmqTest, BindErrorsNameTheOptionAndEndpoint) {
  const auto first = MakeZmqOutput("tcp://127.0.0.1:*");
  ASSERT_TRUE(first.ok()) << first.status();
  const std::string bound = (*first)->name().substr(std::string("zmq ").size());
  ASSERT_EQ(bound.rfind("tcp://127.0.0.1:", 0), 0u) << bound;
  EXPECT_NE(bound, "tcp://127.0.0.1:*");

  const auto second = MakeZmqOutput(bound);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), ErrorCode::kUnavailable);
  EXPECT_NE(second.status().message().find("--zmq \"" + bound + "\": cannot bind"),
            std::string::npos)
      << second.status();

  for (const char* bad : {"", "nonsense", "tcp://", "udp://127.0.0.1:5555", "tcp://127.0.0.1:x"}) {
    const auto output = MakeZmqOutput(bad);
    ASSERT_FALSE(output.ok()) << bad;
    EXPECT_NE(output.status().message().find(std::string("--zmq \"") + bad + "\""),
              std::string::npos)
        << output.status();
  }
}

// A subscriber connected and subscribed to everything, which then reads no
// more: what the PUB socket holds for it fills.
struct StalledSubscriber {
  explicit StalledSubscriber(StreamOutput& output) : socket(context, zmq::socket_type::sub) {
    socket.set(zmq::sockopt::linger, 0);
    socket.set(zmq::sockopt::rcvhwm, 16);
    socket.set(zmq::sockopt::subscribe, "");
    socket.connect(output.name().substr(std::string("zmq ").size()));
  }
  // Publishes `frame` until one message arrives: the subscription is then in place.
  bool WaitSubscribed(StreamOutput& output, const std::shared_ptr<const StreamFrame>& frame) {
    return WaitFor([&] {
      output.Publish(frame);
      zmq::message_t message;
      return socket.recv(message, zmq::recv_flags::dontwait).has_value();
    });
  }
  zmq::context_t context;
  zmq::socket_t socket;
};

std::shared_ptr<const StreamFrame> FrameWithMarkers(int markers) {
  auto frame = std::make_shared<StreamFrame>(SmallFrame());
  frame->markers.assign(markers, frame->markers[0]);
  return frame;
}

TEST(StreamZmqTest, PublishNeverWaitsForASubscriberThatNeverReads) {
  const auto output = MakeZmqOutput("tcp://127.0.0.1:*");
  ASSERT_TRUE(output.ok()) << output.status();
  StalledSubscriber subscriber(**output);
  const auto frame = FrameWithMarkers(60);  // 1 KB a message
  ASSERT_TRUE(subscriber.WaitSubscribed(**output, frame));
  ASSERT_TRUE(WaitFor([&] { return Drained(**output); }));
  const StreamCounters before = (*output)->Counters();

  for (int i = 0; i < 10000; ++i) (*output)->Publish(frame);  // every call returns
  ASSERT_TRUE(WaitFor([&] { return Drained(**output); }));
  const StreamCounters after = (*output)->Counters();
  EXPECT_EQ(after.published - before.published, 10000);
  EXPECT_EQ((after.sent + after.dropped) - (before.sent + before.dropped), 10000);
  EXPECT_EQ(after.errors, 0);
}

TEST(StreamZmqTest, TheSocketDropsRatherThanHoldsTheSender) {
  const auto output = MakeZmqOutput("tcp://127.0.0.1:*");
  ASSERT_TRUE(output.ok()) << output.status();
  StalledSubscriber subscriber(**output);
  const auto frame = FrameWithMarkers(1000);  // 16 KB a message, 32 MB in all
  ASSERT_TRUE(subscriber.WaitSubscribed(**output, frame));
  ASSERT_TRUE(WaitFor([&] { return Drained(**output); }));
  const StreamCounters before = (*output)->Counters();

  // One frame at a time, so none is dropped at the queue: far more than the
  // socket and TCP buffers hold, all sent, because the socket drops them.
  for (int i = 0; i < 2000; ++i) {
    (*output)->Publish(frame);
    ASSERT_TRUE(WaitFor([&] { return Drained(**output); })) << "frame " << i;
  }
  const StreamCounters after = (*output)->Counters();
  EXPECT_EQ(after.sent - before.sent, 2000);
  EXPECT_EQ(after.dropped, before.dropped);
  EXPECT_EQ(after.errors, 0);
}

}  // namespace
}  // namespace mocap::live
