// The real V4L2 source against an emulated capture device under umockdev.
#include "mocap/capture/v4l2_source.h"

#include <linux/videodev2.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>

#include <gtest/gtest.h>

#include "mocap/testing/emulated_v4l2.h"

namespace mocap::capture {
namespace {

using namespace std::chrono_literals;
using mocap::testing::EmulatedV4l2;
using mocap::testing::EmulatedV4l2Config;

V4l2Options EmulatedOptions() {
  V4l2Options options;
  options.poll_slice = 1ms;  // the emulated node cannot drive poll() (see emulated_v4l2.h)
  return options;
}

StreamConfig Config(int width, int height, PixelFormat format) {
  StreamConfig config;
  config.format.width_px = width;
  config.format.height_px = height;
  config.format.pixel_format = format;
  config.frame_rate_hz = 100.0;
  config.exposure_us = 2000.0;
  config.buffer_count = 4;
  return config;
}

TEST(V4l2Source, OpensAndQueriesCapabilities) {
  EmulatedV4l2 device;
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, EmulatedOptions());
  ASSERT_TRUE(source.Open().ok());
  EXPECT_EQ(source.card(), "Emulated IR camera");
  EXPECT_EQ(source.driver(), "mocap_emul");
  EXPECT_TRUE(source.Close().ok());
}

TEST(V4l2Source, RefusesADeviceWithoutStreaming) {
  EmulatedV4l2Config config;
  config.streaming_capability = false;
  EmulatedV4l2 device(config);
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, EmulatedOptions());
  const Status status = source.Open();
  EXPECT_EQ(status.code(), ErrorCode::kUnsupported) << status;
  EXPECT_NE(status.message().find("/dev/video0"), std::string::npos) << status;
  EXPECT_NE(status.message().find("not a streaming video capture device"), std::string::npos);
}

TEST(V4l2Source, BadDevicePathIsAClearError) {
  EmulatedV4l2 device;
  V4l2Source source("/dev/video7", CameraId("cam-b"), 0, EmulatedOptions());
  const Status status = source.Open();
  EXPECT_EQ(status.code(), ErrorCode::kNotFound) << status;
  EXPECT_NE(status.message().find("/dev/video7"), std::string::npos) << status;
  EXPECT_NE(status.message().find("cam-b"), std::string::npos) << status;
}

TEST(V4l2Source, NegotiatesTheSizeAndStrideTheDeviceChooses) {
  EmulatedV4l2 device;
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, EmulatedOptions());
  ASSERT_TRUE(source.Open().ok());
  // 650 is rounded down to a multiple of 16; 2000 rows clamped to 1024; rows
  // of 640 * 2 bytes are already 64-byte aligned, so check a padded case too.
  ASSERT_TRUE(source.Configure(Config(650, 2000, PixelFormat::kY16)).ok());
  EXPECT_EQ(source.config().format.width_px, 640);
  EXPECT_EQ(source.config().format.height_px, 1024);
  EXPECT_EQ(source.config().format.pixel_format, PixelFormat::kY16);
  EXPECT_EQ(source.config().format.stride_bytes, 1280);
  ASSERT_TRUE(source.Configure(Config(100, 50, PixelFormat::kGrey8)).ok());
  EXPECT_EQ(source.config().format.width_px, 96);
  EXPECT_EQ(source.config().format.stride_bytes, 128);  // padded by the driver
  EXPECT_DOUBLE_EQ(source.config().frame_rate_hz, 100.0);
  EXPECT_DOUBLE_EQ(source.config().exposure_us, 2000.0);
  const EmulatedV4l2::State state = device.state();
  EXPECT_EQ(state.exposure_auto, V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(state.exposure_absolute, 20);
  EXPECT_EQ(state.interval_num, 1);
  EXPECT_EQ(state.interval_den, 100);
  // Y10 is not offered by this device.
  const Status y10 = source.Configure(Config(640, 480, PixelFormat::kY10));
  EXPECT_EQ(y10.code(), ErrorCode::kInvalidArgument) << y10;
  EXPECT_NE(y10.message().find("GREY, Y16"), std::string::npos) << y10;
}

TEST(V4l2Source, OnlyYuyvIsNotSupportedYet) {
  EmulatedV4l2Config config;
  config.formats = {mocap::testing::V4l2Fourcc('Y', 'U', 'Y', 'V')};
  EmulatedV4l2 device(config);
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, EmulatedOptions());
  ASSERT_TRUE(source.Open().ok());
  const Status status = source.Configure(StreamConfig{});
  EXPECT_EQ(status.code(), ErrorCode::kUnsupported);
  EXPECT_NE(status.message().find("format not supported yet"), std::string::npos) << status;
  EXPECT_NE(status.message().find("YUYV"), std::string::npos) << status;
}

TEST(V4l2Source, MissingGainIsAWarning) {
  EmulatedV4l2Config config;
  config.has_gain = false;
  EmulatedV4l2 device(config);
  V4l2Options options = EmulatedOptions();
  options.gain = 40;
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, options);
  ASSERT_TRUE(source.Open().ok());
  ASSERT_TRUE(source.Configure(Config(640, 480, PixelFormat::kGrey8)).ok());
  ASSERT_EQ(source.warnings().size(), 1u);
  EXPECT_NE(source.warnings()[0].find("gain"), std::string::npos);
}

// Checks `frame` against the emulator's pattern for its sequence.
void ExpectPattern(const EmulatedV4l2& device, const Frame& frame, std::uint32_t fourcc) {
  const auto expected = EmulatedV4l2::Pattern(fourcc, frame.format.width_px,
                                              frame.format.height_px, frame.format.stride_bytes,
                                              static_cast<std::uint32_t>(frame.sequence));
  ASSERT_EQ(frame.pixels.size(), expected.size());
  EXPECT_TRUE(std::equal(expected.begin(), expected.end(), frame.pixels.begin()))
      << ::testing::Message() << "frame " << frame.sequence << " differs";
  EXPECT_EQ(frame.exposure_start.time_since_epoch().count(),
            device.TimestampNs(static_cast<std::uint32_t>(frame.sequence)) / 1000 * 1000);
}

TEST(V4l2Source, StreamsFramesBitExactWithGapsAndRestarts) {
  EmulatedV4l2 device;
  V4l2Source source("/dev/video0", CameraId("cam-a"), 3, EmulatedOptions());
  ASSERT_TRUE(source.Open().ok());
  ASSERT_TRUE(source.Configure(Config(100, 60, PixelFormat::kY16)).ok());
  const std::uint32_t y16 = V4L2_PIX_FMT_Y16;
  for (int run = 0; run < 2; ++run) {
    ASSERT_TRUE(source.Start().ok());
    EXPECT_EQ(device.state().queued, 4);
    // Nothing produced yet: a timeout, not an error.
    const Result<Frame> none = source.Next(5ms);
    ASSERT_FALSE(none.ok());
    EXPECT_EQ(none.status().code(), ErrorCode::kTimeout) << none.status();
    device.Produce(6);
    std::vector<std::int64_t> sequences;
    for (int i = 0; i < 6; ++i) {
      if (i == 3) device.Drop(5);
      const Result<Frame> frame = source.Next(1s);
      ASSERT_TRUE(frame.ok()) << frame.status();
      EXPECT_EQ(frame->camera, 3);
      ExpectPattern(device, *frame, y16);
      sequences.push_back(frame->sequence);
      source.Release(*frame);
    }
    const std::int64_t first = sequences.front();
    EXPECT_EQ(sequences, (std::vector<std::int64_t>{first, first + 1, first + 2, first + 8,
                                                    first + 9, first + 10}));
    ASSERT_TRUE(source.Stop().ok());
    EXPECT_FALSE(device.state().streaming);
    EXPECT_EQ(device.state().buffers, 0);  // REQBUFS(0)
  }
  EXPECT_EQ(device.state().streamon_count, 2);
  EXPECT_EQ(device.state().delivered, 12);
}

TEST(V4l2Source, OnlyQueuedBuffersAreFilled) {
  EmulatedV4l2 device;
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, EmulatedOptions());
  ASSERT_TRUE(source.Open().ok());
  StreamConfig config = Config(64, 8, PixelFormat::kGrey8);
  config.buffer_count = 2;
  ASSERT_TRUE(source.Configure(config).ok());
  ASSERT_TRUE(source.Start().ok());
  device.Produce(3);
  const Result<Frame> a = source.Next(1s);
  const Result<Frame> b = source.Next(1s);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NE(a->buffer, b->buffer);
  const Result<Frame> c = source.Next(5ms);  // both lent out: the device cannot fill
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), ErrorCode::kFailedPrecondition) << c.status();
  source.Release(*a);
  const Result<Frame> d = source.Next(1s);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->buffer, a->buffer);
  ExpectPattern(device, *d, V4L2_PIX_FMT_GREY);
  EXPECT_TRUE(source.Close().ok());
}

TEST(V4l2Source, UnplugMidStreamIsUnavailableNamingTheCamera) {
  EmulatedV4l2 device;
  V4l2Source source("/dev/video0", CameraId("left-1"), 0, EmulatedOptions());
  ASSERT_TRUE(source.Open().ok());
  ASSERT_TRUE(source.Configure(Config(64, 8, PixelFormat::kGrey8)).ok());
  ASSERT_TRUE(source.Start().ok());
  device.Produce(10);
  const Result<Frame> frame = source.Next(1s);
  ASSERT_TRUE(frame.ok()) << frame.status();
  source.Release(*frame);
  device.Unplug();
  const Result<Frame> gone = source.Next(1s);
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.status().code(), ErrorCode::kUnavailable) << gone.status();
  EXPECT_NE(gone.status().message().find("left-1"), std::string::npos) << gone.status();
  EXPECT_NE(gone.status().message().find("/dev/video0"), std::string::npos) << gone.status();
  EXPECT_EQ(source.Close().code(), ErrorCode::kUnavailable);
  EXPECT_EQ(source.state(), SourceState::kClosed);
}

// The emulated device against an independent client: v4l2-ctl (v4l-utils)
// streaming with USERPTR buffers inside the testbed.
TEST(EmulatedV4l2, StreamsToV4l2Ctl) {
  if (std::system("command -v v4l2-ctl >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "v4l2-ctl (Debian v4l-utils) is not installed";
  }
  EmulatedV4l2 device;
  device.Produce(5);
  device.MarkReadable();  // v4l2-ctl waits in select() before DQBUF
  const std::string out = device.root_dir() + "/stream.raw";
  const std::string command =
      "LD_PRELOAD=libumockdev-preload.so.0 UMOCKDEV_DIR='" + device.root_dir() +
      "' v4l2-ctl --device /dev/video0 --set-fmt-video=width=64,height=8,pixelformat=GREY"
      " --stream-user=4 --stream-count=5 --stream-to='" + out + "' 2>&1";
  const int rc = std::system(command.c_str());
  ASSERT_EQ(rc, 0) << ::testing::Message() << command;
  EXPECT_EQ(device.state().delivered, 5);
  FILE* file = std::fopen(out.c_str(), "rb");
  ASSERT_NE(file, nullptr);
  std::vector<std::uint8_t> data(64 * 8 * 5 + 1);
  const std::size_t got = std::fread(data.data(), 1, data.size(), file);
  std::fclose(file);
  ASSERT_EQ(got, 64u * 8u * 5u);
  for (std::uint32_t s = 0; s < 5; ++s) {
    const auto expected = EmulatedV4l2::Pattern(V4L2_PIX_FMT_GREY, 64, 8, 64, s);
    EXPECT_TRUE(std::equal(expected.begin(), expected.end(), data.begin() + s * 512))
        << ::testing::Message() << "frame " << s;
  }
}

}  // namespace
}  // namespace mocap::capture
