// Runs `mocap simulate` as a user would: every scene, determinism by seed,
// and the errors a user can provoke.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "mocap/core/analysis/labels.h"
#include "mocap/core/motion_file.h"
#include "mocap/testing/cli.h"
#include "mocap/testing/shared_data.h"

namespace {

namespace fs = std::filesystem;
using mocap::testing::CommandResult;
using mocap::testing::Mocap;
using mocap::testing::ShellQuote;
using mocap::testing::TempDir;
using ::testing::HasSubstr;

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

nlohmann::json TakeJson(const fs::path& dir) {
  return nlohmann::json::parse(Slurp(dir / "take.json"));
}

// A small rig keeps the tests fast; the scenes are the real ones.
const std::string kSmallRig = "--default-rig --cameras 3 --resolution 320x240 ";

TEST(SimulateCliTest, HelpDocumentsEveryOptionWithUnits) {
  const CommandResult run = Mocap("simulate --help");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  for (const char* option :
       {"--rig", "--default-rig", "--scene", "--motion", "--routine", "--seconds", "--fps",
        "--sync", "--noise", "--seed", "--out", "--frames", "--no-frames", "--exposure-us",
        "--bits", "--detections", "--detection-noise-px", "--outlier-fraction"}) {
    EXPECT_THAT(run.stdout_text, HasSubstr(option));
  }
  EXPECT_THAT(run.stdout_text, HasSubstr("Hz"));
  EXPECT_THAT(run.stdout_text, HasSubstr("microseconds"));
  EXPECT_THAT(run.stdout_text, HasSubstr("metres"));
}

TEST(SimulateCliTest, WandTakeWithFramesIsDeterministicBySeed) {
  const fs::path dir = TempDir() / "wand";
  fs::remove_all(dir);
  const std::string common = kSmallRig + "--scene wand --seconds 0.1 --fps 100 ";
  CommandResult run = Mocap("simulate " + common + "--seed 7 --out " + ShellQuote(dir / "a"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.stdout_text, HasSubstr("30 frames"));
  run = Mocap("simulate " + common + "--seed 7 --threads 1 --out " + ShellQuote(dir / "b"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  run = Mocap("simulate " + common + "--seed 8 --out " + ShellQuote(dir / "c"));
  ASSERT_EQ(run.exit_code, 0) << run.output;

  const auto take = TakeJson(dir / "a");
  EXPECT_EQ(take["scene"]["kind"], "wand");
  EXPECT_EQ(take["counts"]["images"], 30);
  EXPECT_THAT(take["command_line"].get<std::string>(), HasSubstr("--seed 7"));
  for (const char* file : {"truth_2d.csv", "frames.csv", "markers.csv", "rig.yaml",
                           "frames/sim-0/00000000.png", "frames/sim-2/00000009.png"}) {
    ASSERT_TRUE(fs::exists(dir / "a" / file)) << file;
    EXPECT_EQ(Slurp(dir / "a" / file), Slurp(dir / "b" / file)) << file;
  }
  EXPECT_NE(Slurp(dir / "a" / "truth_2d.csv"), Slurp(dir / "c" / "truth_2d.csv"));
  EXPECT_NE(Slurp(dir / "a" / "frames/sim-0/00000000.png"),
            Slurp(dir / "c" / "frames/sim-0/00000000.png"));
}

TEST(SimulateCliTest, LFrameTakeSeesAllFourMarkers) {
  const fs::path dir = TempDir() / "lframe";
  fs::remove_all(dir);
  const CommandResult run =
      Mocap("simulate " + kSmallRig + "--scene lframe --seconds 0.05 --out " + ShellQuote(dir));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto take = TakeJson(dir);
  EXPECT_EQ(take["scene"]["kind"], "lframe");
  EXPECT_EQ(take["lframe"]["markers_in_lframe_m"].size(), 4u);
  const int frames = take["counts"]["frames"];
  EXPECT_EQ(take["counts"]["observations_2d"], 4 * frames);
}

TEST(SimulateCliTest, PerformerRoutineTakeHasMotionAndLabels) {
  const fs::path dir = TempDir() / "performer";
  fs::remove_all(dir);
  const CommandResult run = Mocap("simulate " + kSmallRig +
                                  "--scene performer --routine calisthenics --seconds 2 "
                                  "--no-frames --sync free --drop-prob 0.05 --out " +
                                  ShellQuote(dir));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto take = TakeJson(dir);
  EXPECT_EQ(take["scene"]["kind"], "performer");
  EXPECT_EQ(take["counts"]["images"], 0);
  EXPECT_GT(take["counts"]["dropped"], 0);
  EXPECT_FALSE(fs::exists(dir / "frames"));
  EXPECT_EQ(take["markers"].size(), 39u);
  auto motion = mocap::ReadMotionFile(dir / "motion.htr");
  ASSERT_TRUE(motion.ok()) << motion.status();
  EXPECT_EQ(motion->motion.up_axis(), mocap::Axis::kZ);
  auto labels = mocap::analysis::ReadLabelCsv(dir / "labels.csv", motion->motion.num_frames());
  ASSERT_TRUE(labels.ok()) << labels.status();
  ASSERT_FALSE(labels->empty());
  EXPECT_EQ(labels->front().name, "arm_swing");
}

TEST(SimulateCliTest, PerformerDrivenByAMotionFile) {
  MOCAP_SHARED_DATA_OR_SKIP(bvh, "cmu_bvh/131_01.bvh");
  const fs::path dir = TempDir() / "bvh";
  fs::remove_all(dir);
  const CommandResult run = Mocap("simulate " + kSmallRig + "--scene performer --motion " +
                                  ShellQuote(bvh) + " --seconds 0.2 --out " + ShellQuote(dir));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto take = TakeJson(dir);
  EXPECT_GT(take["counts"]["observations_2d"], 0);
  EXPECT_TRUE(fs::exists(dir / "motion.htr"));
  EXPECT_FALSE(fs::exists(dir / "labels.csv"));
}

TEST(SimulateCliTest, BadInputGetsAClearError) {
  const fs::path dir = TempDir() / "errors";
  fs::remove_all(dir);
  CommandResult run = Mocap("simulate --scene wand --out " + ShellQuote(dir / "x"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("--rig RIG.yaml or --default-rig"));

  run = Mocap("simulate " + kSmallRig + "--scene wand --noise loud --out " + ShellQuote(dir / "x"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("--noise"));

  run = Mocap("simulate " + kSmallRig + "--scene wand --routine calisthenics --out " +
              ShellQuote(dir / "x"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("performer only"));

  run =
      Mocap("simulate --default-rig --resolution big --scene wand --out " + ShellQuote(dir / "x"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("--resolution"));

  fs::create_directories(dir / "taken");
  { std::ofstream(dir / "taken" / "keep.txt") << "mine\n"; }
  run = Mocap("simulate " + kSmallRig + "--scene lframe --out " + ShellQuote(dir / "taken"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("not empty"));
  EXPECT_EQ(Slurp(dir / "taken" / "keep.txt"), "mine\n");

  { std::ofstream(dir / "bad_rig.yaml") << "format: mocap-rig\nversion: 1\ncameras: [\n"; }
  run = Mocap("simulate --rig " + ShellQuote(dir / "bad_rig.yaml") + " --scene lframe --out " +
              ShellQuote(dir / "y"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("bad_rig.yaml"));
}

TEST(SimulateCliTest, ARigFileRoundTripsThroughATake) {
  const fs::path dir = TempDir() / "rig_round_trip";
  fs::remove_all(dir);
  CommandResult run = Mocap("simulate " + kSmallRig + "--scene lframe --seconds 0.02 --out " +
                            ShellQuote(dir / "a"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  run = Mocap("simulate --rig " + ShellQuote(dir / "a" / "rig.yaml") +
              " --scene lframe --seconds 0.02 --out " + ShellQuote(dir / "b"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_EQ(Slurp(dir / "a" / "rig.yaml"), Slurp(dir / "b" / "rig.yaml"));
  EXPECT_EQ(Slurp(dir / "a" / "truth_2d.csv"), Slurp(dir / "b" / "truth_2d.csv"));
}

TEST(SimulateCliTest, WritesPropFilesAndSimulatedDetections) {
  const fs::path dir = TempDir() / "detections";
  fs::remove_all(dir);
  CommandResult run = Mocap("simulate " + kSmallRig +
                            "--scene wand --seconds 0.2 --fps 50 --no-frames --detections "
                            "--detection-noise-px 0.1 --outlier-fraction 0.05 --out " +
                            ShellQuote(dir / "wand"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.stdout_text, HasSubstr("detections"));
  auto take = TakeJson(dir / "wand");
  EXPECT_EQ(take["files"]["detections"], "detections.csv");
  EXPECT_EQ(take["files"]["wand"], "wand.yaml");
  EXPECT_EQ(take["detections"]["noise_px"], 0.1);
  const std::string csv = Slurp(dir / "wand" / "detections.csv");
  EXPECT_THAT(csv, ::testing::StartsWith("frame,camera,x_px,y_px,"));
  EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 20);
  EXPECT_THAT(Slurp(dir / "wand" / "wand.yaml"), HasSubstr("marker_positions_mm: [0, 200, 500]"));

  run = Mocap("simulate " + kSmallRig + "--scene lframe --seconds 0.02 --no-frames --out " +
              ShellQuote(dir / "lframe"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  take = TakeJson(dir / "lframe");
  EXPECT_EQ(take["files"]["lframe"], "lframe.yaml");
  EXPECT_FALSE(take["files"].contains("detections"));
  EXPECT_FALSE(fs::exists(dir / "lframe" / "detections.csv"));
  // Marker centres 10 mm frame + 7 mm radius above the floor.
  EXPECT_THAT(Slurp(dir / "lframe" / "lframe.yaml"), HasSubstr("[0, 0, 17], [200, 0, 17]"));
}

TEST(SimulateCliTest, BadDetectionOptionsGetAClearError) {
  const fs::path dir = TempDir() / "detection_errors";
  fs::remove_all(dir);
  const std::string common = "simulate " + kSmallRig + "--scene wand --seconds 0.05 --no-frames ";
  CommandResult run =
      Mocap(common + "--detections --outlier-fraction 2 --out " + ShellQuote(dir / "a"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("--outlier-fraction"));
  EXPECT_THAT(run.output, HasSubstr("between 0 and 1, got '2'"));
  run = Mocap(common + "--detections --detection-noise-px -0.5 --out " + ShellQuote(dir / "b"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("--detection-noise-px"));
  run = Mocap(common + "--outlier-fraction 0.1 --out " + ShellQuote(dir / "c"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("--detections"));
  EXPECT_FALSE(fs::exists(dir / "a"));
  EXPECT_FALSE(fs::exists(dir / "b"));
  EXPECT_FALSE(fs::exists(dir / "c"));
}

}  // namespace
