// Runs `mocap capture` as a user would: a simulated session recorded with
// its frames, replayed to the same detections, stopped with Ctrl-C.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "mocap/capture/recording.h"
#include "mocap/testing/cli.h"

namespace {

namespace fs = std::filesystem;
using mocap::testing::CommandResult;
using mocap::testing::Mocap;
using mocap::testing::ShellQuote;
using mocap::testing::TempDir;
using ::testing::HasSubstr;

std::vector<mocap::capture::FrameSet> ReadSets(const fs::path& take) {
  auto reader = mocap::capture::RecordingReader::Open(take);
  EXPECT_TRUE(reader.ok()) << reader.status();
  if (!reader.ok()) return {};
  EXPECT_TRUE((*reader)->complete());
  EXPECT_TRUE((*reader)->warnings().empty());
  auto sets = (*reader)->ReadAll();
  EXPECT_TRUE(sets.ok()) << sets.status();
  return sets.ok() ? std::move(sets).value() : std::vector<mocap::capture::FrameSet>{};
}

// --sets ends a take after that many frame sets (checked every 20 ms of
// the loop, so a few more may come), long before its --duration.
TEST(CaptureCliTest, SetsEndsTheTakeByCount) {
  const fs::path dir = TempDir() / "sets";
  fs::remove_all(dir);
  const CommandResult run = Mocap(
      "capture --default-rig --source sim --scene wand --duration 20 "
      "--fps 30 --sets 10 --quiet --out " +
      ShellQuote(dir));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto sets = ReadSets(dir);
  EXPECT_GE(sets.size(), 10u);
  EXPECT_LT(sets.size(), 600u);  // the whole 20 s at 30 fps
}

TEST(CaptureCliTest, SimulatedTakeReplaysToTheSameDetections) {
  const fs::path dir = TempDir() / "replay";
  fs::remove_all(dir);
  CommandResult run = Mocap(
      "capture --default-rig --source sim --scene wand --duration 0.1 "
      "--fast --frames --quiet --out " +
      ShellQuote(dir / "live"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.stdout_text, HasSubstr("recorded 12 frame sets"));
  EXPECT_THAT(run.output, HasSubstr("72 raw frames recorded, 0 left out"));
  run = Mocap("capture --source replay:" + (dir / "live").string() + " --fast --quiet --out " +
              ShellQuote(dir / "again"));
  ASSERT_EQ(run.exit_code, 0) << run.output;

  const auto live = ReadSets(dir / "live");
  const auto again = ReadSets(dir / "again");
  ASSERT_EQ(live.size(), 12u);
  ASSERT_EQ(again.size(), live.size());
  int blobs = 0;
  for (std::size_t s = 0; s < live.size(); ++s) {
    ASSERT_EQ(live[s].cameras.size(), 6u);
    ASSERT_EQ(again[s].cameras.size(), 6u);
    for (std::size_t c = 0; c < 6; ++c) {
      const auto& a = live[s].cameras[c];
      const auto& b = again[s].cameras[c];
      ASSERT_EQ(a.present, b.present);
      EXPECT_EQ(a.detections.sequence, b.detections.sequence);
      ASSERT_EQ(a.detections.blobs.size(), b.detections.blobs.size());
      for (std::size_t k = 0; k < a.detections.blobs.size(); ++k) {
        EXPECT_EQ(a.detections.blobs[k].centroid_px, b.detections.blobs[k].centroid_px);
        EXPECT_EQ(a.detections.blobs[k].area_px, b.detections.blobs[k].area_px);
        ++blobs;
      }
    }
  }
  EXPECT_GT(blobs, 12 * 6 * 3 / 2);  // the wand's markers (and the strobes)
}

TEST(CaptureCliTest, CtrlCStopsCleanlyWithEverythingRecorded) {
  const fs::path dir = TempDir() / "interrupt";
  fs::remove_all(dir);
  // Real time, far longer than we wait: SIGINT after 1.5 s.
  const CommandResult live = mocap::testing::RunCommand(
      "timeout", "--preserve-status -s INT 1.5 " + mocap::testing::MocapBinary() +
                     " capture --default-rig --source sim --scene lframe --duration 60 --out " +
                     ShellQuote(dir));
  ASSERT_EQ(live.exit_code, 0) << live.output;
  EXPECT_THAT(live.stdout_text, HasSubstr("(interrupted)"));
  const auto sets = ReadSets(dir);
  EXPECT_GT(sets.size(), 5u);  // some of 1.5 s at 120 fps (sanitizer builds are slow)
  EXPECT_LT(sets.size(), 60u * 120u);
}

TEST(DetectCliTest, DetectsASimulatedTakeAndComparesWithItsTruth) {
  const fs::path dir = TempDir() / "detect";
  fs::remove_all(dir);
  CommandResult run = Mocap(
      "simulate --default-rig --cameras 2 --scene lframe --seconds 0.05 "
      "--no-strobes --out " +
      ShellQuote(dir / "take"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  run = Mocap("detect " + ShellQuote(dir / "take") + " -o " + ShellQuote(dir / "det.csv"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  // Two cameras, six frames each, four L-frame markers, nothing else bright.
  EXPECT_THAT(run.stdout_text, HasSubstr("6 frame sets, 12 frames, 48 blobs"));
  EXPECT_THAT(run.stdout_text, HasSubstr("48 of 48 markers found"));
  std::ifstream in(dir / "det.csv");
  int rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  EXPECT_EQ(rows, 1 + 48);
  run = Mocap("detect " + ShellQuote(dir / "nothing") + " -o " + ShellQuote(dir / "x.csv"));
  EXPECT_NE(run.exit_code, 0);
}

TEST(CaptureCliTest, BadInputGetsAClearError) {
  const fs::path dir = TempDir() / "errors";
  fs::remove_all(dir);
  CommandResult run = Mocap("capture --source sim --out " + ShellQuote(dir / "x"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("--rig RIG.yaml or --default-rig"));
  run = Mocap("capture --source replay:" + (dir / "nothing").string() + " --out " +
              ShellQuote(dir / "y"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("nothing"));
  run = Mocap("capture --default-rig --source usb --out " + ShellQuote(dir / "z"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("replay:DIR"));
  fs::create_directories(dir / "taken");
  { std::ofstream(dir / "taken" / "keep.txt") << "mine\n"; }
  run = Mocap("capture --default-rig --source sim --duration 0.1 --fast --quiet --out " +
              ShellQuote(dir / "taken"));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("not empty"));
  EXPECT_TRUE(fs::exists(dir / "taken" / "keep.txt"));
}

}  // namespace
