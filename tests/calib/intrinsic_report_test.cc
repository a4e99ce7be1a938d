#include "mocap/calib/intrinsic_report.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <regex>
#include <string>

namespace mocap::calib {
namespace {

using ::testing::HasSubstr;

// Four views: used, used with a note, rejected, without the pattern.
IntrinsicResult TestResult() {
  Distortion d;
  d.k1 = -0.25;
  d.k2 = 0.125;
  d.p1 = 0.001;
  d.p2 = -0.002;
  d.k3 = 0.0;
  d.k4 = 0.5;
  IntrinsicResult result;
  result.model = CameraModel(640, 480, PinholeIntrinsics{600.0, 601.5, 320.25, 240.5}, d);
  result.rms_px = 0.2345;
  result.views_used = 2;
  result.views = {
      {"a.png", true, 54, 0.21, false, ""},
      {"long_name_b.png", true, 54, 0.25, false, "corner order flipped, reordered"},
      {"c.png", true, 54, 0.0, true, "rms 2.31 px"},
      {"d.png", false, 0, 0.0, false, "no pattern"},
  };
  return result;
}

TEST(IntrinsicReportTest, BriefReportCountsViewsAndSaysHowTheSolveEnded) {
  IntrinsicResult result = TestResult();
  EXPECT_EQ(result.BriefReport(),
            "2 of 4 views (1 rejected), RMS 0.234 px (converged); 640x480 px, fx 600.0 fy "
            "601.5 px");
  result.termination = Termination::kIterationLimit;
  EXPECT_THAT(result.BriefReport(), HasSubstr("(iteration limit)"));
}

TEST(IntrinsicReportTest, SummaryTextHasAViewTableTheCameraAndTheError) {
  const std::string text = IntrinsicSummaryText(TestResult(), CameraId("cam-a"), false);
  // The image column is as wide as the longest name (15).
  EXPECT_THAT(text, HasSubstr("image            corners   rms px  status\n"));
  EXPECT_THAT(text, HasSubstr("a.png                 54    0.210  used\n"));
  EXPECT_THAT(
      text,
      HasSubstr("long_name_b.png       54    0.250  used (corner order flipped, reordered)\n"));
  EXPECT_THAT(text, HasSubstr("c.png                 54        -  rejected: rms 2.31 px\n"));
  EXPECT_THAT(text, HasSubstr("d.png                  0        -  not used: no pattern\n"));
  EXPECT_THAT(text, HasSubstr("camera cam-a: 640x480 px, fx 600.000 fy 601.500 cx 320.250 cy "
                              "240.500 px\n"));
  EXPECT_THAT(text, HasSubstr("distortion: k1 -0.25 k2 0.125 p1 0.001 p2 -0.002 k3 0\n"));
  EXPECT_THAT(text, ::testing::EndsWith("RMS reprojection error 0.2345 px over 2 of 4 views"));
  // k4-k6 only with the rational model.
  EXPECT_THAT(IntrinsicSummaryText(TestResult(), CameraId("cam-a"), true),
              HasSubstr("k3 0 k4 0.5 k5 0 k6 0\n"));
}

TEST(IntrinsicReportTest, JsonHoldsTheModelAndEveryView) {
  const nlohmann::json json = IntrinsicResultJson(TestResult(), CameraId("cam-a"), false);
  EXPECT_EQ(json["camera_id"], "cam-a");
  EXPECT_EQ(json["views_used"], 2);
  EXPECT_EQ(json["width_px"], 640);
  EXPECT_EQ(json["fy"], 601.5);
  EXPECT_EQ(json["distortion"]["k1"], -0.25);
  EXPECT_FALSE(json["distortion"].contains("k4"));
  EXPECT_EQ(IntrinsicResultJson(TestResult(), CameraId("cam-a"), true)["distortion"]["k4"], 0.5);
  ASSERT_EQ(json["views"].size(), 4u);
  EXPECT_EQ(json["views"][2]["used"], false);
  EXPECT_EQ(json["views"][2]["rejected"], true);
  EXPECT_EQ(json["views"][1]["used"], true);
  EXPECT_EQ(json["views"][3]["pattern_found"], false);
  EXPECT_EQ(json["views"][3]["reason"], "no pattern");
}

TEST(IntrinsicReportTest, RigHoldsTheCameraAtTheOriginWithItsProvenance) {
  const IntrinsicResult result = TestResult();
  const Rig rig = IntrinsicRig(result, CameraId("cam-a"), "chessboard:9x6", 24.5, 4);
  ASSERT_EQ(rig.cameras.size(), 1u);
  EXPECT_EQ(rig.cameras[0].id.str(), "cam-a");
  EXPECT_EQ(rig.cameras[0].model.intrinsics().fx_px, 600.0);
  EXPECT_EQ(rig.cameras[0].model.distortion().k4, 0.5);
  EXPECT_EQ(rig.cameras[0].cam_from_world.translation_m(), Eigen::Vector3d::Zero());
  EXPECT_EQ(rig.provenance.at("source"), "mocap calibrate intrinsics");
  EXPECT_EQ(rig.provenance.at("pattern"), "chessboard:9x6");
  EXPECT_EQ(rig.provenance.at("square_mm"), "24.5");
  EXPECT_EQ(rig.provenance.at("images"), "4");
  EXPECT_TRUE(
      std::regex_match(rig.provenance.at("created"),
                       std::regex("[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}Z")))
      << rig.provenance.at("created");
  EXPECT_EQ(rig.quality.at("rms_reprojection_px"), 0.2345);
  EXPECT_EQ(rig.quality.at("views_used"), 2.0);
  EXPECT_TRUE(ValidateRig(rig).ok());
}

}  // namespace
}  // namespace mocap::calib
