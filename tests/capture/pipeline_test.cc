// The whole capture pipeline on simulated cameras.
#include "mocap/capture/pipeline.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <mutex>
#include <thread>

#include "mocap/simulators/props.h"
#include "mocap/simulators/simulated_camera.h"
#include "mocap/simulators/virtual_rig.h"
#include "mocap/testing/validation.h"

namespace mocap::capture {
namespace {

using ::testing::HasSubstr;

// Small frames keep most tests fast; full-size ones show real marker images
// (at 320x240 a 14 mm marker 4 m away is under a pixel and is filtered out).
std::shared_ptr<const simulators::SimulatedFrameSource> WandTake(int cameras, double seconds,
                                                                 double drop_probability = 0.0,
                                                                 bool full_size = false) {
  simulators::VirtualRigOptions rig_options;
  rig_options.num_cameras = cameras;
  rig_options.width_px = full_size ? 1280 : 320;
  rig_options.height_px = full_size ? 1024 : 240;
  auto rig = simulators::MakeVirtualRig(rig_options);
  simulators::WandOptions wand;
  wand.duration_s = seconds;
  auto track = simulators::MakeWandTrack(wand);
  simulators::SimulationOptions options;
  options.timing.frame_rate_hz = 100.0;
  options.timing.drop_probability = drop_probability;
  options.render.strobe_ring_radius_m = 0.0;  // only markers in the images
  auto take = simulators::SimulatedFrameSource::Create(rig.value(), track.value(), options);
  EXPECT_TRUE(take.ok()) << take.status();
  return std::shared_ptr<const simulators::SimulatedFrameSource>(std::move(take).value());
}

std::vector<std::unique_ptr<FrameSource>> Cameras(
    const std::shared_ptr<const simulators::SimulatedFrameSource>& take) {
  auto cameras = simulators::MakeSimulatedCameras(take);
  EXPECT_TRUE(cameras.ok()) << cameras.status();
  std::vector<std::unique_ptr<FrameSource>> out;
  for (auto& camera : cameras.value()) out.push_back(std::move(camera));
  return out;
}

PipelineOptions Options() {
  PipelineOptions options;
  options.sync.frame_rate_hz = 100.0;
  options.simulated_time = true;  // the cameras deliver as fast as possible
  return options;
}

void RunToEnd(CapturePipeline& pipeline) {
  ASSERT_TRUE(pipeline.Start().ok());
  // The simulated cameras end by count; the bound only stops a broken run
  // (generous: a sanitizer build beside other work is slow).
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (!pipeline.finished() && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(pipeline.finished());
  pipeline.Stop();
}

TEST(CapturePipelineTest, SixCamerasGiveCompleteSetsWithTheWandMarkers) {
  auto take = WandTake(6, 0.1, 0.0, /*full_size=*/true);
  std::mutex mutex;
  std::vector<FrameSet> sets;
  auto pipeline = CapturePipeline::Create(Cameras(take), Options(), [&](const FrameSet& set) {
    std::lock_guard<std::mutex> lock(mutex);
    sets.push_back(set);
    return Status::Ok();
  });
  ASSERT_TRUE(pipeline.ok()) << pipeline.status();
  RunToEnd(**pipeline);
  const PipelineStats stats = (*pipeline)->Stats();
  ASSERT_EQ(sets.size(), 10u);
  EXPECT_EQ(stats.sets, 10);
  // Each camera's frames are in the sets, in order, none dropped on the way.
  int frames_with_three_blobs = 0;
  int frames = 0;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    EXPECT_EQ(sets[i].index, static_cast<std::int64_t>(i));
    ASSERT_EQ(sets[i].cameras.size(), 6u);
    EXPECT_FALSE(sets[i].partial());
    for (const CameraSlot& slot : sets[i].cameras) {
      EXPECT_EQ(slot.detections.sequence, static_cast<std::int64_t>(i));
      ++frames;
      if (slot.detections.blobs.size() == 3) ++frames_with_three_blobs;
    }
  }
  // The wand's three markers, except where it leaves a camera's view or two
  // markers merge in the image.
  EXPECT_GT(frames_with_three_blobs, frames * 3 / 4);
  for (const CameraPipelineStats& camera : stats.cameras) {
    EXPECT_EQ(camera.frames, 10);
    EXPECT_EQ(camera.queue_drops, 0);
    EXPECT_TRUE(camera.ended);
    EXPECT_EQ(camera.error, "");
  }
  EXPECT_GT(stats.latency_median_us, 0.0);
}

TEST(CapturePipelineTest, DroppedFramesMakePartialSetsAndAreCounted) {
  auto take = WandTake(3, 0.5, 0.1);
  std::int64_t partial = 0;
  auto pipeline = CapturePipeline::Create(Cameras(take), Options(), [&](const FrameSet& set) {
    partial += set.partial() ? 1 : 0;  // sink runs on one thread
    return Status::Ok();
  });
  ASSERT_TRUE(pipeline.ok()) << pipeline.status();
  RunToEnd(**pipeline);
  const PipelineStats stats = (*pipeline)->Stats();
  EXPECT_EQ(stats.sets, 50);
  EXPECT_GT(partial, 0);
  std::int64_t dropped = 0;
  for (const auto& camera : stats.sync.cameras) dropped += camera.dropped;
  // Gaps a receiver can see: between each camera's first and last frame.
  std::int64_t gaps = 0;
  for (int c = 0; c < 3; ++c) {
    std::int64_t first = -1, last = -1, count = 0;
    for (const auto& f : take->plan().frames) {
      if (f.camera != c) continue;
      if (first < 0 || f.sequence < first) first = f.sequence;
      last = std::max(last, f.sequence);
      ++count;
    }
    gaps += last - first + 1 - count;
  }
  EXPECT_GT(gaps, 0);
  EXPECT_EQ(dropped, gaps);
}

// A camera that fails after a few frames, as an unplugged one does.
class FailingCamera : public FrameSource {
 public:
  FailingCamera(std::unique_ptr<FrameSource> inner, int frames)
      : FrameSource(inner->id()), inner_(std::move(inner)), left_(frames) {}

 private:
  Status DoOpen() override { return inner_->Open(); }
  Status DoConfigure(StreamConfig& config) override {
    MOCAP_RETURN_IF_ERROR(inner_->Configure(config));
    config = inner_->config();
    return Status::Ok();
  }
  Status DoStart() override { return inner_->Start(); }
  Result<Frame> DoNext(std::chrono::nanoseconds timeout) override {
    if (left_-- <= 0) return Status(ErrorCode::kUnavailable, "camera " + id().str() + " unplugged");
    return inner_->Next(timeout);
  }
  void DoRelease(int buffer) override {
    Frame frame;
    frame.buffer = buffer;
    inner_->Release(frame);
  }
  Status DoStop() override { return inner_->Stop(); }
  void DoClose() override { (void)inner_->Close(); }
  std::unique_ptr<FrameSource> inner_;
  int left_;
};

TEST(CapturePipelineTest, AFailedCameraIsReportedAndTheOthersGoOn) {
  auto take = WandTake(3, 0.5);
  auto cameras = Cameras(take);
  cameras[1] = std::make_unique<FailingCamera>(std::move(cameras[1]), 10);
  std::vector<int> present_per_set;
  auto pipeline = CapturePipeline::Create(std::move(cameras), Options(), [&](const FrameSet& set) {
    present_per_set.push_back(set.present_count());
    return Status::Ok();
  });
  ASSERT_TRUE(pipeline.ok()) << pipeline.status();
  RunToEnd(**pipeline);
  const PipelineStats stats = (*pipeline)->Stats();
  EXPECT_THAT(stats.cameras[1].error, HasSubstr("unplugged"));
  EXPECT_TRUE(stats.cameras[1].ended);
  EXPECT_EQ(stats.cameras[0].error, "");
  ASSERT_EQ(present_per_set.size(), 50u);
  EXPECT_EQ(present_per_set.front(), 3);
  EXPECT_EQ(present_per_set.back(), 2);
}

// A camera that is not there: Open fails, as for a rig camera not plugged in.
class AbsentCamera : public FrameSource {
 public:
  explicit AbsentCamera(CameraId id) : FrameSource(std::move(id)) {}

 private:
  Status DoOpen() override {
    return Status(ErrorCode::kNotFound, "camera " + id().str() + " not connected");
  }
  Status DoConfigure(StreamConfig&) override { return Status::Ok(); }
  Status DoStart() override { return Status::Ok(); }
  Result<Frame> DoNext(std::chrono::nanoseconds) override { return NotFoundError("no frames"); }
  void DoRelease(int) override {}
  Status DoStop() override { return Status::Ok(); }
  void DoClose() override {}
};

TEST(CapturePipelineTest, ACameraFailingAtStartIsLeftOutOnlyWhenAsked) {
  auto take = WandTake(3, 0.5);
  {
    auto cameras = Cameras(take);
    cameras[2] = std::make_unique<AbsentCamera>(cameras[2]->id());
    auto strict = CapturePipeline::Create(std::move(cameras), Options(), nullptr);
    ASSERT_FALSE(strict.ok());
    EXPECT_THAT(strict.status().message(), HasSubstr("not connected"));
  }
  auto cameras = Cameras(take);
  cameras[2] = std::make_unique<AbsentCamera>(cameras[2]->id());
  PipelineOptions options = Options();
  options.continue_without_failed_cameras = true;
  std::vector<int> present_per_set;
  auto pipeline = CapturePipeline::Create(std::move(cameras), options, [&](const FrameSet& set) {
    present_per_set.push_back(set.present_count());
    return Status::Ok();
  });
  ASSERT_TRUE(pipeline.ok()) << pipeline.status();
  RunToEnd(**pipeline);
  const PipelineStats stats = (*pipeline)->Stats();
  EXPECT_TRUE(stats.cameras[2].failed_at_start);
  EXPECT_THAT(stats.cameras[2].error, HasSubstr("not connected"));
  EXPECT_EQ(stats.cameras[2].frames, 0);
  EXPECT_FALSE(stats.cameras[0].failed_at_start);
  ASSERT_EQ(present_per_set.size(), 50u);
  for (int present : present_per_set) EXPECT_EQ(present, 2);

  // None working: Start says so, and every camera's reason stays in Stats.
  std::vector<std::unique_ptr<FrameSource>> absent;
  absent.push_back(std::make_unique<AbsentCamera>(CameraId("a")));
  absent.push_back(std::make_unique<AbsentCamera>(CameraId("b")));
  auto none = CapturePipeline::Create(std::move(absent), options, nullptr);
  ASSERT_TRUE(none.ok()) << none.status();
  const Status started = (*none)->Start();
  EXPECT_EQ(started.code(), ErrorCode::kUnavailable);
  EXPECT_THAT(started.message(), HasSubstr("no camera could be started"));
  EXPECT_THAT((*none)->Stats().cameras[1].error, HasSubstr("camera b not connected"));
}

TEST(CapturePipelineTest, SinkErrorsAreCountedNotFatal) {
  auto take = WandTake(2, 0.1);
  auto pipeline = CapturePipeline::Create(Cameras(take), Options(),
                                          [](const FrameSet&) { return IoError("disk full"); });
  ASSERT_TRUE(pipeline.ok());
  RunToEnd(**pipeline);
  const PipelineStats stats = (*pipeline)->Stats();
  EXPECT_EQ(stats.sets, 10);
  EXPECT_EQ(stats.sink_errors, 10);
  EXPECT_THAT(stats.sink_error, HasSubstr("disk full"));
}

TEST(CapturePipelineTest, RejectsBadOptions) {
  PipelineOptions options = Options();
  options.buffers_per_camera = 2;
  EXPECT_THAT(
      CapturePipeline::Create(Cameras(WandTake(1, 0.1)), options, nullptr).status().message(),
      HasSubstr("buffers_per_camera"));
  EXPECT_FALSE(CapturePipeline::Create({}, Options(), nullptr).ok());
}

TEST(CapturePipelineTest, ValidatePipelineOptionsNamesTheInvalidField) {
  using Spoil = testing::SpoiledField<PipelineOptions>;
  testing::ExpectErrorsNameFields(
      PipelineOptions{}, ValidatePipelineOptions,
      {
          Spoil{"detection_threads", [](PipelineOptions& o) { o.detection_threads = 65; }},
          Spoil{"frame_queue_capacity", [](PipelineOptions& o) { o.frame_queue_capacity = 0; }},
          Spoil{"buffers_per_camera",
                [](PipelineOptions& o) { o.buffers_per_camera = o.frame_queue_capacity + 1; }},
          Spoil{"buffers_per_camera", [](PipelineOptions& o) { o.buffers_per_camera = 65; }},
          Spoil{"frame_timeout",
                [](PipelineOptions& o) { o.frame_timeout = std::chrono::milliseconds(0); }},
      });
}

}  // namespace
}  // namespace mocap::capture
