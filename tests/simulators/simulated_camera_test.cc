#include "mocap/simulators/simulated_camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "mocap/simulators/props.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::simulators {
namespace {

using ::testing::HasSubstr;

std::shared_ptr<const SimulatedFrameSource> SmallTake(double drop_probability = 0.0) {
  VirtualRigOptions rig_options;
  rig_options.num_cameras = 2;
  rig_options.width_px = 320;
  rig_options.height_px = 240;
  auto rig = MakeVirtualRig(rig_options);
  auto track = MakeLFrameTrack();
  SimulationOptions options;
  options.timing.frame_rate_hz = 100.0;
  options.timing.drop_probability = drop_probability;
  options.duration_s = 0.1;
  auto take = SimulatedFrameSource::Create(rig.value(), track.value(), options);
  EXPECT_TRUE(take.ok()) << take.status();
  return std::shared_ptr<const SimulatedFrameSource>(std::move(take).value());
}

TEST(SimulatedCameraTest, DeliversItsPlannedFramesWithTimingAndTruth) {
  auto take = SmallTake(0.2);
  auto cameras = MakeSimulatedCameras(take);
  ASSERT_TRUE(cameras.ok()) << cameras.status();
  ASSERT_EQ(cameras->size(), 2u);
  SimulatedCamera& camera = *(*cameras)[1];
  EXPECT_EQ(camera.id().str(), "sim-1");
  ASSERT_TRUE(camera.Open().ok());
  capture::StreamConfig config;  // zero size: the camera's own
  ASSERT_TRUE(camera.Configure(config).ok());
  EXPECT_EQ(camera.config().format.width_px, 320);
  EXPECT_EQ(camera.config().frame_rate_hz, 100.0);
  ASSERT_TRUE(camera.Start().ok());
  std::vector<std::int64_t> sequences;
  while (true) {
    auto frame = camera.Next(std::chrono::milliseconds(10));
    if (!frame.ok()) {
      EXPECT_EQ(frame.status().code(), ErrorCode::kNotFound);
      break;
    }
    EXPECT_EQ(frame->camera, 1);
    EXPECT_EQ(frame->pixels.size(), 320u * 240u);
    EXPECT_EQ(camera.truth(*frame).markers.size(), 4u);  // the whole L-frame in view
    sequences.push_back(frame->sequence);
    camera.Release(*frame);
  }
  // Exactly the plan's frames of camera 1, gaps where it dropped some.
  std::vector<std::int64_t> planned;
  for (const auto& f : take->plan().frames) {
    if (f.camera == 1) planned.push_back(f.sequence);
  }
  EXPECT_EQ(sequences, planned);
  EXPECT_LT(sequences.size(), 10u);
}

TEST(SimulatedCameraTest, RefusesModesItDoesNotHaveAndRunsOutOfBuffers) {
  auto cameras = MakeSimulatedCameras(SmallTake());
  ASSERT_TRUE(cameras.ok());
  SimulatedCamera& camera = *(*cameras)[0];
  ASSERT_TRUE(camera.Open().ok());
  capture::StreamConfig config;
  config.format = {640, 480, capture::PixelFormat::kGrey8, 0};
  EXPECT_THAT(camera.Configure(config).message(), HasSubstr("320x240"));
  config.format = {};
  config.frame_rate_hz = 60.0;
  EXPECT_THAT(camera.Configure(config).message(), HasSubstr("Hz"));
  config.frame_rate_hz = 0.0;
  config.buffer_count = 2;
  ASSERT_TRUE(camera.Configure(config).ok());
  ASSERT_TRUE(camera.Start().ok());
  auto a = camera.Next(std::chrono::milliseconds(1));
  auto b = camera.Next(std::chrono::milliseconds(1));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NE(a->buffer, b->buffer);
  EXPECT_THAT(camera.Next(std::chrono::milliseconds(1)).status().message(), HasSubstr("lent out"));
  camera.Release(*a);
  auto c = camera.Next(std::chrono::milliseconds(1));
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->buffer, a->buffer);
  EXPECT_EQ(c->sequence, b->sequence + 1);
}

TEST(SimulatedCameraTest, RealTimePacingWaitsForArrival) {
  auto cameras = MakeSimulatedCameras(SmallTake(), Pacing::kRealTime);
  ASSERT_TRUE(cameras.ok());
  SimulatedCamera& camera = *(*cameras)[0];
  ASSERT_TRUE(camera.Open().ok());
  ASSERT_TRUE(camera.Configure({}).ok());
  const auto started = HostClock::now();
  ASSERT_TRUE(camera.Start().ok());
  int frames = 0;
  while (true) {
    auto frame = camera.Next(std::chrono::milliseconds(50));
    if (!frame.ok()) break;
    EXPECT_GE(HostClock::now(), frame->arrival);
    camera.Release(*frame);
    ++frames;
  }
  EXPECT_EQ(frames, 10);
  // Ten frames at 100 Hz arrive over at least 90 ms.
  EXPECT_GE(HostClock::now() - started, std::chrono::milliseconds(90));
}

}  // namespace
}  // namespace mocap::simulators
