// mocap overlay: a simulated take's 2-D truth drawn over one of its frames.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "mocap/testing/cli.h"

namespace {

namespace fs = std::filesystem;
using mocap::testing::CommandResult;
using mocap::testing::Mocap;
using mocap::testing::ShellQuote;
using ::testing::HasSubstr;

// Bottom rows holding the caption (green text whatever the truth).
constexpr int kCaptionRows = 24;

// Pixels clearly green (the truth colour) above the caption; the frame
// itself is grey (R = G = B).
int GreenPixelsAboveCaption(const cv::Mat& bgr) {
  int green = 0;
  for (int y = 0; y < bgr.rows - kCaptionRows; ++y) {
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b& p = bgr.at<cv::Vec3b>(y, x);
      if (p[1] > p[0] + 40 && p[1] > p[2] + 40) ++green;
    }
  }
  return green;
}

class OverlayCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    take_ = new fs::path(mocap::testing::TempDir() / "take");
    fs::remove_all(*take_);
    const CommandResult run = Mocap(
        "simulate --default-rig --cameras 3 --resolution 320x240 --scene lframe --seconds 0.05 "
        "--out " +
        ShellQuote(*take_));
    ASSERT_EQ(run.exit_code, 0) << run.output;
  }
  static void TearDownTestSuite() {
    delete take_;
    take_ = nullptr;
  }
  static fs::path* take_;
};
fs::path* OverlayCli::take_ = nullptr;

TEST_F(OverlayCli, WritesThePngWithTheTruthCircles) {
  const fs::path out = mocap::testing::TempDir() / "overlay.png";
  fs::remove(out);
  // --zoom 1: no inset, so the picture is the frame, pixel for pixel.
  const CommandResult run =
      Mocap("overlay " + ShellQuote(*take_) + " --camera sim-1 --zoom 1 -o " + ShellQuote(out));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.stdout_text, HasSubstr("camera sim-1"));
  EXPECT_THAT(run.stdout_text, HasSubstr("4 markers"));
  const cv::Mat picture = cv::imread(out.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(picture.empty()) << out;
  EXPECT_EQ(picture.cols, 320);
  EXPECT_EQ(picture.rows, 240);
  EXPECT_GT(GreenPixelsAboveCaption(picture), 4 * 10) << "four circles of a few pixels each";

  // The default inset (zoom 8) widens the picture beside the frame.
  const fs::path zoomed = mocap::testing::TempDir() / "overlay_zoomed.png";
  fs::remove(zoomed);
  ASSERT_EQ(
      Mocap("overlay " + ShellQuote(*take_) + " --camera sim-1 -o " + ShellQuote(zoomed)).exit_code,
      0);
  const cv::Mat with_inset = cv::imread(zoomed.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(with_inset.empty());
  EXPECT_GT(with_inset.cols, 320);
}

TEST_F(OverlayCli, ABadCameraOrSequenceIsAnErrorNamingIt) {
  const fs::path out = mocap::testing::TempDir() / "bad.png";
  CommandResult run =
      Mocap("overlay " + ShellQuote(*take_) + " --camera sim-9 -o " + ShellQuote(out));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.stderr_text, HasSubstr("'sim-9'"));
  run = Mocap("overlay " + ShellQuote(*take_) + " --camera sim-0 --sequence 987654 -o " +
              ShellQuote(out));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.stderr_text, HasSubstr("sequence 987654"));
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(OverlayCli, RefusesToWriteOverAFileOfTheTake) {
  const fs::path frame = *take_ / "frames" / "sim-0" / "00000000.png";
  ASSERT_TRUE(fs::exists(frame));
  const std::string before = mocap::testing::ReadFileText(frame);
  const CommandResult run = Mocap("overlay " + ShellQuote(*take_) + " -o " + ShellQuote(frame));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.stderr_text, HasSubstr("is a file of the take being read"));
  EXPECT_EQ(mocap::testing::ReadFileText(frame), before);
  // Not a PNG name: refused before anything is read.
  const CommandResult jpeg = Mocap("overlay " + ShellQuote(*take_) + " -o " +
                                   ShellQuote(mocap::testing::TempDir() / "x.jpg"));
  EXPECT_NE(jpeg.exit_code, 0);
  EXPECT_THAT(jpeg.stderr_text, HasSubstr(".png"));
}

}  // namespace
