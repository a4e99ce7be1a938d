// The real libusb PS3 Eye driver against emulated cameras under umockdev:
// the start-up register writes, frames bit-exact through both libusb bulk
// code paths, six cameras at once, and every fault the bus can throw.
#include "mocap/capture/ps3eye_source.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <chrono>
#include <memory>
#include <vector>

#include "mocap/capture/internal/pixel_conversion.h"
#include "mocap/testing/emulated_ps3eye.h"

namespace mocap::capture {
namespace {

using namespace std::chrono_literals;
using mocap::testing::EmulatedPs3EyeConfig;
using mocap::testing::EmulatedPs3Eyes;

constexpr auto kFrameWait = 5s;  // emulated transfers are slow; tests are driven by count

Ps3EyeOptions Options(int width, int height, ps3eye::OutputFormat format) {
  Ps3EyeOptions options;
  options.mode.width_px = width;
  options.mode.height_px = height;
  options.mode.format = format;
  options.pts_ticks_per_second = 1e6;  // as the emulator's clock
  return options;
}

StreamConfig Rate(double fps) {
  StreamConfig config;
  config.frame_rate_hz = fps;
  config.buffer_count = 6;
  return config;
}

// What the driver must deliver for frame `k`: the emulator's bytes through
// the same conversion a real camera's would take.
std::vector<std::uint8_t> ExpectedGrey(const testing::FrameContent& content, std::int64_t k,
                                       int width, int height, bool yuyv) {
  const std::vector<std::uint8_t> raw = EmulatedPs3Eyes::RawImage(content, k, width, height, yuyv);
  std::vector<std::uint8_t> grey(static_cast<std::size_t>(width) *
                                 static_cast<std::size_t>(height));
  const ConstPlane in{raw, width, height, width * (yuyv ? 2 : 1)};
  const MutablePlane out{grey, width, height, width};
  const Status converted = yuyv ? YuyvToGrey(in, out) : BayerToGrey(in, BayerPattern::kGrbg, out);
  EXPECT_TRUE(converted.ok()) << converted;
  return grey;
}

// Next, failing the test on anything but a frame.
Frame NextFrame(Ps3EyeSource& source) {
  auto frame = source.Next(kFrameWait);
  EXPECT_TRUE(frame.ok()) << frame.status();
  return frame.ok() ? frame.value() : Frame{};
}

void ExpectFrame(Ps3EyeSource& source, const Frame& frame, const testing::FrameContent& content,
                 std::int64_t k, bool yuyv) {
  const int w = source.mode().width_px;
  const int h = source.mode().height_px;
  ASSERT_EQ(frame.pixels.size(), static_cast<std::size_t>(w * h));
  const std::vector<std::uint8_t> expected = ExpectedGrey(content, k, w, h, yuyv);
  EXPECT_TRUE(std::equal(frame.pixels.begin(), frame.pixels.end(), expected.begin()))
      << "camera " << source.id() << " frame " << k << " differs from the emulator's";
  EXPECT_EQ(frame.sequence, k);
}

// Every write of the protocol's start sequence, in order, as the emulated
// bridge and sensor received them (reads and waits leave no write; an update
// writes the bits it sets and keeps the others).
void ExpectStartWrites(const EmulatedPs3Eyes::State& state,
                       const ps3eye::RegisterSequence& sequence) {
  std::size_t w = 0;
  for (std::size_t i = 0; i < sequence.size(); ++i) {
    const ps3eye::RegisterWrite& step = sequence[i];
    if (step.op == ps3eye::RegisterWrite::Op::kRead || step.op == ps3eye::RegisterWrite::Op::kWait)
      continue;
    ASSERT_LT(w, state.writes.size()) << "write " << i << " of the sequence never arrived";
    const auto& got = state.writes[w++];
    const bool sensor = step.target == ps3eye::Target::kSensor;
    EXPECT_EQ(got.sensor, sensor) << "step " << i;
    EXPECT_EQ(got.reg, step.reg) << "step " << i;
    if (step.op == ps3eye::RegisterWrite::Op::kWrite) {
      EXPECT_EQ(got.value, step.value) << "step " << i << " register " << int{step.reg};
    } else {
      EXPECT_EQ(got.value & ~step.keep_mask & 0xFF, step.value) << "step " << i;
    }
  }
  EXPECT_EQ(w, state.writes.size()) << "the driver wrote registers the sequence does not have";
}

TEST(Ps3EyeSource, StartsWithExactlyTheProtocolsRegisterWrites) {
  EmulatedPs3Eyes bus;
  const int cam = bus.Add({});
  Ps3EyeOptions options = Options(640, 480, ps3eye::OutputFormat::kRawBayer);
  options.ir.exposure = 90;
  options.ir.gain = 20;
  Ps3EyeSource source(bus.UsbDevice(cam), CameraId("ps3eye:path:usb-1-1"), 0, options);
  ASSERT_TRUE(source.Open().ok());
  EXPECT_EQ(source.sensor_id(), ps3eye::kOv7725Id);
  StreamConfig config = Rate(60);
  ASSERT_TRUE(source.Configure(config).ok());
  ASSERT_TRUE(source.Start().ok());
  const EmulatedPs3Eyes::State state = bus.state(cam);
  EXPECT_TRUE(state.claimed);
  EXPECT_TRUE(state.streaming);
  EXPECT_EQ(state.width_px, 640);
  EXPECT_EQ(state.height_px, 480);
  EXPECT_FALSE(state.yuyv);
  EXPECT_EQ(state.fps, 60);
  EXPECT_TRUE(state.errors.empty()) << state.errors.front();
  ps3eye::Mode mode = options.mode;
  mode.fps = 60;
  auto expected = ps3eye::FullStartSequence(mode, options.ir);
  ASSERT_TRUE(expected.ok());
  ExpectStartWrites(state, expected.value());
  ASSERT_TRUE(source.Stop().ok());
  EXPECT_FALSE(bus.state(cam).streaming);  // E0=09
  ASSERT_TRUE(source.Close().ok());
  EXPECT_FALSE(bus.state(cam).claimed);
}

// The capabilities a kernel advertises choose how libusb cuts transfers.
class Ps3EyeBulkPath : public ::testing::TestWithParam<std::uint32_t> {};

TEST_P(Ps3EyeBulkPath, FramesArriveBitExactAcrossThePtsWrap) {
  EmulatedPs3Eyes bus;
  EmulatedPs3EyeConfig config;
  config.capabilities = GetParam();
  config.first_pts = 0xFFFFFFFFu - 40000u;  // wraps between frames 2 and 3 at 60 fps
  const int cam = bus.Add(config);
  Ps3EyeSource source(bus.UsbDevice(cam), CameraId("eye"), 3,
                      Options(640, 480, ps3eye::OutputFormat::kRawBayer));
  StreamConfig rate = Rate(60);
  ASSERT_TRUE(source.Open().ok());
  ASSERT_TRUE(source.Configure(rate).ok());
  ASSERT_TRUE(source.Start().ok());
  bus.Produce(cam, 5);
  std::vector<Frame> frames;
  for (int k = 0; k < 5; ++k) {
    frames.push_back(NextFrame(source));
    ExpectFrame(source, frames.back(), {}, k, false);
    EXPECT_EQ(frames.back().camera, 3);
    source.Release(frames.back());
  }
  for (std::size_t k = 1; k < frames.size(); ++k) {
    const double step_s =
        std::chrono::duration<double>(frames[k].exposure_start - frames[k - 1].exposure_start)
            .count();
    EXPECT_NEAR(step_s, 1.0 / 60.0, 2e-6) << "frame " << k;
  }
  EXPECT_EQ(source.stats().payloads.frames_dropped(), 0u);
  const EmulatedPs3Eyes::State state = bus.state(cam);
  if ((GetParam() & testing::kUsbCapBulkScatterGather) != 0) {
    EXPECT_EQ(state.continuation_urbs, 0);
    EXPECT_EQ(state.max_urb_bytes, Ps3EyeOptions{}.transfer_bytes);
  } else {
    // Split into 16 KiB URBs, chained when the kernel can.
    EXPECT_EQ(state.max_urb_bytes, 16384);
    if ((GetParam() & testing::kUsbCapBulkContinuation) != 0) {
      EXPECT_GT(state.continuation_urbs, 0);
    } else {
      EXPECT_EQ(state.continuation_urbs, 0);
    }
  }
  ASSERT_TRUE(source.Stop().ok());
  ASSERT_TRUE(source.Close().ok());
}

INSTANTIATE_TEST_SUITE_P(Capabilities, Ps3EyeBulkPath,
                         ::testing::Values(testing::kUsbCapsScatterGather,
                                           testing::kUsbCapsContinuation, std::uint32_t{0}),
                         [](const ::testing::TestParamInfo<std::uint32_t>& caps) {
                           return caps.param == testing::kUsbCapsScatterGather
                                      ? std::string("ScatterGather")
                                  : caps.param == testing::kUsbCapsContinuation
                                      ? std::string("Continuation")
                                      : std::string("NoCapabilities");
                         });

TEST(Ps3EyeSource, QvgaYuyvAt187FpsIsTheSensorsLumaExactly) {
  EmulatedPs3Eyes bus;
  const int cam = bus.Add({});
  Ps3EyeSource source(bus.UsbDevice(cam), CameraId("eye"), 0,
                      Options(320, 240, ps3eye::OutputFormat::kYuyv));
  StreamConfig rate = Rate(187);
  ASSERT_TRUE(source.Open().ok());
  ASSERT_TRUE(source.Configure(rate).ok());
  EXPECT_EQ(source.config().format, (FrameFormat{320, 240, PixelFormat::kGrey8, 320}));
  ASSERT_TRUE(source.Start().ok());
  EXPECT_EQ(bus.state(cam).fps, 187);
  EXPECT_TRUE(bus.state(cam).yuyv);
  bus.Produce(cam, 3);
  for (int k = 0; k < 3; ++k) {
    const Frame frame = NextFrame(source);
    ExpectFrame(source, frame, {}, k, true);
    std::vector<std::uint8_t> luma;
    EmulatedPs3Eyes::Pattern(k, 320, 240, luma);
    EXPECT_TRUE(std::equal(frame.pixels.begin(), frame.pixels.end(), luma.begin()));
    source.Release(frame);
  }
}

TEST(Ps3EyeSource, SixCamerasStreamAtOnce) {
  EmulatedPs3Eyes bus;
  std::vector<testing::FrameContent> contents;
  std::vector<std::unique_ptr<Ps3EyeSource>> sources;
  for (int c = 0; c < 6; ++c) {
    EmulatedPs3EyeConfig config;
    config.port = "1-" + std::to_string(c + 1);
    config.devnum = 2 + c;
    config.capabilities =
        c % 2 == 0 ? testing::kUsbCapsScatterGather : testing::kUsbCapsContinuation;
    config.content = [c](std::int64_t k, int w, int h, std::vector<std::uint8_t>& grey) {
      EmulatedPs3Eyes::Pattern(k + 100 * c, w, h, grey);
    };
    contents.push_back(config.content);
    const int cam = bus.Add(config);
    sources.push_back(
        std::make_unique<Ps3EyeSource>(bus.UsbDevice(cam), CameraId("eye" + std::to_string(c)), c,
                                       Options(320, 240, ps3eye::OutputFormat::kRawBayer)));
    StreamConfig rate = Rate(120);
    ASSERT_TRUE(sources.back()->Open().ok());
    ASSERT_TRUE(sources.back()->Configure(rate).ok());
  }
  for (auto& source : sources) ASSERT_TRUE(source->Start().ok());
  for (int c = 0; c < 6; ++c) bus.Produce(c, 3);
  for (int k = 0; k < 3; ++k) {
    for (int c = 0; c < 6; ++c) {
      const Frame frame = NextFrame(*sources[static_cast<std::size_t>(c)]);
      ExpectFrame(*sources[static_cast<std::size_t>(c)], frame,
                  contents[static_cast<std::size_t>(c)], k, false);
      EXPECT_EQ(frame.camera, c);
      sources[static_cast<std::size_t>(c)]->Release(frame);
    }
  }
  for (auto& source : sources) ASSERT_TRUE(source->Stop().ok());
}

// A started camera on a fresh bus, for the fault tests.
struct Streaming {
  EmulatedPs3Eyes bus;
  int cam = bus.Add({});
  Ps3EyeSource source{bus.UsbDevice(cam), CameraId("ps3eye:path:usb-1-1"), 0,
                      Options(320, 240, ps3eye::OutputFormat::kRawBayer)};
  Streaming() {
    StreamConfig rate = Rate(100);
    EXPECT_TRUE(source.Open().ok());
    EXPECT_TRUE(source.Configure(rate).ok());
    EXPECT_TRUE(source.Start().ok());
  }
  // The next `count` frames' sequence numbers (each checked bit-exact), then
  // a check that no further frame comes.
  std::vector<std::int64_t> Drain(int count) {
    std::vector<std::int64_t> sequences;
    for (int i = 0; i < count; ++i) {
      auto frame = source.Next(kFrameWait);
      if (!frame.ok()) {
        ADD_FAILURE() << "frame " << i << " of " << count << ": " << frame.status();
        return sequences;
      }
      ExpectFrame(source, frame.value(), {}, frame.value().sequence, false);
      sequences.push_back(frame.value().sequence);
      source.Release(frame.value());
    }
    auto extra = source.Next(100ms);
    EXPECT_EQ(extra.status().code(), ErrorCode::kTimeout) << "a frame more than expected";
    if (extra.ok()) source.Release(extra.value());
    return sequences;
  }
};

TEST(Ps3EyeSource, TransferErrorLosesOnlyTheFrameItHit) {
  Streaming s;
  s.bus.Produce(s.cam, 1);
  EXPECT_EQ(s.Drain(1), (std::vector<std::int64_t>{0}));
  s.bus.FailTransfers(s.cam, 1, EPROTO);
  s.bus.Produce(s.cam, 3);
  // Frame 1 lost its first transfer's bytes: dropped, and its number is
  // skipped so the gap shows as a drop downstream.
  EXPECT_EQ(s.Drain(2), (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(s.source.stats().transfer_errors, 1u);
  EXPECT_EQ(s.source.stats().payloads.frames_dropped(), 1u);
}

TEST(Ps3EyeSource, StalledEndpointIsClearedAndNothingIsLost) {
  Streaming s;
  s.bus.Stall(s.cam);
  s.bus.Produce(s.cam, 3);
  EXPECT_EQ(s.Drain(3), (std::vector<std::int64_t>{0, 1, 2}));
  EXPECT_GE(s.source.stats().stalls, 1u);
  EXPECT_GE(s.bus.state(s.cam).clear_halts, 1);
}

TEST(Ps3EyeSource, ShortFrameAndErrFlagAreDroppedAndCounted) {
  Streaming s;
  s.bus.ShortFrame(s.cam);
  s.bus.Produce(s.cam, 2);
  EXPECT_EQ(s.Drain(1), (std::vector<std::int64_t>{1}));
  EXPECT_EQ(s.source.stats().payloads.dropped_short, 1u);
  s.bus.ErrorFlag(s.cam);
  s.bus.Produce(s.cam, 2);
  EXPECT_EQ(s.Drain(1), (std::vector<std::int64_t>{3}));
  EXPECT_EQ(s.source.stats().payloads.dropped_error, 1u);
}

TEST(Ps3EyeSource, UnplugMidStreamHandsOutWhatArrivedThenReportsTheCamera) {
  EmulatedPs3Eyes bus;
  const int gone = bus.Add({});
  EmulatedPs3EyeConfig other;
  other.port = "1-2";
  other.devnum = 3;
  const int stays = bus.Add(other);
  Ps3EyeSource a(bus.UsbDevice(gone), CameraId("ps3eye:path:usb-1-1"), 0,
                 Options(320, 240, ps3eye::OutputFormat::kRawBayer));
  Ps3EyeSource b(bus.UsbDevice(stays), CameraId("ps3eye:path:usb-1-2"), 1,
                 Options(320, 240, ps3eye::OutputFormat::kRawBayer));
  for (Ps3EyeSource* source : {&a, &b}) {
    StreamConfig rate = Rate(100);
    ASSERT_TRUE(source->Open().ok());
    ASSERT_TRUE(source->Configure(rate).ok());
    ASSERT_TRUE(source->Start().ok());
  }
  bus.Produce(gone, 2);
  const Frame first = NextFrame(a);
  EXPECT_EQ(first.sequence, 0);
  a.Release(first);
  bus.Unplug(gone);
  std::int64_t delivered = 1;
  Status last;
  for (int i = 0; i < 5; ++i) {
    auto next = a.Next(kFrameWait);
    if (!next.ok()) {
      last = next.status();
      break;
    }
    ExpectFrame(a, next.value(), {}, delivered++, false);  // only frames complete before the unplug
    a.Release(next.value());
  }
  EXPECT_EQ(last.code(), ErrorCode::kUnavailable) << last;
  EXPECT_NE(last.message().find("ps3eye:path:usb-1-1"), std::string::npos) << last;
  EXPECT_NE(last.message().find("unplugged"), std::string::npos) << last;
  EXPECT_LE(delivered, 2);
  EXPECT_TRUE(a.Stop().ok());
  EXPECT_TRUE(a.Close().ok());
  // The other camera carries on.
  bus.Produce(stays, 2);
  for (int k = 0; k < 2; ++k) {
    const Frame frame = NextFrame(b);
    ExpectFrame(b, frame, {}, k, false);
    b.Release(frame);
  }
}

TEST(Ps3EyeSource, RefusesBadAddressesWithTheCameraNamed) {
  EmulatedPs3Eyes bus;
  (void)bus.Add({});
  Ps3EyeSource malformed("1-1", CameraId("eye"), 0);
  Status status = malformed.Open();
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument) << status;
  EXPECT_NE(status.message().find("BUS:ADDRESS"), std::string::npos) << status;
  Ps3EyeSource missing("001:099", CameraId("eye"), 0);
  status = missing.Open();
  EXPECT_EQ(status.code(), ErrorCode::kNotFound) << status;
  EXPECT_NE(status.message().find("001:099"), std::string::npos) << status;
  EXPECT_EQ(missing.state(), SourceState::kClosed);
}

TEST(Ps3EyeSource, RatesOutsideTheTableAreRefusedOrRoundedDown) {
  EmulatedPs3Eyes bus;
  const int cam = bus.Add({});
  Ps3EyeSource source(bus.UsbDevice(cam), CameraId("eye"), 0,
                      Options(640, 480, ps3eye::OutputFormat::kRawBayer));
  ASSERT_TRUE(source.Open().ok());
  StreamConfig too_fast = Rate(120);  // VGA stops at 75
  const Status refused = source.Configure(too_fast);
  EXPECT_FALSE(refused.ok());
  StreamConfig rate = Rate(58);
  ASSERT_TRUE(source.Configure(rate).ok());
  EXPECT_LE(source.config().frame_rate_hz, 58.0);
  EXPECT_FALSE(source.warnings().empty());
}

}  // namespace
}  // namespace mocap::capture
