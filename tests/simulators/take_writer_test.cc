#include "mocap/simulators/take_writer.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mocap/simulators/props.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::simulators {
namespace {

namespace fs = std::filesystem;

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / ("take_writer_" + name);
  fs::remove_all(dir);
  return dir;
}

std::vector<std::string> Lines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::unique_ptr<SimulatedFrameSource> LFrameSource(PixelFormat format = PixelFormat::kGrey8,
                                                   bool images = true) {
  VirtualRigOptions rig_options;
  rig_options.num_cameras = 2;
  rig_options.width_px = 320;
  rig_options.height_px = 240;
  auto rig = MakeVirtualRig(rig_options);
  auto track = MakeLFrameTrack();
  EXPECT_TRUE(rig.ok() && track.ok());
  SimulationOptions options;
  options.timing.frame_rate_hz = 100.0;
  options.duration_s = 0.05;
  options.render.format = format;
  options.render_images = images;
  auto source = SimulatedFrameSource::Create(rig.value(), track.value(), options);
  EXPECT_TRUE(source.ok()) << source.status();
  return std::move(source).value();
}

TEST(TakeWriterTest, WritesEveryFileConsistently) {
  const fs::path dir = FreshDir("full");
  auto source = LFrameSource();
  SceneTruth truth;
  truth.description = "test";
  truth.world_from_lframe = RigidTransform();
  truth.lframe_markers_in_lframe_m = LFrameOptions{}.markers_in_lframe_m;
  auto summary = WriteSimulatedTake(dir, *source, truth, {.write_frames = true, .threads = 2});
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->frames, 10);
  EXPECT_EQ(summary->images_written, 10);
  for (const char* file : {"take.json", "rig.yaml", "markers.csv", "truth_2d.csv", "frames.csv"}) {
    EXPECT_TRUE(fs::exists(dir / file)) << file;
  }
  EXPECT_FALSE(fs::exists(dir / "motion.htr"));

  const auto frames = Lines(dir / "frames.csv");
  ASSERT_EQ(frames.size(), 11u);  // header + 10
  const auto truth_rows = Lines(dir / "truth_2d.csv");
  EXPECT_EQ(static_cast<std::int64_t>(truth_rows.size()) - 1, summary->observations);
  EXPECT_EQ(summary->observations, 10 * 4);  // both cameras see the whole L-frame
  EXPECT_EQ(Lines(dir / "markers.csv").size(), 1u + 5u * 4u);

  // Each PNG decodes to exactly the frame the source renders.
  SimulatedFrame frame;
  for (std::int64_t i = 0; i < source->frames_total(); ++i) {
    source->RenderPlanned(i, frame);
    std::string row = frames[static_cast<std::size_t>(i + 1)];
    const std::string image_path = row.substr(row.rfind(',') + 1);
    const cv::Mat png = cv::imread((dir / image_path).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(png.empty()) << image_path;
    ASSERT_EQ(png.type(), CV_8UC1);
    ASSERT_TRUE(std::equal(frame.image.data.begin(), frame.image.data.end(), png.datastart));
  }

  std::ifstream in(dir / "take.json");
  const auto take = nlohmann::json::parse(in);
  EXPECT_EQ(take["format"], "mocap-sim-take");
  EXPECT_EQ(take["version"], kTakeFormatVersion);
  EXPECT_EQ(take["scene"]["kind"], "lframe");
  EXPECT_EQ(take["counts"]["frames"], 10);
  EXPECT_EQ(take["cameras"].size(), 2u);
  EXPECT_EQ(take["lframe"]["markers_in_lframe_m"].size(), 4u);
}

TEST(TakeWriterTest, SixteenBitFramesKeepTheirValues) {
  const fs::path dir = FreshDir("y10");
  auto source = LFrameSource(PixelFormat::kY10);
  ASSERT_TRUE(WriteSimulatedTake(dir, *source, {}, {}).ok());
  SimulatedFrame frame;
  source->RenderPlanned(0, frame);
  const auto frames = Lines(dir / "frames.csv");
  const cv::Mat png = cv::imread((dir / frames[1].substr(frames[1].rfind(',') + 1)).string(),
                                 cv::IMREAD_UNCHANGED);
  ASSERT_EQ(png.type(), CV_16UC1);
  int brightest = 0;
  for (int y = 0; y < png.rows; ++y) {
    for (int x = 0; x < png.cols; ++x) {
      ASSERT_EQ(png.at<std::uint16_t>(y, x), frame.image.At(x, y));
      brightest = std::max(brightest, frame.image.At(x, y));
    }
  }
  EXPECT_GT(brightest, 255);  // really 10-bit values
}

TEST(TakeWriterTest, TruthOnlyTakeHasNoImages) {
  const fs::path dir = FreshDir("truth_only");
  auto source = LFrameSource(PixelFormat::kGrey8, /*images=*/false);
  auto summary = WriteSimulatedTake(dir, *source, {}, {.write_frames = false});
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->images_written, 0);
  EXPECT_FALSE(fs::exists(dir / "frames"));
  EXPECT_EQ(summary->observations, 40);
  const auto frames = Lines(dir / "frames.csv");
  EXPECT_EQ(frames[1].back(), ',');  // empty image column
}

TEST(TakeWriterTest, NeverOverwritesAnExistingTake) {
  const fs::path dir = FreshDir("existing");
  fs::create_directories(dir);
  { std::ofstream(dir / "precious.txt") << "recorded earlier\n"; }
  auto source = LFrameSource();
  auto summary = WriteSimulatedTake(dir, *source, {}, {});
  ASSERT_FALSE(summary.ok());
  EXPECT_NE(summary.status().message().find("not empty"), std::string::npos);
  EXPECT_EQ(Lines(dir / "precious.txt"), std::vector<std::string>{"recorded earlier"});
  EXPECT_FALSE(fs::exists(dir / "take.json"));
}

TEST(TakeWriterTest, RefusesFramesWhenTheSourceRendersNone) {
  auto source = LFrameSource(PixelFormat::kGrey8, /*images=*/false);
  EXPECT_FALSE(WriteSimulatedTake(FreshDir("mismatch"), *source, {}, {.write_frames = true}).ok());
}

}  // namespace
}  // namespace mocap::simulators
