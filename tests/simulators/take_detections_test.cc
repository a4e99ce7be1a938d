#include "mocap/simulators/take_detections.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>

#include "mocap/simulators/frame_source.h"
#include "mocap/simulators/props.h"
#include "mocap/simulators/take_writer.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::simulators {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

capture::FrameSet Set(std::int64_t index, double time_s) {
  capture::FrameSet set;
  set.index = index;
  set.time = HostTime(
      std::chrono::duration_cast<HostTime::duration>(std::chrono::duration<double>(time_s)));
  return set;
}

TEST(TakeRateHzTest, NominalRateWins) {
  TakeDetections detections;
  detections.frame_rate_hz = 240.0;
  detections.sets = {Set(0, 0.0), Set(1, 0.1)};
  auto rate = TakeRateHz(detections);
  ASSERT_TRUE(rate.ok());
  EXPECT_DOUBLE_EQ(*rate, 240.0);
}

TEST(TakeRateHzTest, MedianSpacingPerIndexWithoutANominalRate) {
  TakeDetections detections;
  // 100 Hz with a skipped set (index 2) and one late set: the median holds.
  detections.sets = {Set(0, 0.00), Set(1, 0.01), Set(3, 0.03), Set(4, 0.04), Set(5, 0.058)};
  auto rate = TakeRateHz(detections);
  ASSERT_TRUE(rate.ok()) << rate.status();
  EXPECT_NEAR(*rate, 100.0, 1e-6);
}

TEST(TakeRateHzTest, TooFewSetsNameTheSource) {
  TakeDetections detections;
  detections.source = "take/detections.csv";
  detections.sets = {Set(0, 0.0)};
  auto rate = TakeRateHz(detections);
  ASSERT_FALSE(rate.ok());
  EXPECT_THAT(rate.status().message(), HasSubstr("take/detections.csv: cannot tell"));
}

TEST(SetTimesSTest, SecondsFromTheOrigin) {
  TakeDetections detections;
  detections.origin = Set(0, 1.0).time;
  detections.sets = {Set(0, 1.0), Set(1, 1.25)};
  const std::vector<double> times = SetTimesS(detections);
  ASSERT_EQ(times.size(), 2u);
  EXPECT_NEAR(times[0], 0.0, 1e-9);
  EXPECT_NEAR(times[1], 0.25, 1e-9);
}

TEST(ToBlobFramesTest, SlotsBecomeRigCameraIndicesAndAbsentSlotsAreLeftOut) {
  TakeDetections detections;
  detections.cameras = {CameraId("b"), CameraId("a")};
  capture::FrameSet set = Set(7, 0.0);
  set.cameras.resize(2);
  set.cameras[0].present = true;
  set.cameras[0].skew_s = 0.002;
  set.cameras[0].detections.blobs.push_back({.centroid_px = Eigen::Vector2d(10.0, 20.0)});
  set.cameras[1].present = false;
  detections.sets = {set};
  const std::vector<CameraId> rig = {CameraId("a"), CameraId("b")};
  auto frames = ToBlobFrames(detections, rig);
  ASSERT_TRUE(frames.ok()) << frames.status();
  ASSERT_EQ(frames->size(), 1u);
  EXPECT_EQ((*frames)[0].frame, 7);
  ASSERT_EQ((*frames)[0].views.size(), 1u);
  EXPECT_EQ((*frames)[0].views[0].camera, 1);  // "b" is the rig's second camera
  EXPECT_DOUBLE_EQ((*frames)[0].views[0].time_offset_s, 0.002);
  ASSERT_EQ((*frames)[0].views[0].blobs_px.size(), 1u);
  EXPECT_EQ((*frames)[0].views[0].blobs_px[0], Eigen::Vector2d(10.0, 20.0));
}

TEST(ToBlobFramesTest, ACameraTheRigLacksIsNamed) {
  TakeDetections detections;
  detections.source = "x.csv";
  detections.cameras = {CameraId("a"), CameraId("stray")};
  const std::vector<CameraId> rig = {CameraId("a")};
  auto frames = ToBlobFrames(detections, rig);
  ASSERT_FALSE(frames.ok());
  EXPECT_THAT(frames.status().message(), HasSubstr("camera stray of x.csv is not in the rig"));
}

TEST(LoadTakeDetectionsTest, AFolderWithoutTwoDDataIsNamed) {
  const fs::path dir = fs::temp_directory_path() / "mocap_take_detections_empty";
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto loaded = LoadTakeDetections(dir);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), ErrorCode::kNotFound);
  EXPECT_THAT(loaded.status().message(), HasSubstr(dir.string() + ": no detections.bin"));
  fs::remove_all(dir);
}

TEST(LoadTakeDetectionsTest, ReadsASimulatedTakesDetectionsCsvInRigOrder) {
  const fs::path dir = fs::temp_directory_path() / "mocap_take_detections_sim";
  fs::remove_all(dir);
  VirtualRigOptions rig_options;
  rig_options.num_cameras = 2;
  rig_options.width_px = 320;
  rig_options.height_px = 240;
  auto rig = MakeVirtualRig(rig_options);
  ASSERT_TRUE(rig.ok()) << rig.status();
  WandOptions wand;
  wand.duration_s = 0.5;
  auto track = MakeWandTrack(wand);
  ASSERT_TRUE(track.ok()) << track.status();
  SimulationOptions options;
  options.timing.frame_rate_hz = 50.0;
  options.duration_s = 0.2;
  options.render_images = false;
  auto source = SimulatedFrameSource::Create(rig.value(), track.value(), options);
  ASSERT_TRUE(source.ok()) << source.status();
  TakeWriteOptions write;
  write.write_frames = false;
  write.detections.write = true;
  SceneTruth truth;
  auto summary = WriteSimulatedTake(dir, **source, truth, write);
  ASSERT_TRUE(summary.ok()) << summary.status();

  auto loaded = LoadTakeDetections(dir);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->source, (dir / "detections.csv").string());
  ASSERT_EQ(loaded->cameras.size(), 2u);
  EXPECT_EQ(loaded->cameras[0], rig->cameras[0].id);
  EXPECT_DOUBLE_EQ(loaded->frame_rate_hz, 50.0);
  EXPECT_FALSE(loaded->sets.empty());
  std::int64_t blobs = 0;
  for (const capture::FrameSet& set : loaded->sets) {
    for (const capture::CameraSlot& slot : set.cameras) {
      blobs += static_cast<std::int64_t>(slot.detections.blobs.size());
    }
  }
  EXPECT_EQ(blobs, summary->detections);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mocap::simulators
