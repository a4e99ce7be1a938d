// A simulated take read back: what the take writer wrote, the reader returns;
// malformed files are errors naming file:line.
#include "mocap/simulators/take_reader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "mocap/capture/frame_files.h"
#include "mocap/simulators/detection_truth.h"
#include "mocap/simulators/props.h"
#include "mocap/simulators/take_writer.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::simulators {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / ("take_reader_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void Write(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// 0.05 s of L-frame at 100 Hz on two triggered cameras.
fs::path LFrameTake(const std::string& name) {
  const fs::path dir = FreshDir(name);
  VirtualRigOptions rig_options;
  rig_options.num_cameras = 2;
  rig_options.width_px = 320;
  rig_options.height_px = 240;
  SimulationOptions options;
  options.timing.frame_rate_hz = 100.0;
  options.duration_s = 0.05;
  auto source = SimulatedFrameSource::Create(MakeVirtualRig(rig_options).value(),
                                             MakeLFrameTrack().value(), options);
  EXPECT_TRUE(source.ok()) << source.status();
  SceneTruth truth;
  truth.description = "test";
  truth.world_from_lframe = RigidTransform();
  truth.lframe_markers_in_lframe_m = LFrameOptions{}.markers_in_lframe_m;
  auto summary = WriteSimulatedTake(dir, **source, truth, {.write_frames = true, .threads = 1});
  EXPECT_TRUE(summary.ok()) << summary.status();
  return dir;
}

TEST(TakeReaderTest, ReadsWhatTheTakeWriterWrote) {
  const fs::path take = LFrameTake("round_trip");
  auto timing = ReadTakeTiming(take);
  ASSERT_TRUE(timing.ok()) << timing.status();
  EXPECT_DOUBLE_EQ(timing->frame_rate_hz, 100.0);
  EXPECT_EQ(timing->sync, capture::SyncMode::kHardwareTrigger);
  EXPECT_GT(timing->exposure_s, 0.0);

  auto markers = ReadTruthMarkers(take);
  ASSERT_TRUE(markers.ok()) << markers.status();
  ASSERT_EQ(markers->names.size(), 4u);  // the L-frame's markers
  ASSERT_EQ(markers->num_frames(), 5);
  EXPECT_EQ(markers->positions_m.size(), 20u);
  for (int f = 0; f < 5; ++f) {
    // Frame f's instant is its mid-exposure.
    EXPECT_NEAR(markers->frame_times_s[static_cast<std::size_t>(f)],
                f / 100.0 + 0.5 * timing->exposure_s, 1e-6);
  }
  for (const Eigen::Vector3d& p : markers->positions_m) EXPECT_TRUE(p.allFinite());

  auto points = ReadTruthImagePoints(take);
  ASSERT_TRUE(points.ok()) << points.status();
  EXPECT_EQ(points->size(), 2u * 5u * 4u);  // both cameras see the whole L-frame in every frame
  // Every marker of every frame seen by both cameras.
  auto views = CountViews(*markers, take);
  ASSERT_TRUE(views.ok()) << views.status();
  ASSERT_EQ(views->size(), markers->positions_m.size());
  for (std::uint8_t seen_by : *views) EXPECT_EQ(seen_by, 2);

  // The frame index of the same take, and the true centres scored against
  // themselves as blobs: all found, no error.
  auto frames = capture::ReadFrameIndex(take);
  ASSERT_TRUE(frames.ok()) << frames.status();
  ASSERT_EQ(frames->size(), 10u);
  std::vector<CameraId> ids;  // the take's two cameras, as the frames list them
  for (const capture::FrameIndexEntry& entry : *frames) {
    if (std::find(ids.begin(), ids.end(), entry.camera) == ids.end()) ids.push_back(entry.camera);
  }
  ASSERT_EQ(ids.size(), 2u);
  std::vector<capture::FrameSet> sets(1);
  sets[0].cameras.resize(2);
  for (std::size_t c = 0; c < 2; ++c) {
    capture::CameraSlot& slot = sets[0].cameras[c];
    slot.present = true;
    slot.detections.sequence = 0;
    for (const TruthImagePoint& point : *points) {
      if (point.camera != ids[c] || point.sequence != 0) continue;
      capture::Blob blob;
      blob.centroid_px = point.centre_px + Eigen::Vector2d(0.1, 0.0);
      slot.detections.blobs.push_back(blob);
    }
  }
  auto scored = ScoreDetections(sets, ids, take, 1.5);
  ASSERT_TRUE(scored.ok()) << scored.status();
  const DetectionScore& score = *scored;
  EXPECT_EQ(score.markers, 8);
  EXPECT_EQ(score.found, 8);
  EXPECT_EQ(score.blobs, 8);
  EXPECT_NEAR(score.rms_error_px, 0.1, 1e-9);
  EXPECT_NEAR(score.max_error_px, 0.1, 1e-9);
  EXPECT_EQ(ScoreDetections(sets, ids, take, 0.05)->found, 0);
}

TEST(TakeReaderTest, ATakeWithoutTakeJsonHasTheDefaults) {
  const fs::path dir = FreshDir("capture");
  auto timing = ReadTakeTiming(dir);
  ASSERT_TRUE(timing.ok());
  EXPECT_DOUBLE_EQ(timing->frame_rate_hz, 120.0);
  EXPECT_EQ(timing->sync, capture::SyncMode::kHardwareTrigger);
  EXPECT_EQ(timing->exposure_s, 0.0);
  Write(dir / "take.json",
        R"({"timing": {"sync": "free", "frame_rate_hz": 240, "exposure_us": 500}})");
  timing = ReadTakeTiming(dir);
  ASSERT_TRUE(timing.ok()) << timing.status();
  EXPECT_EQ(timing->sync, capture::SyncMode::kFreeRunning);
  EXPECT_DOUBLE_EQ(timing->frame_rate_hz, 240.0);
  EXPECT_DOUBLE_EQ(timing->exposure_s, 500e-6);
  Write(dir / "take.json", "{not json");
  EXPECT_THAT(ReadTakeTiming(dir).status().message(), HasSubstr("take.json: not a JSON object"));
  Write(dir / "take.json", R"({"timing": {"frame_rate_hz": -5}})");
  EXPECT_THAT(ReadTakeTiming(dir).status().message(),
              HasSubstr("frame_rate_hz must be a positive number"));
  EXPECT_EQ(ReadTruthMarkers(dir).status().code(), ErrorCode::kNotFound);
  EXPECT_EQ(ReadTruthImagePoints(dir).status().code(), ErrorCode::kNotFound);
}

TEST(TakeReaderTest, MalformedTruthNamesFileLineAndColumn) {
  const fs::path dir = FreshDir("bad");
  Write(dir / "markers.csv", "frame,time_s,marker,x_m,y_m,z_m\n0,0.0,a,1,2,3\n1,0.01,a,1,two,3\n");
  EXPECT_THAT(ReadTruthMarkers(dir).status().message(),
              HasSubstr("markers.csv:3: column 'y_m': 'two' is not a number"));
  Write(dir / "markers.csv", "frame,marker,x_m,y_m,z_m\n0,a,1,2,3\n");
  EXPECT_THAT(ReadTruthMarkers(dir).status().message(),
              HasSubstr("markers.csv:1: the header has no column 'time_s'"));
  Write(dir / "markers.csv", "frame,time_s,marker,x_m,y_m,z_m\n3,0.0,a,1,2,3\n");
  EXPECT_THAT(ReadTruthMarkers(dir).status().message(), HasSubstr("frames must run from 0"));
  // Columns by name: another order reads the same; a frame with no row
  // takes its time from the rate of the others.
  Write(dir / "markers.csv", "marker,z_m,y_m,x_m,time_s,frame\nb,3,2,1,0.0,0\nb,6,5,4,0.02,2\n");
  auto markers = ReadTruthMarkers(dir);
  ASSERT_TRUE(markers.ok()) << markers.status();
  ASSERT_EQ(markers->num_frames(), 3);
  EXPECT_NEAR(markers->frame_times_s[1], 0.01, 1e-12);
  EXPECT_EQ(markers->positions_m[0], Eigen::Vector3d(1, 2, 3));
  EXPECT_FALSE(markers->positions_m[1].allFinite());
  EXPECT_EQ(markers->positions_m[2], Eigen::Vector3d(4, 5, 6));

  Write(dir / "truth_2d.csv",
        "camera,sequence,mid_exposure_host_s,marker,x_px,y_px,radius_px,depth_m\nc0,1.5,0.0,b,1,2,"
        "3,4\n");
  EXPECT_THAT(ReadTruthImagePoints(dir).status().message(),
              HasSubstr("truth_2d.csv:2: column 'sequence': '1.5' is not a whole number"));
  Write(dir / "truth_2d.csv",
        "camera,sequence,mid_exposure_host_s,marker,x_px,y_px,radius_px,depth_m\n"
        "c0,0,0.0,b,1,2,3,4\nc1,0,0.0005,b,1,2,3,4\nc0,2,0.02,b,1,2,3,4\nc0,9,9.0,b,1,2,3,4\nc0,0,"
        "0.0,zz,1,2,3,4\n");
  auto points = ReadTruthImagePoints(dir);
  ASSERT_TRUE(points.ok()) << points.status();
  // Frame 0 seen twice, frame 2 once; a point past the end or of an unknown
  // marker counts for nothing.
  EXPECT_EQ(CountViews(*markers, dir).value(), (std::vector<std::uint8_t>{2, 0, 1}));
}

}  // namespace
}  // namespace mocap::simulators
