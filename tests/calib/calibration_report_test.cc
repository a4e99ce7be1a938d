#include "mocap/calib/calibration_report.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace mocap::calib {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

RigCamera Camera(const std::string& id, int width, int height) {
  RigCamera c;
  c.id = CameraId(id);
  c.model = CameraModel(width, height, {800.0, 800.0, (width - 1) / 2.0, (height - 1) / 2.0}, {});
  return c;
}

CameraCalibrationQuality Quality(const std::string& id, std::int64_t frames,
                                 std::int64_t observations, std::int64_t inliers,
                                 std::int64_t outliers, double rms_px, double coverage) {
  CameraCalibrationQuality q;
  q.id = CameraId(id);
  q.frames = frames;
  q.observations = observations;
  q.inliers = inliers;
  q.outliers = outliers;
  q.rms_reprojection_px = rms_px;
  q.coverage_fraction = coverage;
  return q;
}

struct Sample {
  RigCalibrationResult result;
  std::vector<MarkerObservation> observations;
};

// Three cameras: sim-0 (1280x1024) sees the prop in its top-left quarter
// plus one outlier at the bottom right; sim-1 a few; the third (320x240, an
// id unsafe in file names) one used and one unused observation.
Sample MakeSample() {
  Sample s;
  RigCalibrationResult& r = s.result;
  r.rig.cameras = {Camera("sim-0", 1280, 1024), Camera("sim-1", 1280, 1024),
                   Camera("usb/1.2|x", 320, 240)};
  const auto add = [&](int camera, double x, double y, bool outlier, bool judged = true) {
    MarkerObservation o;
    o.frame = static_cast<std::int64_t>(s.observations.size());
    o.camera = camera;
    o.pixel_px = {x, y};
    s.observations.push_back(o);
    r.outlier.push_back(outlier);
    r.residual_px.push_back(
        judged ? Eigen::Vector2d(0.05, -0.1)
               : Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN()));
  };
  // sim-0: inliers in cells (0,0)-(1,1), an outlier in cell (6,6).
  for (int i = 0; i < 5; ++i) {
    add(0, 100.0 + 40.0 * i, 120.0 + 30.0 * i, false);
  }
  add(0, 1000.0, 800.0, true);
  add(1, 640.0, 512.0, false);
  add(1, 10.0, 1000.0, false);
  add(2, 40.0, 40.0, false);
  add(2, 300.0, 200.0, false, /*judged=*/false);
  r.cameras = {Quality("sim-0", 5, 6, 5, 1, 0.1234, 3.0 / 64.0),
               Quality("sim-1", 2, 2, 2, 0, 0.2, 2.0 / 64.0),
               Quality("usb/1.2|x", 1, 2, 1, 0, 0.05, 1.0 / 64.0)};
  r.metric = true;
  r.rms_reprojection_px = 0.1357;
  r.mean_ray_error_mm = 0.4321;
  r.wand_length_nominal_mm = 500.0;
  r.wand_length_mean_mm = 500.0412;
  r.wand_length_std_mm = 0.1234;
  r.frames_used = 1234;
  r.rounds = 3;
  r.iterations = 57;
  r.solve_seconds = 4.25;
  r.grade = CalibrationGrade::kExcellent;  // as GradeCalibration would give for these figures
  r.warnings = {"camera sim-1: 2 frames only"};
  return s;
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::uint32_t BigEndian32(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
  return v;
}

// Checks the PNG signature and returns the IHDR size (-1, -1 if not a PNG).
std::pair<int, int> PngSize(const std::filesystem::path& path) {
  const std::string bytes = ReadFile(path);
  static constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() < 24) return {-1, -1};
  for (std::size_t i = 0; i < 8; ++i) {
    if (static_cast<unsigned char>(bytes[i]) != kSignature[i]) return {-1, -1};
  }
  if (bytes.substr(12, 4) != "IHDR") return {-1, -1};
  return {static_cast<int>(BigEndian32(bytes, 16)), static_cast<int>(BigEndian32(bytes, 20))};
}

std::filesystem::path FreshDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / ("calibration_report_test_" + name);
  std::filesystem::remove_all(dir);
  return dir;
}

std::array<int, 3> RgbAt(const CoverageImage& image, int x, int y) {
  const std::size_t at = (static_cast<std::size_t>(y) * static_cast<std::size_t>(image.width_px) +
                          static_cast<std::size_t>(x)) *
                         3;
  return {image.rgb[at], image.rgb[at + 1], image.rgb[at + 2]};
}

bool IsGreen(const std::array<int, 3>& c) { return c[1] > 150 && c[0] < 80 && c[2] < 80; }
bool IsRed(const std::array<int, 3>& c) { return c[0] > 200 && c[1] < 80 && c[2] < 80; }
// The dim red of a grid cell without inliers.
bool IsEmptyCellShade(const std::array<int, 3>& c) {
  return c[0] > c[1] + 40 && c[0] > c[2] + 40 && c[0] < 150;
}
bool IsBackground(const std::array<int, 3>& c) { return c[0] < 50 && c[1] < 50 && c[2] < 50; }

TEST(CalibrationReportTest, SummaryTextHasTheCameraTableFiguresGradeAndWarnings) {
  const Sample s = MakeSample();
  EXPECT_EQ(CalibrationSummaryText(s.result),
            "camera            frames  inliers outliers    rms px  coverage\n"
            "sim-0                  5        5        1    0.1234        5%\n"
            "sim-1                  2        2        0    0.2000        3%\n"
            "usb/1.2|x              1        1        0    0.0500        2%\n"
            "reprojection RMS 0.1357 px, mean ray error 0.432 mm, wand length 500.041 +- 0.123 mm "
            "(nominal 500.0)\n"
            "grade: excellent; 1234 frames, 3 rounds, 57 iterations, 4.25 s\n"
            "warning: camera sim-1: 2 frames only\n");
  RigCalibrationResult points = s.result;
  points.metric = false;
  points.wand_length_mean_mm.reset();
  points.grade = CalibrationGrade::kUngraded;
  const std::string text = CalibrationSummaryText(points);
  EXPECT_THAT(text, HasSubstr("mean ray error 0.432 mm\ngrade: ungraded (no scale);"));
  EXPECT_THAT(text, HasSubstr("\nscale: unknown (single marker without --scale): set it with "
                              "`mocap calibrate floor`\nwarning: "));
}

TEST(CalibrationReportTest, WandIdentificationPerCameraAsJsonAndText) {
  WandIdentification found;
  found.cameras.resize(2);
  found.cameras[0] = {100, 90, 4, 3, 2, 1};
  found.cameras[1] = {100, 80, 10, 5, 4, 1};
  const std::vector<CameraId> ids = {CameraId("sim-0"), CameraId("sim-1")};
  const nlohmann::json json = WandIdentificationJson(found, ids);
  ASSERT_EQ(json.size(), 2u);
  EXPECT_EQ(json[1]["camera"], "sim-1");
  EXPECT_EQ(json[1]["frames"], 100);
  EXPECT_EQ(json[1]["identified"], 80);
  EXPECT_EQ(json[1]["too_few_blobs"], 10);
  EXPECT_EQ(json[1]["no_wand"], 5);
  EXPECT_EQ(json[1]["ambiguous"], 4);
  EXPECT_EQ(json[1]["too_many_blobs"], 1);
  EXPECT_EQ(WandIdentificationText(found, ids),
            "camera sim-0: wand found in 90 of 100 frames (2 ambiguous, 7 without the wand)\n"
            "camera sim-1: wand found in 80 of 100 frames (4 ambiguous, 15 without the wand)\n");
}

TEST(CalibrationReportTest, JsonHoldsTheFigures) {
  const Sample s = MakeSample();
  const nlohmann::json j = CalibrationReportJson(s.result);
  EXPECT_DOUBLE_EQ(j.at("rms_reprojection_px").get<double>(), 0.1357);
  EXPECT_DOUBLE_EQ(j.at("mean_ray_error_mm").get<double>(), 0.4321);
  EXPECT_DOUBLE_EQ(j.at("wand_length").at("nominal_mm").get<double>(), 500.0);
  EXPECT_DOUBLE_EQ(j.at("wand_length").at("mean_mm").get<double>(), 500.0412);
  EXPECT_DOUBLE_EQ(j.at("wand_length").at("std_mm").get<double>(), 0.1234);
  EXPECT_EQ(j.at("grade"), "excellent");
  EXPECT_EQ(j.at("frames_used"), 1234);
  EXPECT_EQ(j.at("rounds"), 3);
  EXPECT_EQ(j.at("iterations"), 57);
  EXPECT_DOUBLE_EQ(j.at("solve_seconds").get<double>(), 4.25);
  EXPECT_EQ(j.at("metric"), true);
  ASSERT_EQ(j.at("warnings").size(), 1u);
  EXPECT_EQ(j.at("warnings")[0], "camera sim-1: 2 frames only");
  ASSERT_EQ(j.at("cameras").size(), 3u);
  const nlohmann::json& c0 = j.at("cameras")[0];
  EXPECT_EQ(c0.at("id"), "sim-0");
  EXPECT_EQ(c0.at("frames"), 5);
  EXPECT_EQ(c0.at("observations"), 6);
  EXPECT_EQ(c0.at("inliers"), 5);
  EXPECT_EQ(c0.at("outliers"), 1);
  EXPECT_DOUBLE_EQ(c0.at("rms_reprojection_px").get<double>(), 0.1234);
  EXPECT_DOUBLE_EQ(c0.at("coverage_fraction").get<double>(), 3.0 / 64.0);
  EXPECT_EQ(j.at("cameras")[2].at("id"), "usb/1.2|x");
}

TEST(CalibrationReportTest, JsonWithoutWandHasNoWandLength) {
  Sample s = MakeSample();
  s.result.wand_length_nominal_mm.reset();
  s.result.wand_length_mean_mm.reset();
  s.result.wand_length_std_mm.reset();
  s.result.metric = false;
  const nlohmann::json j = CalibrationReportJson(s.result);
  EXPECT_FALSE(j.contains("wand_length"));
  EXPECT_EQ(j.at("metric"), false);
}

TEST(CalibrationReportTest, MarkdownHasTheFiguresAndCameras) {
  const Sample s = MakeSample();
  const std::vector<std::string> images = {"coverage_sim-0.png", "coverage_sim-1.png",
                                           "coverage_usb_1.2_x.png"};
  const std::string md = CalibrationReportMarkdown(s.result, images);
  EXPECT_THAT(md, HasSubstr("# Rig calibration report"));
  EXPECT_THAT(md, HasSubstr("**Grade: excellent**"));
  EXPECT_THAT(md, HasSubstr("under 0.6 mm"));          // what the grade means
  EXPECT_THAT(md, HasSubstr("exceptional < 0.3 mm"));  // the scale
  EXPECT_THAT(md, HasSubstr("| RMS reprojection error | 0.136 px |"));
  EXPECT_THAT(md, HasSubstr("| Mean ray error | 0.432 mm |"));
  EXPECT_THAT(md, HasSubstr("500.04 mm, std 0.123 (nominal 500.00)"));
  EXPECT_THAT(md, HasSubstr("| Frames used | 1234 |"));
  EXPECT_THAT(md, HasSubstr("| Iterations | 57 |"));
  EXPECT_THAT(md, HasSubstr("| Solve time | 4.25 s |"));
  EXPECT_THAT(md, HasSubstr("| sim-0 | 5 | 6 | 5 | 1 | 0.123 | 5% |"));
  EXPECT_THAT(md, HasSubstr("| sim-1 | 2 | 2 | 2 | 0 | 0.200 | 3% |"));
  EXPECT_THAT(md, HasSubstr("| usb/1.2\\|x |"));  // the '|' escaped in the table
  EXPECT_THAT(md, HasSubstr("- camera sim-1: 2 frames only"));
  EXPECT_THAT(md, HasSubstr("![camera sim-0](coverage_sim-0.png)"));
  EXPECT_THAT(md, HasSubstr("![camera usb/1.2|x](coverage_usb_1.2_x.png)"));

  const std::string no_images = CalibrationReportMarkdown(s.result, {});
  EXPECT_THAT(no_images, Not(HasSubstr("![")));
  EXPECT_THAT(no_images, HasSubstr("| sim-0 |"));
}

TEST(CalibrationReportTest, MarkdownSaysWhenTheScaleIsNotMetric) {
  Sample s = MakeSample();
  s.result.metric = false;
  s.result.grade = CalibrationGrade::kPoor;
  s.result.warnings.clear();
  const std::string md = CalibrationReportMarkdown(s.result, {});
  EXPECT_THAT(md, HasSubstr("no metric scale"));
  EXPECT_THAT(md, HasSubstr("3.0 mm or more"));
  EXPECT_THAT(md, Not(HasSubstr("## Warnings")));
}

TEST(CalibrationReportTest, CoverageImageShowsInliersOutliersAndEmptyCells) {
  const Sample s = MakeSample();
  const auto image = RenderCoverageImage(s.result, 0, s.observations, 640);
  ASSERT_TRUE(image.ok()) << image.status();
  ASSERT_EQ(image->width_px, 640);
  ASSERT_EQ(image->height_px, 512);
  ASSERT_EQ(image->rgb.size(), 640u * 512u * 3u);
  // Inlier (180, 180) -> (90, 90) at half size; outlier (1000, 800) -> (500, 400).
  EXPECT_TRUE(IsGreen(RgbAt(*image, 90, 90)));
  EXPECT_TRUE(IsRed(RgbAt(*image, 500, 400)));
  for (int i = 0; i < 5; ++i) {
    const int x = static_cast<int>(std::lround((100.0 + 40.0 * i + 0.5) * 0.5 - 0.5));
    const int y = static_cast<int>(std::lround((120.0 + 30.0 * i + 0.5) * 0.5 - 0.5));
    EXPECT_TRUE(IsGreen(RgbAt(*image, x, y))) << "inlier " << i;
  }
  // Cell (0, 0) holds inliers: not shaded (away from dots and the caption
  // band). Cell (6, 6) holds only the outlier: shaded, as are the empty
  // (7, 7) and (4, 2).
  EXPECT_TRUE(IsBackground(RgbAt(*image, 70, 40)));
  EXPECT_TRUE(IsEmptyCellShade(RgbAt(*image, 520, 420)));
  EXPECT_TRUE(IsEmptyCellShade(RgbAt(*image, 600, 490)));
  EXPECT_TRUE(IsEmptyCellShade(RgbAt(*image, 4 * 80 + 40, 2 * 64 + 32)));
  // No green anywhere outside the top-left cells that hold the inliers.
  int green_elsewhere = 0;
  int caption_pixels = 0;
  for (int y = 0; y < 512; ++y) {
    for (int x = 0; x < 640; ++x) {
      const auto c = RgbAt(*image, x, y);
      if (IsGreen(c) && (x >= 160 || y >= 128)) ++green_elsewhere;
      if (y < 18 && c[0] > 200 && c[1] > 200 && c[2] > 200) ++caption_pixels;
    }
  }
  EXPECT_EQ(green_elsewhere, 0);
  EXPECT_GT(caption_pixels, 50);  // the caption text

  // Smaller than the width limit: kept at its size.
  const auto small = RenderCoverageImage(s.result, 2, s.observations, 640);
  ASSERT_TRUE(small.ok()) << small.status();
  EXPECT_EQ(small->width_px, 320);
  EXPECT_EQ(small->height_px, 240);
  EXPECT_TRUE(IsGreen(RgbAt(*small, 40, 40)));
  EXPECT_FALSE(IsGreen(RgbAt(*small, 300, 200)));  // not used by the solve: grey
  EXPECT_FALSE(IsRed(RgbAt(*small, 300, 200)));
}

TEST(CalibrationReportTest, CoverageImageRejectsBadInput) {
  const Sample s = MakeSample();
  EXPECT_FALSE(RenderCoverageImage(s.result, 3, s.observations).ok());
  EXPECT_FALSE(RenderCoverageImage(s.result, -1, s.observations).ok());
  EXPECT_FALSE(RenderCoverageImage(s.result, 0, s.observations, 4).ok());
  const std::span<const MarkerObservation> fewer(s.observations.data(), s.observations.size() - 1);
  const auto mismatched = RenderCoverageImage(s.result, 0, fewer);
  ASSERT_FALSE(mismatched.ok());
  EXPECT_THAT(mismatched.status().message(), HasSubstr("observations"));
}

TEST(CalibrationReportTest, WritesACoveragePng) {
  const Sample s = MakeSample();
  const std::filesystem::path dir = FreshDir("png");
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(WriteCoverageImage(s.result, 0, s.observations, dir / "a.png", 400).ok());
  EXPECT_EQ(PngSize(dir / "a.png"), std::make_pair(400, 320));
  ASSERT_TRUE(WriteCoverageImage(s.result, 2, s.observations, dir / "b.png").ok());
  EXPECT_EQ(PngSize(dir / "b.png"), std::make_pair(320, 240));
  EXPECT_FALSE(std::filesystem::exists(dir / "a.png.partial"));
  std::filesystem::remove_all(dir);
}

TEST(CalibrationReportTest, WritesAllReportFiles) {
  const Sample s = MakeSample();
  const std::filesystem::path dir = FreshDir("all") / "nested";
  const Status status = WriteCalibrationReport(s.result, s.observations, dir);
  ASSERT_TRUE(status.ok()) << status;
  EXPECT_EQ(PngSize(dir / "coverage_sim-0.png"), std::make_pair(640, 512));
  EXPECT_EQ(PngSize(dir / "coverage_sim-1.png"), std::make_pair(640, 512));
  EXPECT_EQ(PngSize(dir / "coverage_usb_1.2_x.png"), std::make_pair(320, 240));
  const nlohmann::json j = nlohmann::json::parse(ReadFile(dir / "report.json"));
  EXPECT_EQ(j, CalibrationReportJson(s.result));
  const std::string md = ReadFile(dir / "report.md");
  EXPECT_THAT(md, HasSubstr("![camera sim-1](coverage_sim-1.png)"));
  EXPECT_THAT(md, HasSubstr("(coverage_usb_1.2_x.png)"));

  // Written again over the old report.
  Sample changed = s;
  changed.result.rounds = 4;
  ASSERT_TRUE(WriteCalibrationReport(changed.result, changed.observations, dir).ok());
  EXPECT_EQ(nlohmann::json::parse(ReadFile(dir / "report.json")).at("rounds"), 4);
  std::filesystem::remove_all(FreshDir("all"));
}

TEST(CalibrationReportTest, CameraIdsThatCollideGetDistinctFiles) {
  Sample s = MakeSample();
  s.result.rig.cameras[0].id = CameraId("a/b");
  s.result.cameras[0].id = CameraId("a/b");
  s.result.rig.cameras[1].id = CameraId("a_b");
  s.result.cameras[1].id = CameraId("a_b");
  const std::filesystem::path dir = FreshDir("collide");
  ASSERT_TRUE(WriteCalibrationReport(s.result, s.observations, dir).ok());
  EXPECT_TRUE(std::filesystem::exists(dir / "coverage_a_b.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "coverage_a_b-2.png"));
  EXPECT_THAT(ReadFile(dir / "report.md"), HasSubstr("![camera a_b](coverage_a_b-2.png)"));
  std::filesystem::remove_all(dir);
}

TEST(CalibrationReportTest, ACameraIdThatIsNotUtf8IsReplacedInTheJson) {
  // Rig files are bytes: nlohmann's strict dump threw on this id.
  Sample s = MakeSample();
  s.result.rig.cameras[1].id = CameraId("sim-\xff");
  s.result.cameras[1].id = CameraId("sim-\xff");
  const std::filesystem::path dir = FreshDir("utf8");
  ASSERT_TRUE(WriteCalibrationReport(s.result, s.observations, dir).ok());
  const auto json = nlohmann::json::parse(ReadFile(dir / "report.json"));
  EXPECT_EQ(json.at("cameras").at(1).at("id"),
            "sim-\\xff");  // the byte written as \xNN (mocap/core/json_text.h)
  std::filesystem::remove_all(dir);
}

TEST(CalibrationReportTest, CoverageOfAPixelFarOutsideTheImage) {
  // A finite pixel far beyond int's range lands in the edge cell (its cell
  // index was cast to int before clamping: undefined).
  Sample s = MakeSample();
  s.observations[0].pixel_px = {1e300, -1e300};
  const auto image = RenderCoverageImage(s.result, 0, s.observations, 640);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_EQ(image->width_px, 640);
}

TEST(CalibrationReportTest, UnwritableDirectoryIsAnError) {
  const Sample s = MakeSample();
  // A regular file where a directory is needed (fails even as root).
  const std::filesystem::path dir = FreshDir("blocked");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "file") << "x";
  const Status status = WriteCalibrationReport(s.result, s.observations, dir / "file" / "report");
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), ErrorCode::kIoError);
  EXPECT_THAT(status.message(), HasSubstr("report"));
  const Status on_file = WriteCalibrationReport(s.result, s.observations, dir / "file");
  EXPECT_FALSE(on_file.ok());
  std::filesystem::remove_all(dir);
}

TEST(CalibrationReportTest, MismatchedObservationsAreAnError) {
  const Sample s = MakeSample();
  const std::span<const MarkerObservation> fewer(s.observations.data(), 3);
  const std::filesystem::path dir = FreshDir("mismatch");
  EXPECT_EQ(WriteCalibrationReport(s.result, fewer, dir).code(), ErrorCode::kInvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(dir / "report.md"));
}

}  // namespace
}  // namespace mocap::calib
