// The FrameSource state machine, on a minimal in-test camera.
#include "mocap/capture/frame_source.h"

#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mocap::capture {
namespace {

using ::testing::HasSubstr;

// Delivers `frames` frames of a constant image, then end of stream.
class CountingSource : public FrameSource {
 public:
  explicit CountingSource(int frames) : FrameSource(CameraId("fake-0")), frames_(frames) {}
  int opened = 0, started = 0, stopped = 0, closed = 0;
  std::vector<int> released;

 private:
  Status DoOpen() override {
    ++opened;
    return Status::Ok();
  }
  Status DoConfigure(StreamConfig& config) override {
    config.format.stride_bytes = config.format.width_px;
    if (config.format.pixel_format != PixelFormat::kGrey8) {
      return InvalidArgumentError("fake camera: GREY only");
    }
    pixels_.assign(config.format.size_bytes(), 7);
    return Status::Ok();
  }
  Status DoStart() override {
    ++started;
    return Status::Ok();
  }
  Result<Frame> DoNext(std::chrono::nanoseconds) override {
    if (next_ >= frames_) return Status(ErrorCode::kNotFound, "end");
    Frame frame;
    frame.sequence = next_++;
    frame.format = config().format;
    frame.pixels = pixels_;
    frame.buffer = 0;
    return frame;
  }
  void DoRelease(int buffer) override { released.push_back(buffer); }
  Status DoStop() override {
    ++stopped;
    return Status::Ok();
  }
  void DoClose() override { ++closed; }

  int frames_;
  int next_ = 0;
  std::vector<std::uint8_t> pixels_;
};

StreamConfig Vga() {
  StreamConfig config;
  config.format = {640, 480, PixelFormat::kGrey8, 0};
  return config;
}

TEST(FrameSourceTest, RunsThroughTheStates) {
  CountingSource source(2);
  EXPECT_EQ(source.state(), SourceState::kClosed);
  ASSERT_TRUE(source.Open().ok());
  ASSERT_TRUE(source.Configure(Vga()).ok());
  EXPECT_EQ(source.config().format.stride_bytes, 640);
  ASSERT_TRUE(source.Start().ok());
  EXPECT_EQ(source.state(), SourceState::kStreaming);
  auto frame = source.Next(std::chrono::milliseconds(1));
  ASSERT_TRUE(frame.ok());
  EXPECT_EQ(frame->pixels.size(), 640u * 480u);
  source.Release(*frame);
  EXPECT_EQ(source.released, std::vector<int>{0});
  ASSERT_TRUE(source.Next(std::chrono::milliseconds(1)).ok());
  EXPECT_EQ(source.Next(std::chrono::milliseconds(1)).status().code(), ErrorCode::kNotFound);
  ASSERT_TRUE(source.Stop().ok());
  EXPECT_EQ(source.state(), SourceState::kConfigured);
  ASSERT_TRUE(source.Start().ok());  // restart after a stop
  ASSERT_TRUE(source.Close().ok());  // close while streaming stops first
  EXPECT_EQ(source.stopped, 2);
  EXPECT_EQ(source.closed, 1);
  EXPECT_EQ(source.state(), SourceState::kClosed);
}

TEST(FrameSourceTest, WrongStateNamesTheState) {
  CountingSource source(1);
  Status status = source.Start();
  EXPECT_EQ(status.code(), ErrorCode::kFailedPrecondition);
  EXPECT_THAT(status.message(), HasSubstr("fake-0"));
  EXPECT_THAT(status.message(), HasSubstr("closed"));
  EXPECT_THAT(source.Next(std::chrono::milliseconds(1)).status().message(), HasSubstr("streaming"));
  EXPECT_FALSE(source.Configure(Vga()).ok());
  EXPECT_FALSE(source.Close().ok());
  ASSERT_TRUE(source.Open().ok());
  EXPECT_THAT(source.Open().message(), HasSubstr("open"));
  EXPECT_THAT(source.Stop().message(), HasSubstr("open"));
  EXPECT_EQ(source.opened, 1);
  EXPECT_EQ(source.started, 0);
}

TEST(FrameSourceTest, BadConfigurationIsRefusedAndStateKept) {
  CountingSource source(1);
  ASSERT_TRUE(source.Open().ok());
  StreamConfig config = Vga();
  config.format.pixel_format = PixelFormat::kY16;
  EXPECT_THAT(source.Configure(config).message(), HasSubstr("GREY only"));
  EXPECT_EQ(source.state(), SourceState::kOpen);
  config = Vga();
  config.buffer_count = 0;
  EXPECT_THAT(source.Configure(config).message(), HasSubstr("buffer_count"));
  config = Vga();
  config.format.width_px = -4;
  EXPECT_FALSE(source.Configure(config).ok());
  EXPECT_EQ(source.state(), SourceState::kOpen);
  ASSERT_TRUE(source.Configure(Vga()).ok());
  ASSERT_TRUE(source.Configure(Vga()).ok());  // reconfiguring is allowed
}

TEST(FrameFormatTest, PixelFormatsAndValidation) {
  EXPECT_EQ(BitsPerPixel(PixelFormat::kY10), 10);
  EXPECT_EQ(BytesPerPixel(PixelFormat::kY10), 2);
  EXPECT_EQ(MaxPixelValue(PixelFormat::kGrey8), 255);
  EXPECT_EQ(MaxPixelValue(PixelFormat::kY16), 65535);
  for (PixelFormat f : {PixelFormat::kGrey8, PixelFormat::kY10, PixelFormat::kY16}) {
    auto parsed = ParsePixelFormat(PixelFormatName(f));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, f);
  }
  EXPECT_FALSE(ParsePixelFormat("RGB3").ok());
  EXPECT_FALSE(ValidateFrameFormat({640, 480, PixelFormat::kY16, 640}).ok());
  EXPECT_TRUE(ValidateFrameFormat({640, 480, PixelFormat::kY16, 1280}).ok());
}

}  // namespace
}  // namespace mocap::capture
