// The real V4L2 source against an emulated capture device under umockdev,
// streaming with MMAP buffers (through the preload shim linked into this
// binary) and with USERPTR buffers.
#include "mocap/capture/v4l2_source.h"

#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "mocap/capture/internal/pixel_conversion.h"
#include "mocap/testing/emulated_v4l2.h"
#include "mocap/testing/v4l2_mmap_shim.h"

namespace mocap::capture {
namespace {

using namespace std::chrono_literals;
using mocap::testing::EmulatedV4l2;
using mocap::testing::EmulatedV4l2Config;
using mocap::testing::V4l2Fourcc;

V4l2Options EmulatedOptions(V4l2IoMethod io_method = V4l2IoMethod::kMmap) {
  V4l2Options options;
  options.io_method = io_method;
  options.poll_slice = 1ms;  // the emulated node cannot drive poll() (see emulated_v4l2.h)
  return options;
}

std::uint32_t Memory(V4l2IoMethod io_method) {
  return io_method == V4l2IoMethod::kMmap ? V4L2_MEMORY_MMAP : V4L2_MEMORY_USERPTR;
}

// Prints the status when it is not ok.
#define ASSERT_OK(expr)                                     \
  do {                                                      \
    const Status assert_ok_status = (expr);                 \
    ASSERT_TRUE(assert_ok_status.ok()) << assert_ok_status; \
  } while (false)

std::string IoName(const ::testing::TestParamInfo<V4l2IoMethod>& info) {
  return info.param == V4l2IoMethod::kMmap ? "Mmap" : "UserPtr";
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
  ASSERT_OK(source.Configure(Config(650, 2000, PixelFormat::kY16)));
  EXPECT_EQ(source.config().format.width_px, 640);
  EXPECT_EQ(source.config().format.height_px, 1024);
  EXPECT_EQ(source.config().format.pixel_format, PixelFormat::kY16);
  EXPECT_EQ(source.config().format.stride_bytes, 1280);
  ASSERT_OK(source.Configure(Config(100, 50, PixelFormat::kGrey8)));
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

TEST(V4l2Source, StreamsWithMmapByDefault) {
  EXPECT_EQ(V4l2Options{}.io_method, V4l2IoMethod::kMmap);
}

TEST(V4l2Source, PrefersGreyThenY16ThenY10ThenBayerThenYuyv) {
  struct Case {
    std::vector<std::uint32_t> offered;
    std::uint32_t chosen;
    PixelFormat delivered;
  };
  const std::uint32_t yuyv = V4L2_PIX_FMT_YUYV, mjpg = V4L2_PIX_FMT_MJPEG;
  const std::vector<Case> cases = {
      {{yuyv, V4L2_PIX_FMT_SGRBG8, V4L2_PIX_FMT_Y10, V4L2_PIX_FMT_Y16, V4L2_PIX_FMT_GREY},
       V4L2_PIX_FMT_GREY,
       PixelFormat::kGrey8},
      {{yuyv, V4L2_PIX_FMT_SRGGB8, V4L2_PIX_FMT_Y10, V4L2_PIX_FMT_Y16},
       V4L2_PIX_FMT_Y16,
       PixelFormat::kY16},
      {{yuyv, V4L2_PIX_FMT_SBGGR8, V4L2_PIX_FMT_Y10}, V4L2_PIX_FMT_Y10, PixelFormat::kY10},
      {{mjpg, yuyv, V4L2_PIX_FMT_SGBRG8}, V4L2_PIX_FMT_SGBRG8, PixelFormat::kGrey8},
      {{mjpg, yuyv}, yuyv, PixelFormat::kGrey8},
  };
  for (const Case& c : cases) {
    EmulatedV4l2Config config;
    config.formats = c.offered;
    EmulatedV4l2 device(config);
    V4l2Source source("/dev/video0", CameraId("cam-a"), 0, EmulatedOptions());
    ASSERT_TRUE(source.Open().ok());
    const Status status = source.Configure(StreamConfig{});  // the camera's own size
    ASSERT_TRUE(status.ok()) << status;
    EXPECT_EQ(source.camera_fourcc(), c.chosen) << ::testing::Message() << std::hex << c.chosen;
    EXPECT_EQ(device.state().fourcc, c.chosen);
    EXPECT_EQ(source.config().format.pixel_format, c.delivered);
    EXPECT_EQ(source.config().format.width_px, 640);
    EXPECT_EQ(source.config().format.height_px, 480);
  }
}

TEST(V4l2Source, GreyFromACameraWithoutGreyFormatsIsConverted) {
  EmulatedV4l2Config config;
  config.formats = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_SGRBG8};
  EmulatedV4l2 device(config);
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, EmulatedOptions());
  ASSERT_TRUE(source.Open().ok());
  ASSERT_OK(source.Configure(Config(320, 240, PixelFormat::kGrey8)));
  EXPECT_EQ(source.camera_fourcc(), V4L2_PIX_FMT_SGRBG8);
  EXPECT_EQ(source.config().format.pixel_format, PixelFormat::kGrey8);
  EXPECT_EQ(source.config().format.stride_bytes, 320);  // our grey rows, not the camera's
  // Conversions only make 8-bit grey: Y16 is refused naming what is offered.
  const Status y16 = source.Configure(Config(320, 240, PixelFormat::kY16));
  EXPECT_EQ(y16.code(), ErrorCode::kInvalidArgument) << y16;
  EXPECT_NE(y16.message().find("YUYV, GRBG"), std::string::npos) << y16;
}

TEST(V4l2Source, GreyFromACameraWithOnlySixteenBitGreyTakesItAsItIs) {
  EmulatedV4l2Config config;
  config.formats = {V4L2_PIX_FMT_Y16};
  EmulatedV4l2 device(config);
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, EmulatedOptions());
  ASSERT_TRUE(source.Open().ok());
  ASSERT_OK(source.Configure(Config(320, 240, PixelFormat::kGrey8)));
  EXPECT_EQ(source.camera_fourcc(), V4L2_PIX_FMT_Y16);
  EXPECT_EQ(source.config().format.pixel_format, PixelFormat::kY16);  // no precision thrown away
  EXPECT_EQ(source.config().format.width_px, 320);
}

TEST(V4l2Source, RefusesACameraWithoutAUsableFormat) {
  EmulatedV4l2Config config;
  config.formats = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_H264};
  EmulatedV4l2 device(config);
  V4l2Source source("/dev/video0", CameraId("cam-z"), 0, EmulatedOptions());
  ASSERT_TRUE(source.Open().ok());
  const Status status = source.Configure(StreamConfig{});
  EXPECT_EQ(status.code(), ErrorCode::kUnsupported);
  for (const char* what : {"cam-z", "/dev/video0", "offers MJPG, H264", "YUYV"}) {
    EXPECT_NE(status.message().find(what), std::string::npos)
        << ::testing::Message() << "no '" << what << "' in: " << status;
  }
  EXPECT_EQ(source.state(), SourceState::kOpen);
}

TEST(V4l2Source, RefusesBayerGainsOutOfRange) {
  EmulatedV4l2 device;
  V4l2Options options = EmulatedOptions();
  options.bayer_gains.red = 5.0;
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, options);
  ASSERT_TRUE(source.Open().ok());
  const Status status = source.Configure(StreamConfig{});
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument) << status;
  EXPECT_NE(status.message().find("cam-a"), std::string::npos) << status;
}

TEST(V4l2Source, MmapRefusedByTheDriverIsAClearError) {
  EmulatedV4l2Config config;
  config.supports_mmap = false;
  EmulatedV4l2 device(config);
  V4l2Source source("/dev/video0", CameraId("cam-m"), 0, EmulatedOptions(V4l2IoMethod::kMmap));
  ASSERT_TRUE(source.Open().ok());
  ASSERT_OK(source.Configure(Config(64, 8, PixelFormat::kGrey8)));
  const Status status = source.Start();
  EXPECT_EQ(status.code(), ErrorCode::kUnsupported) << status;
  EXPECT_NE(status.message().find("VIDIOC_REQBUFS (MMAP)"), std::string::npos) << status;
  EXPECT_NE(status.message().find("cam-m"), std::string::npos) << status;
  EXPECT_EQ(source.state(), SourceState::kConfigured);
  // The same camera streams with USERPTR buffers.
  V4l2Source user("/dev/video0", CameraId("cam-m"), 0, EmulatedOptions(V4l2IoMethod::kUserPtr));
  ASSERT_TRUE(source.Close().ok());
  ASSERT_TRUE(user.Open().ok());
  ASSERT_OK(user.Configure(Config(64, 8, PixelFormat::kGrey8)));
  ASSERT_OK(user.Start());
  device.Produce(1);
  const Result<Frame> frame = user.Next(1s);
  EXPECT_TRUE(frame.ok()) << frame.status();
  EXPECT_TRUE(user.Close().ok());
}

TEST(V4l2Source, MissingGainIsAWarning) {
  EmulatedV4l2Config config;
  config.has_gain = false;
  EmulatedV4l2 device(config);
  V4l2Options options = EmulatedOptions();
  options.gain = 40;
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, options);
  ASSERT_TRUE(source.Open().ok());
  ASSERT_OK(source.Configure(Config(640, 480, PixelFormat::kGrey8)));
  ASSERT_EQ(source.warnings().size(), 1u);
  EXPECT_NE(source.warnings()[0].find("gain"), std::string::npos);
}

// Checks `frame` against the emulator's pattern for its sequence.
void ExpectPattern(const EmulatedV4l2& device, const Frame& frame, std::uint32_t fourcc) {
  const auto expected =
      EmulatedV4l2::Pattern(fourcc, frame.format.width_px, frame.format.height_px,
                            frame.format.stride_bytes, static_cast<std::uint32_t>(frame.sequence));
  ASSERT_EQ(frame.pixels.size(), expected.size());
  EXPECT_TRUE(std::equal(expected.begin(), expected.end(), frame.pixels.begin()))
      << ::testing::Message() << "frame " << frame.sequence << " differs";
  EXPECT_EQ(frame.exposure_start.time_since_epoch().count(),
            device.TimestampNs(static_cast<std::uint32_t>(frame.sequence)) / 1000 * 1000);
}

// Streaming, with either kind of buffer.
class V4l2Streaming : public ::testing::TestWithParam<V4l2IoMethod> {};

INSTANTIATE_TEST_SUITE_P(IoMethods, V4l2Streaming,
                         ::testing::Values(V4l2IoMethod::kMmap, V4l2IoMethod::kUserPtr), IoName);

// Buffers of emulated nodes this process has mapped (through the shim) and not unmapped.
int LiveMappings() { return mocap_v4l2_mmap_shim_live_mappings(); }

TEST_P(V4l2Streaming, StreamsFramesBitExactWithGapsAndRestarts) {
  const V4l2IoMethod io = GetParam();
  const bool mmap = io == V4l2IoMethod::kMmap;
  EmulatedV4l2 device;
  V4l2Source source("/dev/video0", CameraId("cam-a"), 3, EmulatedOptions(io));
  ASSERT_TRUE(source.Open().ok());
  ASSERT_OK(source.Configure(Config(100, 60, PixelFormat::kY16)));
  const std::uint32_t y16 = V4L2_PIX_FMT_Y16;
  const int mapped_before = mocap_v4l2_mmap_shim_total_mappings();
  for (int run = 0; run < 2; ++run) {
    ASSERT_OK(source.Start());
    EXPECT_EQ(device.state().queued, 4);
    EXPECT_EQ(device.state().memory, Memory(io));
    EXPECT_EQ(LiveMappings(), mmap ? 4 : 0);  // MMAP: each buffer mapped once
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
    EXPECT_EQ(device.state().frees, run + 1);
    EXPECT_EQ(LiveMappings(), 0);  // unmapped before REQBUFS(0)
  }
  EXPECT_EQ(device.state().streamon_count, 2);
  EXPECT_EQ(device.state().delivered, 12);
  EXPECT_EQ(mocap_v4l2_mmap_shim_total_mappings() - mapped_before, mmap ? 8 : 0);
}

TEST_P(V4l2Streaming, OnlyQueuedBuffersAreFilled) {
  EmulatedV4l2 device;
  V4l2Source source("/dev/video0", CameraId("cam-a"), 0, EmulatedOptions(GetParam()));
  ASSERT_TRUE(source.Open().ok());
  StreamConfig config = Config(64, 8, PixelFormat::kGrey8);
  config.buffer_count = 2;
  ASSERT_OK(source.Configure(config));
  ASSERT_OK(source.Start());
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

TEST_P(V4l2Streaming, UnplugMidStreamIsUnavailableNamingTheCamera) {
  EmulatedV4l2 device;
  V4l2Source source("/dev/video0", CameraId("left-1"), 0, EmulatedOptions(GetParam()));
  ASSERT_TRUE(source.Open().ok());
  ASSERT_OK(source.Configure(Config(64, 8, PixelFormat::kGrey8)));
  ASSERT_OK(source.Start());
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
  EXPECT_EQ(LiveMappings(), 0);
}

// YUYV: the luma bytes, written into the lent frame.
TEST_P(V4l2Streaming, ConvertsYuyvToGreyExactly) {
  EmulatedV4l2Config config;
  config.formats = {V4L2_PIX_FMT_YUYV};
  EmulatedV4l2 device(config);
  V4l2Source source("/dev/video0", CameraId("cam-y"), 0, EmulatedOptions(GetParam()));
  ASSERT_TRUE(source.Open().ok());
  ASSERT_OK(source.Configure(Config(100, 30, PixelFormat::kGrey8)));
  const FrameFormat format = source.config().format;
  ASSERT_EQ(format.width_px, 96);
  ASSERT_EQ(format.pixel_format, PixelFormat::kGrey8);
  ASSERT_EQ(format.stride_bytes, 96);
  const int camera_stride = device.BytesPerLine();
  ASSERT_EQ(camera_stride, 192);
  ASSERT_OK(source.Start());
  device.Produce(3);
  const std::uint8_t* previous = nullptr;
  for (int i = 0; i < 3; ++i) {
    const Result<Frame> frame = source.Next(1s);
    ASSERT_TRUE(frame.ok()) << frame.status();
    const auto yuyv = EmulatedV4l2::Pattern(V4L2_PIX_FMT_YUYV, 96, 30, camera_stride,
                                            static_cast<std::uint32_t>(frame->sequence));
    std::vector<std::uint8_t> expected(96 * 30);
    ASSERT_TRUE(
        YuyvToGrey(ConstPlane{yuyv, 96, 30, camera_stride}, MutablePlane{expected, 96, 30, 96})
            .ok());
    ASSERT_EQ(frame->pixels.size(), expected.size());
    EXPECT_TRUE(std::equal(expected.begin(), expected.end(), frame->pixels.begin()))
        << ::testing::Message() << "frame " << frame->sequence << " differs";
    EXPECT_NE(frame->pixels.data(), previous);  // each slot converts into its own buffer
    previous = frame->pixels.data();
    EXPECT_EQ(frame->exposure_start.time_since_epoch().count(),
              device.TimestampNs(static_cast<std::uint32_t>(frame->sequence)) / 1000 * 1000);
    source.Release(*frame);
  }
  EXPECT_TRUE(source.Close().ok());
}

// 8-bit Bayer of each pattern: the grey conversion with per-channel gains
// (which make the pattern matter; at unit gains the filter is the same for all).
struct BayerCase {
  std::uint32_t fourcc;
  BayerPattern pattern;
  BayerPattern other;  // a wrong pattern, whose result must differ
};

class V4l2Bayer : public ::testing::TestWithParam<BayerCase> {};

INSTANTIATE_TEST_SUITE_P(
    Patterns, V4l2Bayer,
    ::testing::Values(BayerCase{V4L2_PIX_FMT_SGRBG8, BayerPattern::kGrbg, BayerPattern::kRggb},
                      BayerCase{V4L2_PIX_FMT_SBGGR8, BayerPattern::kBggr, BayerPattern::kRggb},
                      BayerCase{V4L2_PIX_FMT_SGBRG8, BayerPattern::kGbrg, BayerPattern::kGrbg},
                      BayerCase{V4L2_PIX_FMT_SRGGB8, BayerPattern::kRggb, BayerPattern::kBggr}),
    [](const ::testing::TestParamInfo<BayerCase>& bayer) {
      std::string name;
      for (int i = 0; i < 4; ++i) name += static_cast<char>((bayer.param.fourcc >> (8 * i)) & 0xff);
      return name;
    });

TEST_P(V4l2Bayer, ConvertsToGreyExactly) {
  const BayerCase& c = GetParam();
  EmulatedV4l2Config config;
  config.formats = {V4L2_PIX_FMT_MJPEG, c.fourcc};
  EmulatedV4l2 device(config);
  V4l2Options options = EmulatedOptions();
  options.bayer_gains = BayerGains{1.5, 1.0, 0.75};
  V4l2Source source("/dev/video0", CameraId("cam-b"), 1, options);
  ASSERT_TRUE(source.Open().ok());
  // 61 rows: the driver rounds to whole 2x2 cells.
  ASSERT_OK(source.Configure(Config(100, 61, PixelFormat::kGrey8)));
  EXPECT_EQ(source.camera_fourcc(), c.fourcc);
  const FrameFormat format = source.config().format;
  ASSERT_EQ(format.width_px, 96);
  ASSERT_EQ(format.height_px, 60);
  ASSERT_EQ(format.stride_bytes, 96);
  const int camera_stride = device.BytesPerLine();
  ASSERT_EQ(camera_stride, 128);  // padded rows: the conversion must honour the stride
  ASSERT_OK(source.Start());
  device.Produce(3);
  for (int i = 0; i < 3; ++i) {
    if (i == 2) device.Drop(2);
    const Result<Frame> frame = source.Next(1s);
    ASSERT_TRUE(frame.ok()) << frame.status();
    EXPECT_EQ(frame->sequence, i == 2 ? 4 : i);
    const auto mosaic = EmulatedV4l2::Pattern(c.fourcc, 96, 60, camera_stride,
                                              static_cast<std::uint32_t>(frame->sequence));
    std::vector<std::uint8_t> expected(96 * 60), wrong(96 * 60);
    const ConstPlane in{mosaic, 96, 60, camera_stride};
    ASSERT_TRUE(
        BayerToGrey(in, c.pattern, MutablePlane{expected, 96, 60, 96}, options.bayer_gains).ok());
    ASSERT_TRUE(
        BayerToGrey(in, c.other, MutablePlane{wrong, 96, 60, 96}, options.bayer_gains).ok());
    ASSERT_NE(expected, wrong);  // the test can tell the patterns apart
    ASSERT_EQ(frame->pixels.size(), expected.size());
    EXPECT_TRUE(std::equal(expected.begin(), expected.end(), frame->pixels.begin()))
        << ::testing::Message() << "frame " << frame->sequence << " differs";
    source.Release(*frame);
  }
  ASSERT_TRUE(source.Stop().ok());
  EXPECT_EQ(device.state().frees, 1);
  EXPECT_EQ(LiveMappings(), 0);
}

// The emulated device against an independent client: v4l2-ctl (v4l-utils)
// streaming inside the testbed with USERPTR buffers, or with MMAP buffers
// through the shim preloaded into it.
class EmulatedV4l2Client : public ::testing::TestWithParam<V4l2IoMethod> {};

INSTANTIATE_TEST_SUITE_P(IoMethods, EmulatedV4l2Client,
                         ::testing::Values(V4l2IoMethod::kMmap, V4l2IoMethod::kUserPtr), IoName);

TEST_P(EmulatedV4l2Client, StreamsToV4l2Ctl) {
  if (std::system("command -v v4l2-ctl >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "v4l2-ctl (Debian v4l-utils) is not installed";
  }
  const bool mmap = GetParam() == V4l2IoMethod::kMmap;
  EmulatedV4l2 device;
  device.Produce(5);
  device.MarkReadable();  // v4l2-ctl waits in select() before DQBUF
  const std::string out = device.root_dir() + "/stream.raw";
  // The shim finds the node and its backing file in the environment the
  // emulator set (inherited by the child).
  const std::string preload =
      mmap ? "libumockdev-preload.so.0 " MOCAP_V4L2_MMAP_SHIM_PATH : "libumockdev-preload.so.0";
  const std::string command =
      "LD_PRELOAD='" + preload + "' UMOCKDEV_DIR='" + device.root_dir() +
      "' v4l2-ctl --device /dev/video0 --set-fmt-video=width=64,height=8,pixelformat=GREY" +
      (mmap ? " --stream-mmap=4" : " --stream-user=4") + " --stream-count=5 --stream-to='" + out +
      "' 2>&1";
  const int rc = std::system(command.c_str());
  ASSERT_EQ(rc, 0) << ::testing::Message() << command;
  EXPECT_EQ(device.state().delivered, 5);
  EXPECT_EQ(device.state().memory, Memory(GetParam()));
  EXPECT_FALSE(device.state().streaming);
  EXPECT_EQ(device.state().buffers, 0);  // v4l2-ctl freed them (REQBUFS(0))
  EXPECT_GE(device.state().frees, 1);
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
