// `mocap reconstruct`, `mocap evaluate reconstruction` and `mocap demo` as a
// user runs them, and the errors a user can provoke.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "mocap/testing/cli.h"

namespace {

namespace fs = std::filesystem;
using mocap::testing::CommandResult;
using mocap::testing::Mocap;
using mocap::testing::ShellQuote;
using ::testing::HasSubstr;

nlohmann::json Json(const CommandResult& result) {
  auto json = nlohmann::json::parse(result.stdout_text, nullptr, false);
  EXPECT_FALSE(json.is_discarded()) << result.output;
  return json;
}

class ReconstructCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(mocap::testing::ScratchDir("mocap_reconstruct_cli_test"));
    // The routine's first 2 s (standing, the arm swings begin), 0.1 px noise.
    const CommandResult made = Mocap(
        "simulate --default-rig --scene performer --seconds 2 --no-frames --detections "
        "--detection-noise-px 0.1 --out " +
        ShellQuote(*dir_ / "take"));
    ASSERT_EQ(made.exit_code, 0) << made.output;
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
  }
  static fs::path* dir_;
};
fs::path* ReconstructCli::dir_ = nullptr;

TEST_F(ReconstructCli, ReconstructsAndEvaluatesASimulatedTake) {
  const fs::path take = *dir_ / "take";
  ASSERT_TRUE(fs::exists(take / "markerset.yaml"));
  const fs::path out = *dir_ / "result";
  const CommandResult run =
      Mocap("reconstruct --take " + ShellQuote(take) + " --rig " + ShellQuote(take / "rig.yaml") +
            " --markerset " + ShellQuote(take / "markerset.yaml") + " -o " +
            ShellQuote(out.string() + ".htr") + " --c3d " + ShellQuote(out.string() + ".c3d") +
            " --trc " + ShellQuote(out.string() + ".trc") + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json summary = Json(run);
  EXPECT_GT(summary["labelled_points"].get<int>(), 39 * 200);
  EXPECT_EQ(summary["frames"].get<int>(), 240);
  EXPECT_TRUE(summary.contains("skeleton"));

  const CommandResult eval = Mocap("evaluate reconstruction --take " + ShellQuote(take) +
                                   " --result " + ShellQuote(out.string() + ".c3d") + " --json");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  const nlohmann::json e = Json(eval);
  EXPECT_LT(e["rms_error_mm"].get<double>(), 0.5) << e.dump(2);
  EXPECT_GE(e["reconstructed_percent"].get<double>(), 99.5) << e.dump(2);
  EXPECT_GE(e["labelled_correct_percent"].get<double>(), 99.9) << e.dump(2);
  EXPECT_EQ(e["ghosts"].get<int>(), 0);
  EXPECT_EQ(e["frame_offset"].get<int>(), 0);
  ASSERT_FALSE(e["joint_angles"].empty());
  EXPECT_EQ(e["joint_angles"].back()["segment"], "all");

  // The TRC gives the same evaluation as the C3D (same data, other format).
  const CommandResult eval_trc =
      Mocap("evaluate reconstruction --take " + ShellQuote(take) + " --result " +
            ShellQuote(out.string() + ".trc") + " --json");
  ASSERT_EQ(eval_trc.exit_code, 0) << eval_trc.output;
  EXPECT_NEAR(Json(eval_trc)["rms_error_mm"].get<double>(), e["rms_error_mm"].get<double>(), 0.01);

  // The exported files read back identically: rewritten by `convert`, the
  // C3D is the same bytes, the TRC the same text after line 1 (which names
  // the file).
  const fs::path again = *dir_ / "again";
  ASSERT_EQ(Mocap("convert " + ShellQuote(out.string() + ".c3d") + " " +
                  ShellQuote(again.string() + ".c3d"))
                .exit_code,
            0);
  EXPECT_EQ(mocap::testing::ReadFileText(again.string() + ".c3d"),
            mocap::testing::ReadFileText(out.string() + ".c3d"));
  ASSERT_EQ(Mocap("convert " + ShellQuote(out.string() + ".trc") + " " +
                  ShellQuote(again.string() + ".trc"))
                .exit_code,
            0);
  const auto after_first_line = [](const std::string& text) {
    return text.substr(text.find('\n'));
  };
  EXPECT_EQ(after_first_line(mocap::testing::ReadFileText(again.string() + ".trc")),
            after_first_line(mocap::testing::ReadFileText(out.string() + ".trc")));

  // The exported files are ordinary motion/marker files to the other commands.
  const CommandResult info = Mocap("info " + ShellQuote(out.string() + ".c3d") + " --json");
  ASSERT_EQ(info.exit_code, 0) << info.output;
  const CommandResult htr = Mocap("info " + ShellQuote(out.string() + ".htr") + " --json");
  ASSERT_EQ(htr.exit_code, 0) << htr.output;
  EXPECT_EQ(Json(htr)["frames"].get<int>(), 240);

  // Text output names the figures.
  const CommandResult text = Mocap("evaluate reconstruction --take " + ShellQuote(take) +
                                   " --result " + ShellQuote(out.string() + ".htr"));
  ASSERT_EQ(text.exit_code, 0) << text.output;
  EXPECT_THAT(text.stdout_text, HasSubstr("3-D error"));
  EXPECT_THAT(text.stdout_text, HasSubstr("joint angles"));
}

TEST_F(ReconstructCli, ExplainsBadInput) {
  const fs::path take = *dir_ / "take";
  // No calibration: a take folder with detections but no rig anywhere.
  const fs::path bare = *dir_ / "bare";
  fs::create_directories(bare);
  fs::copy_file(take / "detections.csv", bare / "detections.csv");
  CommandResult r =
      Mocap("reconstruct --take " + ShellQuote(bare) + " --markerset " +
            ShellQuote(take / "markerset.yaml") + " -o " + ShellQuote(*dir_ / "x.htr"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr("no calibration"));
  EXPECT_FALSE(fs::exists(*dir_ / "x.htr"));

  // A rig that does not know the take's cameras.
  std::string rig = mocap::testing::ReadFileText(take / "rig.yaml");
  for (std::size_t at = rig.find("sim-3"); at != std::string::npos; at = rig.find("sim-3", at)) {
    rig.replace(at, 5, "cam-x");
  }
  std::ofstream(*dir_ / "other_rig.yaml") << rig;
  r = Mocap("reconstruct --take " + ShellQuote(take) + " --rig " +
            ShellQuote(*dir_ / "other_rig.yaml") + " -o " + ShellQuote(*dir_ / "x.htr"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr("sim-3"));

  // A marker-set file that is not one.
  std::ofstream(*dir_ / "bad_set.yaml") << "format: mocap-markerset\nversion: 99\n";
  r = Mocap("reconstruct --take " + ShellQuote(take) + " --markerset " +
            ShellQuote(*dir_ / "bad_set.yaml") + " -o " + ShellQuote(*dir_ / "x.htr"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr("bad_set.yaml"));

  // A set that fits only in part: half the performer's markers and one it
  // does not wear. The outputs are written, with warnings naming both.
  {
    const std::string full = mocap::testing::ReadFileText(take / "markerset.yaml");
    std::size_t at = full.find("\nmarkers:\n");
    ASSERT_NE(at, std::string::npos);
    at += 10;
    for (int i = 0; i < 20; ++i) at = full.find('\n', at + 1);
    std::ofstream(*dir_ / "partial_set.yaml")
        << full.substr(0, at + 1)
        << "  - {name: EXTRA, segment: Head, offset_in_segment_mm: [0, 0, 400], diameter_mm: 14}\n";
    r = Mocap("reconstruct --take " + ShellQuote(take) + " --markerset " +
              ShellQuote(*dir_ / "partial_set.yaml") + " --trc " +
              ShellQuote(*dir_ / "partial.trc"));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_THAT(r.stderr_text, HasSubstr("match no marker of"));
    EXPECT_THAT(r.stderr_text, HasSubstr("were never labelled: EXTRA"));
    EXPECT_TRUE(fs::exists(*dir_ / "partial.trc"));
  }

  // Nothing to write.
  r = Mocap("reconstruct --take " + ShellQuote(take));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr("nothing to write"));

  // Evaluating against a folder without truth, and a truncated result.
  r = Mocap("evaluate reconstruction --take " + ShellQuote(bare) + " --result " +
            ShellQuote(take / "markerset.yaml"));
  EXPECT_EQ(r.exit_code, 1);
  std::ofstream(*dir_ / "cut.c3d") << std::string(700, '\0');
  r = Mocap("evaluate reconstruction --take " + ShellQuote(take) + " --result " +
            ShellQuote(*dir_ / "cut.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr("cut.c3d"));
}

// Free-running cameras: the recorded skews let the tracker move each ray to
// the set's instant; without them the error grows with the markers' speed.
TEST_F(ReconstructCli, FreeRunningSkewIsCompensated) {
  const fs::path take = *dir_ / "free";
  const CommandResult made = Mocap(
      "simulate --default-rig --scene performer --seconds 6 --no-frames --detections "
      "--detection-noise-px 0.1 --sync free --out " +
      ShellQuote(take));
  ASSERT_EQ(made.exit_code, 0) << made.output;
  double rms_mm[2] = {0.0, 0.0};
  for (int compensate = 0; compensate < 2; ++compensate) {
    const fs::path out = *dir_ / (compensate ? "free_on.c3d" : "free_off.c3d");
    const CommandResult run =
        Mocap("reconstruct --take " + ShellQuote(take) + " --no-skeleton --c3d " + ShellQuote(out) +
              (compensate ? "" : " --no-skew-compensation"));
    ASSERT_EQ(run.exit_code, 0) << run.output;
    const CommandResult eval = Mocap("evaluate reconstruction --take " + ShellQuote(take) +
                                     " --result " + ShellQuote(out) + " --json");
    ASSERT_EQ(eval.exit_code, 0) << eval.output;
    const nlohmann::json e = Json(eval);
    EXPECT_EQ(e["ghosts"].get<int>(), 0) << e.dump(2);
    EXPECT_GE(e["labelled_correct_percent"].get<double>(), 99.9) << e.dump(2);
    rms_mm[compensate] = e["rms_error_mm"].get<double>();
  }
  EXPECT_LT(rms_mm[1], 0.6);
  EXPECT_LT(rms_mm[1], 0.6 * rms_mm[0]) << "compensated " << rms_mm[1] << " mm, not " << rms_mm[0];
}

TEST(DemoCli, RunsTheWholeSessionAndReports) {
  const fs::path dir = mocap::testing::ScratchDir("mocap_demo_cli_test");
  const fs::path out = dir / "demo";
  const CommandResult demo =
      Mocap("demo --seconds 3 --wand-seconds 12 --lframe-seconds 2 --out " + ShellQuote(out));
  ASSERT_EQ(demo.exit_code, 0) << demo.output;
  const std::string report = mocap::testing::ReadFileText(out / "report.md");
  EXPECT_THAT(report, HasSubstr("3-D marker error"));
  EXPECT_THAT(report, HasSubstr("recognition"));
  EXPECT_TRUE(fs::exists(out / "performer.htr"));
  EXPECT_TRUE(fs::exists(out / "performer.c3d"));
  EXPECT_TRUE(fs::exists(out / "rig.yaml"));
  // Nothing recorded is overwritten.
  const CommandResult again = Mocap("demo --seconds 3 --out " + ShellQuote(out));
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_THAT(again.stderr_text, HasSubstr("not empty"));
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
