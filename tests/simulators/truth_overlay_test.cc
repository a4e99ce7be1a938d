#include "mocap/simulators/truth_overlay.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace mocap::simulators {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

capture::FrameIndexEntry Entry(const std::string& camera, std::int64_t sequence,
                               std::int64_t markers, const std::string& image) {
  capture::FrameIndexEntry entry;
  entry.camera = CameraId(camera);
  entry.sequence = sequence;
  entry.markers = markers;
  entry.image = image;
  return entry;
}

TEST(ChooseOverlayFrameTest, MostMarkersOrTheSequenceAskedFor) {
  const std::vector<capture::FrameIndexEntry> frames = {
      Entry("a", 0, 2, "f0.png"), Entry("a", 1, 5, "f1.png"), Entry("a", 2, 5, "f2.png"),
      Entry("a", 3, 9, ""), Entry("b", 0, 7, "g0.png")};
  const capture::FrameIndexEntry* most = ChooseOverlayFrame(frames, "a", -1);
  ASSERT_NE(most, nullptr);
  EXPECT_EQ(most->sequence, 1);  // the first of the ties; sequence 3 has no image
  const capture::FrameIndexEntry* second = ChooseOverlayFrame(frames, "a", 2);
  ASSERT_NE(second, nullptr);
  EXPECT_EQ(second->image, "f2.png");
  EXPECT_EQ(ChooseOverlayFrame(frames, "a", 3), nullptr);
  EXPECT_EQ(ChooseOverlayFrame(frames, "c", -1), nullptr);
}

class DrawTruthOverlayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / "mocap_truth_overlay_test";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    cv::Mat image(80, 100, CV_8U, cv::Scalar(0));
    cv::circle(image, {30, 40}, 3, cv::Scalar(60), cv::FILLED);
    image_ = dir_ / "frame.png";
    ASSERT_TRUE(cv::imwrite(image_.string(), image));
    TruthImagePoint point;
    point.camera = CameraId("sim-0");
    point.marker = "LFHD";
    point.centre_px = Eigen::Vector2d(30.0, 40.0);
    point.radius_px = 3.0;
    truth_ = {point};
  }
  void TearDown() override { fs::remove_all(dir_); }

  cv::Mat Draw(const TruthOverlayOptions& options) {
    auto png = DrawTruthOverlay(image_, "sim-0", 12, truth_, options);
    EXPECT_TRUE(png.ok()) << png.status();
    if (!png.ok()) return {};
    return cv::imdecode(*png, cv::IMREAD_COLOR);
  }

  fs::path dir_;
  fs::path image_;
  std::vector<TruthImagePoint> truth_;
};

TEST_F(DrawTruthOverlayTest, CirclesTheTruthInGreenOnTheBrightenedFrame) {
  const cv::Mat picture = Draw({.gain = 4.0, .zoom = 1, .crop = false});
  ASSERT_EQ(picture.cols, 100);
  ASSERT_EQ(picture.rows, 80);
  // The circle is drawn 3 px outside the marker's radius: 6 px from its centre.
  const cv::Vec3b on_circle = picture.at<cv::Vec3b>(40, 36);
  EXPECT_GT(on_circle[1], on_circle[2] + 50);
  EXPECT_GT(on_circle[1], on_circle[0] + 50);
  // The marker itself is grey, brightened by the gain (60 x 4 = 240).
  const cv::Vec3b centre = picture.at<cv::Vec3b>(40, 30);
  EXPECT_EQ(centre[0], 240);
  EXPECT_EQ(centre[1], 240);
  EXPECT_EQ(centre[2], 240);
}

TEST_F(DrawTruthOverlayTest, TheInsetGoesBesideThePictureAndCropMagnifies) {
  const cv::Mat with_inset = Draw({.gain = 4.0, .zoom = 8, .crop = false});
  // Window of 2 * 6 + 1 px at x8, with an 8 px border either side.
  EXPECT_EQ(with_inset.cols, 100 + 13 * 8 + 16);
  EXPECT_EQ(with_inset.rows, 13 * 8 + 16);
  const cv::Mat cropped = Draw({.gain = 4.0, .zoom = 1, .crop = true});
  // The marker +- 40 px: x -10..70 and y 0..80 within the image, so 70 x 80,
  // widened about its centre to x -5..75 and clipped again (75 x 80); x4
  // (960 / 80, clamped).
  EXPECT_EQ(cropped.rows, 80 * 4);
  EXPECT_EQ(cropped.cols, 75 * 4);
}

TEST_F(DrawTruthOverlayTest, AMissingImageIsNamed) {
  auto png = DrawTruthOverlay(dir_ / "missing.png", "sim-0", 0, truth_, {});
  ASSERT_FALSE(png.ok());
  EXPECT_THAT(png.status().message(), HasSubstr((dir_ / "missing.png").string()));
}

}  // namespace
}  // namespace mocap::simulators
