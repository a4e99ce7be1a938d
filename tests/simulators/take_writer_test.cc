#include "mocap/simulators/take_writer.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mocap/calib/wand.h"
#include "mocap/capture/recording.h"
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

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  for (std::string field; std::getline(in, field, ',');) fields.push_back(field);
  return fields;
}

// A wand waved in front of a small rig, timing and truth only.
std::unique_ptr<SimulatedFrameSource> WandSource(double seconds,
                                                 SyncMode sync = SyncMode::kHardwareTrigger,
                                                 double drop_probability = 0.0) {
  VirtualRigOptions rig_options;
  rig_options.num_cameras = 4;
  rig_options.width_px = 640;
  rig_options.height_px = 480;
  auto rig = MakeVirtualRig(rig_options);
  WandOptions wand;
  wand.duration_s = seconds;
  wand.marker_diameter_m = 0.019;
  auto track = MakeWandTrack(wand);
  EXPECT_TRUE(rig.ok() && track.ok());
  SimulationOptions options;
  options.timing.frame_rate_hz = 100.0;
  options.timing.sync = sync;
  options.timing.drop_probability = drop_probability;
  options.render_images = false;
  auto source = SimulatedFrameSource::Create(rig.value(), track.value(), options);
  EXPECT_TRUE(source.ok()) << source.status();
  return std::move(source).value();
}

SceneTruth WandTruth() {
  SceneTruth truth;
  truth.wand_marker_positions_m = WandOptions{}.marker_positions_m;
  return truth;
}

TEST(TakeWriterTest, WandTakeWritesItsWandFile) {
  const fs::path dir = FreshDir("wand_file");
  auto source = WandSource(0.05);
  ASSERT_TRUE(WriteSimulatedTake(dir, *source, WandTruth(), {.write_frames = false}).ok());
  auto wand = calib::ReadWandGeometry(dir / "wand.yaml");
  ASSERT_TRUE(wand.ok()) << wand.status();
  ASSERT_EQ(wand->marker_positions_m.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(wand->marker_positions_m[i], WandOptions{}.marker_positions_m[i], 1e-12);
  }
  EXPECT_NEAR(wand->marker_diameter_m, 0.019, 1e-12);  // the scene's, not the 14 mm default
  const auto take = nlohmann::json::parse(Slurp(dir / "take.json"));
  EXPECT_EQ(take["files"]["wand"], "wand.yaml");
  EXPECT_FALSE(take["files"].contains("lframe"));
  EXPECT_FALSE(take["files"].contains("detections"));
  EXPECT_FALSE(fs::exists(dir / "lframe.yaml"));
  EXPECT_FALSE(fs::exists(dir / "detections.csv"));
}

TEST(TakeWriterTest, LFrameTakeWritesTheMarkerCentresInTheLFrameFrame) {
  const fs::path dir = FreshDir("lframe_file");
  VirtualRigOptions rig_options;
  rig_options.num_cameras = 2;
  rig_options.width_px = 320;
  rig_options.height_px = 240;
  LFrameOptions lframe_options;
  lframe_options.world_from_lframe =
      RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ())),
                     Eigen::Vector3d(0.3, -0.2, 0.0));
  lframe_options.frame_thickness_m = 0.012;
  auto rig = MakeVirtualRig(rig_options);
  auto track = MakeLFrameTrack(lframe_options);
  ASSERT_TRUE(rig.ok() && track.ok());
  SimulationOptions options;
  options.duration_s = 0.02;
  options.render_images = false;
  auto source = SimulatedFrameSource::Create(rig.value(), track.value(), options);
  ASSERT_TRUE(source.ok()) << source.status();
  SceneTruth truth;
  truth.world_from_lframe = lframe_options.world_from_lframe;
  truth.lframe_markers_in_lframe_m = lframe_options.markers_in_lframe_m;
  truth.lframe_marker_lift_m =
      lframe_options.frame_thickness_m + 0.5 * lframe_options.marker_diameter_m;
  ASSERT_TRUE(WriteSimulatedTake(dir, *source.value(), truth, {.write_frames = false}).ok());

  auto lframe = calib::ReadLFrameGeometry(dir / "lframe.yaml");
  ASSERT_TRUE(lframe.ok()) << lframe.status();
  EXPECT_NEAR(lframe->marker_diameter_m, lframe_options.marker_diameter_m, 1e-12);
  // The simulator's 3-D truth (markers.csv, world frame, micrometre
  // precision) brought into the L-frame frame.
  const auto rows = Lines(dir / "markers.csv");
  const RigidTransform lframe_from_world = lframe_options.world_from_lframe.Inverse();
  ASSERT_EQ(lframe->markers_m.size(), 4u);
  for (std::size_t m = 0; m < 4; ++m) {
    const auto fields = Split(rows[1 + m]);  // frame 0, marker m
    ASSERT_EQ(fields[2], "lframe-" + std::to_string(m));
    const Eigen::Vector3d in_world(std::stod(fields[3]), std::stod(fields[4]),
                                   std::stod(fields[5]));
    const Eigen::Vector3d in_lframe = lframe_from_world * in_world;
    EXPECT_LT((lframe->markers_m[m] - in_lframe).norm(), 2e-6) << m;
  }
  EXPECT_NEAR(lframe->markers_m[0].z(), 0.012 + 0.007, 1e-12);
  const auto take = nlohmann::json::parse(Slurp(dir / "take.json"));
  EXPECT_EQ(take["files"]["lframe"], "lframe.yaml");
}

TEST(TakeWriterTest, RefusesAnUnidentifiableLFrameBeforeWritingAnything) {
  const fs::path dir = FreshDir("bad_lframe");
  auto source = LFrameSource(PixelFormat::kGrey8, /*images=*/false);
  SceneTruth truth;
  truth.lframe_markers_in_lframe_m = {{0, 0, 0}, {0.3, 0, 0}, {0, 0.3, 0}};  // mirror-symmetric
  auto summary = WriteSimulatedTake(dir, *source, truth, {.write_frames = false});
  ASSERT_FALSE(summary.ok());
  EXPECT_NE(summary.status().message().find("lframe.yaml"), std::string::npos) << summary.status();
  EXPECT_FALSE(fs::exists(dir / "take.json"));
  EXPECT_FALSE(fs::exists(dir / "rig.yaml"));
}

// truth_2d.csv as (camera, sequence) -> marker centres.
std::map<std::pair<std::string, std::int64_t>, std::vector<Eigen::Vector2d>> ReadTruth2d(
    const fs::path& dir) {
  std::map<std::pair<std::string, std::int64_t>, std::vector<Eigen::Vector2d>> truth;
  const auto rows = Lines(dir / "truth_2d.csv");
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto f = Split(rows[i]);
    truth[{f[0], std::stoll(f[1])}].emplace_back(std::stod(f[4]), std::stod(f[5]));
  }
  return truth;
}

struct DetectionCheck {
  std::int64_t blobs = 0;
  std::int64_t far = 0;  // further than 5 sigma from every true centre
  std::int64_t truth = 0;
};

DetectionCheck CheckDetections(const fs::path& dir, const SimulatedFrameSource& source,
                               double sigma_px, bool hardware) {
  DetectionCheck check;
  std::vector<CameraId> ids;
  for (const auto& camera : source.rig().cameras) ids.push_back(camera.id);
  auto sets = capture::ReadDetectionsCsv(dir / "detections.csv", ids, HostTime{});
  EXPECT_TRUE(sets.ok()) << sets.status();
  if (!sets.ok()) return check;
  const auto truth = ReadTruth2d(dir);
  for (const auto& [key, markers] : truth) check.truth += static_cast<std::int64_t>(markers.size());
  const double fps = source.options().timing.frame_rate_hz;
  for (const capture::FrameSet& set : *sets) {
    for (std::size_t c = 0; c < set.cameras.size(); ++c) {
      const capture::CameraSlot& slot = set.cameras[c];
      if (!slot.present) continue;
      const auto& d = slot.detections;
      const double start_s =
          std::chrono::duration<double>(set.time.time_since_epoch()).count() + slot.skew_s;
      // The set is the frame's exposure slot.
      EXPECT_EQ(set.index, std::llround((start_s + 250e-6) * fps));
      if (hardware) {
        EXPECT_EQ(d.sequence, set.index);
        EXPECT_EQ(slot.skew_s, 0.0);
      }
      EXPECT_GT(std::chrono::duration<double>(d.arrival.time_since_epoch()).count(),
                start_s + 250e-6);
      const auto it = truth.find({ids[c].str(), d.sequence});
      const std::size_t expected = it == truth.end() ? 0 : it->second.size();
      EXPECT_EQ(d.blobs.size(), expected);
      for (std::size_t b = 0; b < d.blobs.size(); ++b) {
        const capture::Blob& blob = d.blobs[b];
        if (b > 0) {
          EXPECT_LE(d.blobs[b - 1].centroid_px.y(), blob.centroid_px.y());  // raster order
        }
        EXPECT_TRUE(source.rig().cameras[c].model.InImage(blob.centroid_px));
        EXPECT_GT(blob.area_px, 1.0f);
        EXPECT_GT(blob.peak, 0.0f);
        EXPECT_LE(blob.peak, 255.0f);
        double nearest_px = 1e9;
        for (const Eigen::Vector2d& t : it->second)
          nearest_px = std::min(nearest_px, (t - blob.centroid_px).norm());
        ++check.blobs;
        check.far += nearest_px > 5.0 * sigma_px;
      }
    }
  }
  return check;
}

TEST(TakeWriterTest, DetectionsAreTheTruthPlusNoise) {
  const fs::path dir = FreshDir("detections_clean");
  auto source = WandSource(1.0);
  TakeWriteOptions options{.write_frames = false};
  options.detections = {.write = true, .noise_px = 0.1, .outlier_fraction = 0.0, .seed = 3};
  auto summary = WriteSimulatedTake(dir, *source, WandTruth(), options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  const DetectionCheck check = CheckDetections(dir, *source, 0.1, true);
  EXPECT_GT(check.blobs, 800);
  EXPECT_EQ(check.blobs, check.truth);
  EXPECT_EQ(check.blobs, summary->detections);
  EXPECT_EQ(check.far, 0);
  EXPECT_EQ(summary->outliers, 0);
  const auto take = nlohmann::json::parse(Slurp(dir / "take.json"));
  EXPECT_EQ(take["files"]["detections"], "detections.csv");
  EXPECT_EQ(take["detections"]["blobs"], summary->detections);
}

TEST(TakeWriterTest, OutliersComeAtTheRequestedRate) {
  const fs::path dir = FreshDir("detections_outliers");
  auto source = WandSource(2.0);
  TakeWriteOptions options{.write_frames = false};
  options.detections = {.write = true, .noise_px = 0.2, .outlier_fraction = 0.2, .seed = 5};
  auto summary = WriteSimulatedTake(dir, *source, WandTruth(), options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  const DetectionCheck check = CheckDetections(dir, *source, 0.2, true);
  EXPECT_EQ(check.blobs, check.truth);  // a spurious blob replaces its marker
  const double share = static_cast<double>(check.far) / static_cast<double>(check.blobs);
  std::printf("outliers: %lld of %lld blobs (%.3f, asked 0.2), writer counted %lld\n",
              static_cast<long long>(check.far), static_cast<long long>(check.blobs), share,
              static_cast<long long>(summary->outliers));
  EXPECT_NEAR(share, 0.2, 0.03);  // binomial sigma 0.008
  // An outlier may land next to another marker by chance (the wand's markers
  // are 5-50 px apart in these small images): allow 2%.
  EXPECT_LE(check.far, summary->outliers);
  EXPECT_GE(static_cast<double>(check.far), 0.98 * static_cast<double>(summary->outliers));
}

TEST(TakeWriterTest, DetectionsAreDeterministicBySeed) {
  auto source = WandSource(0.3);
  TakeWriteOptions options{.write_frames = false, .threads = 1};
  options.detections = {.write = true, .noise_px = 0.1, .outlier_fraction = 0.1, .seed = 9};
  const fs::path a = FreshDir("det_a");
  const fs::path b = FreshDir("det_b");
  const fs::path c = FreshDir("det_c");
  ASSERT_TRUE(WriteSimulatedTake(a, *source, WandTruth(), options).ok());
  options.threads = 3;
  ASSERT_TRUE(WriteSimulatedTake(b, *source, WandTruth(), options).ok());
  options.detections.seed = 10;
  ASSERT_TRUE(WriteSimulatedTake(c, *source, WandTruth(), options).ok());
  EXPECT_EQ(Slurp(a / "detections.csv"), Slurp(b / "detections.csv"));
  EXPECT_NE(Slurp(a / "detections.csv"), Slurp(c / "detections.csv"));
}

TEST(TakeWriterTest, FreeRunningDetectionsGroupByExposureSlot) {
  const fs::path dir = FreshDir("detections_free");
  auto source = WandSource(0.5, SyncMode::kFreeRunning, 0.05);
  TakeWriteOptions options{.write_frames = false};
  options.detections.write = true;
  auto summary = WriteSimulatedTake(dir, *source, WandTruth(), options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  const DetectionCheck check = CheckDetections(dir, *source, 0.1, false);
  EXPECT_EQ(check.far, 0);
  EXPECT_EQ(check.blobs, summary->detections);
  EXPECT_GT(check.blobs,
            0.98 * static_cast<double>(check.truth));  // a rare slot collision drops a frame
}

TEST(TakeWriterTest, RefusesBadDetectionOptions) {
  auto source = WandSource(0.05);
  TakeWriteOptions options{.write_frames = false};
  options.detections = {.write = true, .noise_px = -1.0};
  auto bad = WriteSimulatedTake(FreshDir("bad_noise"), *source, {}, options);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("noise"), std::string::npos);
  options.detections = {.write = true, .outlier_fraction = 1.5};
  bad = WriteSimulatedTake(FreshDir("bad_outliers"), *source, {}, options);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("outlier"), std::string::npos);
}

}  // namespace
}  // namespace mocap::simulators
