#include "mocap/calib/wand.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mocap::calib {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path TempFile(const std::string& name) { return fs::path(::testing::TempDir()) / name; }

// A wand file with `body` after the version line (so body line k is file line k + 2).
std::string WandText(const std::string& body) { return "# wand\nversion: 1\n" + body; }

void ExpectParseError(const Result<WandGeometry>& result, const std::string& where,
                      const std::string& what) {
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), ErrorCode::kParseError);
  EXPECT_THAT(result.status().message(), HasSubstr(where)) << result.status();
  EXPECT_THAT(result.status().message(), HasSubstr(what)) << result.status();
}

void ExpectParseError(const Result<LFrameGeometry>& result, const std::string& where,
                      const std::string& what) {
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), ErrorCode::kParseError);
  EXPECT_THAT(result.status().message(), HasSubstr(where)) << result.status();
  EXPECT_THAT(result.status().message(), HasSubstr(what)) << result.status();
}

TEST(WandTest, ReadsTheDocumentedForm) {
  const std::string text =
      "# mocap wand: marker centres along the wand axis, millimetres\n"
      "version: 1\n"
      "name: wand-500\n"
      "units: mm\n"
      "marker_positions_mm: [0, 200, 500]\n"
      "marker_diameter_mm: 14\n";
  auto wand = ParseWandGeometry(text, "wand.yaml");
  ASSERT_TRUE(wand.ok()) << wand.status();
  EXPECT_EQ(wand->name, "wand-500");
  ASSERT_EQ(wand->marker_positions_m.size(), 3u);
  EXPECT_DOUBLE_EQ(wand->marker_positions_m[1], 0.2);
  EXPECT_DOUBLE_EQ(wand->length_m(), 0.5);
  EXPECT_DOUBLE_EQ(wand->marker_diameter_m, 0.014);
  // Name and diameter are optional.
  auto minimal =
      ParseWandGeometry(WandText("units: mm\nmarker_positions_mm: [0, 150, 400, 500]\n"), "w");
  ASSERT_TRUE(minimal.ok()) << minimal.status();
  EXPECT_EQ(minimal->name, "wand");
  EXPECT_DOUBLE_EQ(minimal->marker_diameter_m, 0.014);
}

TEST(WandTest, RoundTripsThroughAFile) {
  WandGeometry wand;
  wand.name = "odd: name # with \"quotes\"";
  wand.marker_positions_m = {0.0, 0.1234567, 0.25, 0.6};
  wand.marker_diameter_m = 0.0095;
  const fs::path path = TempFile("wand_round_trip.yaml");
  ASSERT_TRUE(WriteWandGeometry(wand, path).ok());
  EXPECT_FALSE(fs::exists(path.string() + ".partial"));
  auto back = ReadWandGeometry(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->name, wand.name);
  ASSERT_EQ(back->marker_positions_m.size(), wand.marker_positions_m.size());
  for (std::size_t i = 0; i < wand.marker_positions_m.size(); ++i) {
    EXPECT_NEAR(back->marker_positions_m[i], wand.marker_positions_m[i], 1e-12);
  }
  EXPECT_NEAR(back->marker_diameter_m, wand.marker_diameter_m, 1e-12);
  // Written in millimetres, readable by a person.
  EXPECT_THAT(FormatWandGeometry(wand), HasSubstr("marker_positions_mm: [0, 123.4567, 250, 600]"));
  EXPECT_THAT(FormatWandGeometry(wand), HasSubstr("marker_diameter_mm: 9.5"));
  EXPECT_EQ(FormatWandGeometry(*back), FormatWandGeometry(wand));
}

TEST(WandTest, ValidationNamesTheProblem) {
  auto message = [](std::vector<double> x, double diameter_m = 0.014) {
    WandGeometry wand;
    wand.marker_positions_m = std::move(x);
    wand.marker_diameter_m = diameter_m;
    return ValidateWandGeometry(wand).message();
  };
  EXPECT_EQ(message({0.0, 0.2, 0.5}), "");
  EXPECT_THAT(message({0.0, 0.5}), HasSubstr("at least 3 markers"));
  EXPECT_THAT(message({0.0, 0.3, 0.2}), HasSubstr("strictly increasing"));
  EXPECT_THAT(message({0.0, 0.2, 0.2}), HasSubstr("strictly increasing"));
  EXPECT_THAT(message({0.01, 0.2, 0.5}), HasSubstr("first marker position must be 0"));
  EXPECT_THAT(message({0.0, 0.25, 0.5}), HasSubstr("both ends"));
  // Ratio 255/245 against its inverse: 8% apart; 260/240: 17%.
  EXPECT_THAT(message({0.0, 0.245, 0.5}), HasSubstr("both ends"));
  EXPECT_EQ(message({0.0, 0.24, 0.5}), "");
  // Symmetric spacings (100, 200, 100) read the same from both ends.
  EXPECT_THAT(message({0.0, 0.1, 0.3, 0.4}), HasSubstr("both ends"));
  EXPECT_EQ(message({0.0, 0.1, 0.3, 0.5}), "");
  EXPECT_THAT(message({0.0, 0.2, std::numeric_limits<double>::quiet_NaN()}),
              HasSubstr("not finite"));
  EXPECT_THAT(message({0.0, 0.2, 0.5}, -0.014), HasSubstr("diameter"));
  EXPECT_THAT(message({0.0, 0.2, 0.5}, std::nan("")), HasSubstr("diameter"));
  EXPECT_THAT(message({0.0, 0.01, 0.5}), HasSubstr("closer"));
  WandGeometry unnamed;
  unnamed.name = "";
  unnamed.marker_positions_m = {0.0, 0.2, 0.5};
  EXPECT_THAT(ValidateWandGeometry(unnamed).message(), HasSubstr("name"));
  // Nothing is written for an invalid wand.
  const fs::path path = TempFile("wand_invalid.yaml");
  fs::remove(path);
  unnamed.name = "x";
  unnamed.marker_positions_m = {0.0, 0.25, 0.5};
  EXPECT_FALSE(WriteWandGeometry(unnamed, path).ok());
  EXPECT_FALSE(fs::exists(path));
}

TEST(WandTest, FileErrorsNameFileAndLine) {
  ExpectParseError(
      ParseWandGeometry("version: 2\nunits: mm\nmarker_positions_mm: [0, 200, 500]\n", "w.yaml"),
      "w.yaml:1:", "version 2, this build reads 1");
  ExpectParseError(ParseWandGeometry("units: mm\nmarker_positions_mm: [0, 200, 500]\n", "w.yaml"),
                   "w.yaml:1:", "missing 'version'");
  ExpectParseError(ParseWandGeometry(WandText("marker_positions_mm: [0, 200, 500]\n"), "w.yaml"),
                   "w.yaml:", "missing 'units'");
  ExpectParseError(
      ParseWandGeometry(WandText("units: m\nmarker_positions_mm: [0, 0.2, 0.5]\n"), "w.yaml"),
      "w.yaml:3:", "units must be 'mm', got 'm'");
  ExpectParseError(ParseWandGeometry(WandText("units: mm\n"), "w.yaml"),
                   "w.yaml:", "missing 'marker_positions_mm'");
  ExpectParseError(
      ParseWandGeometry(WandText("units: mm\nmarker_positions_mm: [0, 500]\n"), "w.yaml"),
      "w.yaml:4:", "at least 3 markers");
  ExpectParseError(
      ParseWandGeometry(WandText("units: mm\nmarker_positions_mm: [0, 500, 200]\n"), "w.yaml"),
      "w.yaml:4:", "strictly increasing");
  ExpectParseError(
      ParseWandGeometry(WandText("units: mm\nmarker_positions_mm: [0, 250, 500]\n"), "w.yaml"),
      "w.yaml:4:", "both ends");
  ExpectParseError(
      ParseWandGeometry(WandText("units: mm\nmarker_positions_mm:\n  - 0\n  - 200\n  - .nan\n"),
                        "w.yaml"),
      "w.yaml:7:", "not finite");
  ExpectParseError(
      ParseWandGeometry(WandText("units: mm\nmarker_positions_mm: [0, two, 500]\n"), "w.yaml"),
      "w.yaml:4:", "must be a number, got 'two'");
  ExpectParseError(ParseWandGeometry(WandText("units: mm\nmarker_positions_mm: [0, 200, 500]\n"
                                              "marker_diameter_mm: -14\n"),
                                     "w.yaml"),
                   "w.yaml:5:", "diameter");
  ExpectParseError(ParseWandGeometry(WandText("units: mm\nmarker_positions_mm: [0, 200, 500]\n"
                                              "marker_diametre_mm: 14\n"),
                                     "w.yaml"),
                   "w.yaml:5:", "unknown key 'marker_diametre_mm'");
  ExpectParseError(ParseWandGeometry("version: 1\nunits: [mm\n", "w.yaml"),
                   "w.yaml:", "invalid YAML");
  ExpectParseError(ParseWandGeometry("- 0\n- 200\n", "w.yaml"), "w.yaml", "mapping");
  // An L-frame file is not a wand file.
  ExpectParseError(ParseWandGeometry(WandText("units: mm\nmarkers_mm: [[0, 0, 0]]\n"), "w.yaml"),
                   "w.yaml:4:", "unknown key 'markers_mm'");
  auto missing = ReadWandGeometry(TempFile("no_such_wand.yaml"));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("no_such_wand.yaml"));
}

LFrameGeometry DefaultLFrame() {
  LFrameGeometry lframe;
  // The simulator's L-frame: 0-3 and 1-2 are both 300 mm apart, but no
  // relabelling keeps all distances, so every marker is identifiable.
  lframe.markers_m = {{0.0, 0.0, 0.017}, {0.2, 0.0, 0.017}, {0.5, 0.0, 0.017}, {0.0, 0.3, 0.017}};
  return lframe;
}

TEST(LFrameTest, RoundTripsThroughAFile) {
  LFrameGeometry lframe = DefaultLFrame();
  lframe.name = "studio L";
  lframe.marker_diameter_m = 0.019;
  lframe.markers_m[3].x() = -0.0123;
  ASSERT_TRUE(ValidateLFrameGeometry(lframe).ok()) << ValidateLFrameGeometry(lframe);
  const fs::path path = TempFile("lframe_round_trip.yaml");
  ASSERT_TRUE(WriteLFrameGeometry(lframe, path).ok());
  auto back = ReadLFrameGeometry(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->name, lframe.name);
  ASSERT_EQ(back->markers_m.size(), lframe.markers_m.size());
  for (std::size_t i = 0; i < lframe.markers_m.size(); ++i) {
    EXPECT_LT((back->markers_m[i] - lframe.markers_m[i]).norm(), 1e-12);
  }
  EXPECT_NEAR(back->marker_diameter_m, 0.019, 1e-12);
  EXPECT_THAT(FormatLFrameGeometry(lframe),
              HasSubstr("markers_mm: [[0, 0, 17], [200, 0, 17], [500, 0, 17], [-12.3, 300, 17]]"));
}

TEST(LFrameTest, ReadsTheDocumentedForm) {
  auto lframe = ParseLFrameGeometry(
      "# mocap L-frame: marker centres, millimetres; x long arm, y short arm, z up\n"
      "version: 1\n"
      "name: lframe\n"
      "units: mm\n"
      "markers_mm: [[0, 0, 17], [200, 0, 17], [500, 0, 17], [0, 300, 17]]\n"
      "marker_diameter_mm: 14\n",
      "l.yaml");
  ASSERT_TRUE(lframe.ok()) << lframe.status();
  ASSERT_EQ(lframe->markers_m.size(), 4u);
  EXPECT_LT((lframe->markers_m[3] - Eigen::Vector3d(0.0, 0.3, 0.017)).norm(), 1e-15);
}

TEST(LFrameTest, ValidationNamesTheProblem) {
  auto message = [](std::vector<Eigen::Vector3d> markers) {
    LFrameGeometry lframe;
    lframe.markers_m = std::move(markers);
    return ValidateLFrameGeometry(lframe).message();
  };
  EXPECT_EQ(message(DefaultLFrame().markers_m), "");
  EXPECT_THAT(message({{0, 0, 0}, {0.2, 0, 0}}), HasSubstr("at least 3 markers"));
  EXPECT_THAT(message({{0, 0, 0}, {0.2, 0, 0}, {0.5, 0.002, 0}}), HasSubstr("collinear"));
  EXPECT_THAT(message({{0, 0, 0}, {0.2, 0, 0}, {0.5, 0, 0}, {0.8, 0, 0.001}}),
              HasSubstr("collinear"));
  // Isosceles: the two arm markers swap without changing any distance.
  EXPECT_THAT(message({{0, 0, 0}, {0.3, 0, 0}, {0, 0.3, 0}}), HasSubstr("cannot be told apart"));
  EXPECT_THAT(message({{0, 0, 0}, {0.3, 0, 0}, {0, 0.297, 0}}), HasSubstr("cannot be told apart"));
  EXPECT_EQ(message({{0, 0, 0}, {0.3, 0, 0}, {0, 0.28, 0}}), "");
  // A rectangle has symmetries even though it is not collinear.
  EXPECT_THAT(message({{0, 0, 0}, {0.4, 0, 0}, {0.4, 0.3, 0}, {0, 0.3, 0}}),
              HasSubstr("cannot be told apart"));
  EXPECT_THAT(message({{0, 0, 0}, {0.2, 0, 0}, {0, std::nan(""), 0}}), HasSubstr("not finite"));
  EXPECT_THAT(message({{0, 0, 0}, {0.2, 0, 0}, {0.205, 0, 0}, {0, 0.3, 0}}), HasSubstr("closer"));
  LFrameGeometry bad = DefaultLFrame();
  bad.marker_diameter_m = -1.0;
  EXPECT_THAT(ValidateLFrameGeometry(bad).message(), HasSubstr("diameter"));
}

TEST(LFrameTest, FileErrorsNameFileAndLine) {
  const std::string head = "version: 1\nunits: mm\n";
  ExpectParseError(ParseLFrameGeometry("version: 3\nunits: mm\nmarkers_mm: []\n", "l.yaml"),
                   "l.yaml:1:", "version 3, this build reads 1");
  ExpectParseError(ParseLFrameGeometry("version: 1\nunits: inch\nmarkers_mm: []\n", "l.yaml"),
                   "l.yaml:2:", "units must be 'mm'");
  ExpectParseError(ParseLFrameGeometry(head, "l.yaml"), "l.yaml:", "missing 'markers_mm'");
  ExpectParseError(
      ParseLFrameGeometry(head + "markers_mm: [[0, 0, 17], [200, 0], [0, 300, 17]]\n", "l.yaml"),
      "l.yaml:3:", "marker 1 must be [x, y, z]");
  ExpectParseError(
      ParseLFrameGeometry(
          head + "markers_mm:\n  - [0, 0, 17]\n  - [200, 0, 17]\n  - [500, 0, 17]\n", "l.yaml"),
      "l.yaml:4:", "collinear");  // a block list's mark is its first item
  ExpectParseError(ParseLFrameGeometry(
                       head + "markers_mm: [[0, 0, 17], [300, 0, 17], [0, 300, 17]]\n", "l.yaml"),
                   "l.yaml:3:", "cannot be told apart");
  ExpectParseError(
      ParseLFrameGeometry(head + "markers_mm: [[0, 0, 17], [300, 0, 17], [0, 200, -.inf]]\n",
                          "l.yaml"),
      "l.yaml:3:", "not finite");
  ExpectParseError(ParseLFrameGeometry(head + "marker_positions_mm: [0, 200, 500]\n", "l.yaml"),
                   "l.yaml:3:", "unknown key 'marker_positions_mm'");
}

}  // namespace
}  // namespace mocap::calib
