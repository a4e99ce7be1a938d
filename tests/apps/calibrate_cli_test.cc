// `mocap calibrate` as a user runs it: simulated wand and L-frame takes with
// 0.1 px detection noise, the wand solve, the floor, and the result against
// the simulator's true rig; and the errors a user can provoke.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "mocap/calib/rig.h"
#include "mocap/testing/cli.h"

namespace {

namespace fs = std::filesystem;
using mocap::testing::CommandResult;
using mocap::testing::Mocap;
using mocap::testing::ShellQuote;
using ::testing::HasSubstr;

// Simulated takes shared by the tests (made once).
class CalibrateCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(mocap::testing::ScratchDir("mocap_calibrate_cli_test"));
    const CommandResult wand = Mocap(
        "simulate --default-rig --scene wand --seconds 20 --fps 60 --no-frames "
        "--detections --detection-noise-px 0.1 --outlier-fraction 0.01 --out " +
        ShellQuote(*dir_ / "wand"));
    ASSERT_EQ(wand.exit_code, 0) << wand.output;
    const CommandResult lframe = Mocap(
        "simulate --default-rig --scene lframe --seconds 5 --fps 120 --no-frames "
        "--detections --detection-noise-px 0.1 --out " +
        ShellQuote(*dir_ / "lframe"));
    ASSERT_EQ(lframe.exit_code, 0) << lframe.output;
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
  }
  static fs::path* dir_;
};
fs::path* CalibrateCli::dir_ = nullptr;

TEST_F(CalibrateCli, WandThenFloorReproducesTheTrueRig) {
  const fs::path rig = *dir_ / "solved.yaml";
  const CommandResult wand = Mocap("calibrate wand --take " + ShellQuote(*dir_ / "wand") +
                                   " --json -o " + ShellQuote(rig));
  ASSERT_EQ(wand.exit_code, 0) << wand.output;
  const auto json = nlohmann::json::parse(wand.stdout_text);
  EXPECT_NEAR(json["rms_reprojection_px"].get<double>() / std::sqrt(2.0), 0.1, 0.01);
  EXPECT_NEAR(json["wand_length"]["mean_mm"].get<double>(), 500.0, 0.2);
  EXPECT_EQ(json["cameras"].size(), 6u);
  EXPECT_EQ(json["identification"].size(), 6u);
  EXPECT_TRUE(fs::exists(*dir_ / "solved_report" / "report.md"));
  EXPECT_TRUE(fs::exists(*dir_ / "solved_report" / "report.json"));
  EXPECT_TRUE(fs::exists(*dir_ / "solved_report" / "coverage_sim-0.png"));
  // Progress went to stderr only without --json.
  EXPECT_THAT(wand.stderr_text, ::testing::Not(HasSubstr("bundle adjustment round")));

  const fs::path floored = *dir_ / "floored.yaml";
  const CommandResult floor = Mocap("calibrate floor --take " + ShellQuote(*dir_ / "lframe") +
                                    " --rig " + ShellQuote(rig) + " -o " + ShellQuote(floored));
  ASSERT_EQ(floor.exit_code, 0) << floor.output;
  EXPECT_THAT(floor.stdout_text, HasSubstr("fit RMS"));

  // The simulator's L-frame lies at the world origin: the floored rig is in
  // the true world frame, no alignment needed.
  const CommandResult compare =
      Mocap("calibrate compare " + ShellQuote(floored) + " " +
            ShellQuote(*dir_ / "wand" / "rig.yaml") + " --align none --json");
  ASSERT_EQ(compare.exit_code, 0) << compare.output;
  const auto errors = nlohmann::json::parse(compare.stdout_text);
  EXPECT_LT(errors["worst_centre_error_mm"].get<double>(), 1.0) << compare.stdout_text;
  EXPECT_LT(errors["worst_angle_error_deg"].get<double>(), 0.02) << compare.stdout_text;

  auto read = mocap::calib::ReadRig(floored);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(read->provenance.at("source"), "mocap calibrate wand");
  EXPECT_EQ(read->quality.count("floor_fit_rms_mm"), 1u);
}

TEST_F(CalibrateCli, ProgressAndSummaryArePrinted) {
  const fs::path rig = *dir_ / "plain.yaml";
  const CommandResult run =
      Mocap("calibrate wand --take " + ShellQuote(*dir_ / "wand") + " -o " + ShellQuote(rig));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.stderr_text, HasSubstr("bundle adjustment round 1/"));
  EXPECT_THAT(run.stderr_text, HasSubstr("camera sim-0: wand found in"));
  EXPECT_THAT(run.stdout_text, HasSubstr("grade:"));
  EXPECT_THAT(run.stdout_text, HasSubstr("wand length"));
}

TEST_F(CalibrateCli, WrongWandFileFailsAndWritesNoRig) {
  const fs::path wand = *dir_ / "wrong_wand.yaml";
  std::ofstream(wand) << "version: 1\nname: wrong\nunits: mm\nmarker_positions_mm: [0, 250, "
                         "550]\nmarker_diameter_mm: 14\n";
  const fs::path rig = *dir_ / "never.yaml";
  const CommandResult run = Mocap("calibrate wand --take " + ShellQuote(*dir_ / "wand") +
                                  " --wand " + ShellQuote(wand) + " -o " + ShellQuote(rig));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.stderr_text, HasSubstr("mocap calibrate wand: error:"));
  EXPECT_FALSE(fs::exists(rig));
}

TEST_F(CalibrateCli, IntrinsicsFromAnotherVersionAreRefused) {
  std::string text = mocap::testing::ReadFileText(*dir_ / "wand" / "rig.yaml");
  const auto at = text.find("version: 1");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 10, "version: 7");
  const fs::path bad = *dir_ / "v7.yaml";
  std::ofstream(bad) << text;
  const fs::path rig = *dir_ / "never2.yaml";
  const CommandResult run = Mocap("calibrate wand --take " + ShellQuote(*dir_ / "wand") +
                                  " --intrinsics " + ShellQuote(bad) + " -o " + ShellQuote(rig));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.stderr_text, HasSubstr("v7.yaml"));
  EXPECT_THAT(run.stderr_text, HasSubstr("version 7"));
  EXPECT_FALSE(fs::exists(rig));
}

TEST_F(CalibrateCli, BadArgumentsAreExplained) {
  CommandResult run = Mocap("calibrate wand -o x.yaml");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.stderr_text, HasSubstr("exactly one of --take DIR and --detections CSV"));
  run = Mocap("calibrate wand --detections " + ShellQuote(*dir_ / "wand" / "detections.csv") +
              " -o " + ShellQuote(*dir_ / "never3.yaml"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.stderr_text, HasSubstr("--intrinsics"));
  run = Mocap("calibrate points --take " + ShellQuote(*dir_ / "wand") +
              " --scale sim-0,nope,100 -o " + ShellQuote(*dir_ / "never4.yaml"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.stderr_text, HasSubstr("CAM_A,CAM_B,MM"));
  run = Mocap("calibrate floor --take " + ShellQuote(*dir_ / "wand") + " --rig " +
              ShellQuote(*dir_ / "wand" / "rig.yaml") + " -o " + ShellQuote(*dir_ / "never5.yaml"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.stderr_text, HasSubstr("L-frame"));
  EXPECT_FALSE(fs::exists(*dir_ / "never5.yaml"));
}

TEST_F(CalibrateCli, OneWavedMarkerThenTheFloorGivesAMetricRig) {
  const CommandResult sim = Mocap(
      "simulate --default-rig --scene marker --seconds 20 --fps 60 --no-frames "
      "--detections --detection-noise-px 0.1 --out " +
      ShellQuote(*dir_ / "marker"));
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const fs::path rig = *dir_ / "points.yaml";
  const CommandResult points =
      Mocap("calibrate points --take " + ShellQuote(*dir_ / "marker") + " -o " + ShellQuote(rig));
  ASSERT_EQ(points.exit_code, 0) << points.output;
  EXPECT_THAT(points.stdout_text, HasSubstr("scale: unknown"));
  // Up to scale, the rig is right.
  CommandResult compare =
      Mocap("calibrate compare " + ShellQuote(rig) + " " +
            ShellQuote(*dir_ / "marker" / "rig.yaml") + " --align similarity --json");
  ASSERT_EQ(compare.exit_code, 0) << compare.output;
  auto errors = nlohmann::json::parse(compare.stdout_text);
  EXPECT_LT(errors["worst_centre_error_mm"].get<double>(), 1.0) << compare.stdout_text;
  EXPECT_LT(errors["worst_angle_error_deg"].get<double>(), 0.02) << compare.stdout_text;
  // The L-frame gives it the scale and the world frame.
  const fs::path floored = *dir_ / "points_floored.yaml";
  const CommandResult floor = Mocap("calibrate floor --take " + ShellQuote(*dir_ / "lframe") +
                                    " --rig " + ShellQuote(rig) + " -o " + ShellQuote(floored));
  ASSERT_EQ(floor.exit_code, 0) << floor.output;
  EXPECT_THAT(floor.stdout_text, HasSubstr("scale"));
  compare = Mocap("calibrate compare " + ShellQuote(floored) + " " +
                  ShellQuote(*dir_ / "marker" / "rig.yaml") + " --align none --json");
  ASSERT_EQ(compare.exit_code, 0) << compare.output;
  errors = nlohmann::json::parse(compare.stdout_text);
  EXPECT_LT(errors["worst_centre_error_mm"].get<double>(), 3.0) << compare.stdout_text;
  EXPECT_LT(errors["worst_angle_error_deg"].get<double>(), 0.03) << compare.stdout_text;
}

TEST_F(CalibrateCli, OneCameraIntrinsicsServeEveryCameraOfADetectionsCsv) {
  // A one-camera file as `calibrate intrinsics` writes it, for a CSV of six
  // cameras: the CSV names them (it was read with the intrinsics file's one
  // id and refused every row).
  auto truth = mocap::calib::ReadRig(*dir_ / "wand" / "rig.yaml");
  ASSERT_TRUE(truth.ok()) << truth.status().ToString();
  mocap::calib::Rig one;
  one.cameras = {truth->cameras.front()};
  one.cameras[0].id = mocap::CameraId("camera");
  const fs::path intrinsics = *dir_ / "one_camera.yaml";
  ASSERT_TRUE(mocap::calib::WriteRig(one, intrinsics).ok());
  // An impossible --min-frames stops it before the solve, after the wand was
  // looked for in every camera.
  const fs::path rig = *dir_ / "never6.yaml";
  const CommandResult run =
      Mocap("calibrate wand --detections " + ShellQuote(*dir_ / "wand" / "detections.csv") +
            " --wand " + ShellQuote(*dir_ / "wand" / "wand.yaml") + " --intrinsics " +
            ShellQuote(intrinsics) + " --min-frames 1000000 -o " + ShellQuote(rig));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.stderr_text, HasSubstr("(one model for all cameras)"));
  EXPECT_THAT(run.stderr_text, HasSubstr("camera sim-5: wand found in"));
  EXPECT_THAT(run.stderr_text, HasSubstr("at least 1000000 needed"));
  EXPECT_FALSE(fs::exists(rig));
}

TEST_F(CalibrateCli, ACameraIdThatIsNotUtf8DoesNotBreakTheJson) {
  std::string text = mocap::testing::ReadFileText(*dir_ / "wand" / "rig.yaml");
  const auto at = text.find("id: sim-1");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 9, "id: \"sim-\xff\"");
  const fs::path bad = *dir_ / "latin1_id.yaml";
  std::ofstream(bad) << text;
  const CommandResult run =
      Mocap("calibrate compare " + ShellQuote(bad) + " " + ShellQuote(bad) + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.output;  // nlohmann's strict dump threw: abort
  const auto json = nlohmann::json::parse(run.stdout_text);
  EXPECT_EQ(json["cameras"][1]["id"],
            "sim-\\xff");  // the byte written as \xNN (mocap/core/json_text.h)
}

TEST_F(CalibrateCli, CompareReportsDifferences) {
  const CommandResult same = Mocap("calibrate compare " + ShellQuote(*dir_ / "wand" / "rig.yaml") +
                                   " " + ShellQuote(*dir_ / "wand" / "rig.yaml"));
  ASSERT_EQ(same.exit_code, 0) << same.output;
  EXPECT_THAT(same.stdout_text, HasSubstr("worst: 0.0000 mm"));

  // One camera moved 10 mm, another turned 0.5 degrees about its centre.
  auto rig = mocap::calib::ReadRig(*dir_ / "wand" / "rig.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  mocap::calib::RigCamera& moved = rig->cameras[2];
  moved.cam_from_world =
      mocap::RigidTransform(moved.cam_from_world.rotation(),
                            moved.cam_from_world.translation_m() + Eigen::Vector3d(0.01, 0, 0));
  mocap::calib::RigCamera& turned = rig->cameras[4];
  const mocap::RigidTransform turn(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * M_PI / 180.0, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d::Zero());
  turned.cam_from_world = turn * turned.cam_from_world;
  const fs::path changed = *dir_ / "changed.yaml";
  ASSERT_TRUE(mocap::calib::WriteRig(*rig, changed).ok());
  const CommandResult differ =
      Mocap("calibrate compare " + ShellQuote(changed) + " " +
            ShellQuote(*dir_ / "wand" / "rig.yaml") + " --align none --json");
  ASSERT_EQ(differ.exit_code, 0) << differ.output;
  const auto json = nlohmann::json::parse(differ.stdout_text);
  EXPECT_NEAR(json["cameras"][2]["centre_error_mm"].get<double>(), 10.0, 1e-6);
  EXPECT_NEAR(json["cameras"][2]["angle_error_deg"].get<double>(), 0.0, 1e-6);
  EXPECT_NEAR(json["cameras"][4]["centre_error_mm"].get<double>(), 0.0, 1e-6);
  EXPECT_NEAR(json["cameras"][4]["angle_error_deg"].get<double>(), 0.5, 1e-6);
  EXPECT_NEAR(json["worst_centre_error_mm"].get<double>(), 10.0, 1e-6);
}

}  // namespace
