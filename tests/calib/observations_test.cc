#include "mocap/calib/observations.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace mocap::calib {
namespace {

// Camera 0 sees a strobe fixed at one pixel (with centroid jitter) in every
// frame and a moving marker; camera 1 only the moving marker.
std::vector<BlobFrame> StrobeAndMarker(int frames) {
  std::mt19937 rng(5);
  std::normal_distribution<double> jitter(0.0, 0.05);
  std::vector<BlobFrame> out;
  for (int f = 0; f < frames; ++f) {
    BlobFrame frame;
    frame.frame = f;
    const Eigen::Vector2d moving(100.0 + 3.0 * f, 200.0 + 1.5 * f);
    frame.views.push_back({0, {Eigen::Vector2d(400.75 + jitter(rng), 300.25 + jitter(rng)), moving}});
    frame.views.push_back({1, {moving + Eigen::Vector2d(10, 10)}});
    out.push_back(frame);
  }
  return out;
}

TEST(RemoveStaticBlobs, RemovesAStrobeAndKeepsTheMovingMarker) {
  std::vector<BlobFrame> frames = StrobeAndMarker(100);
  const auto removed = RemoveStaticBlobs(frames, 2);
  ASSERT_EQ(removed.size(), 2u);
  EXPECT_EQ(removed[0], 100);
  EXPECT_EQ(removed[1], 0);
  for (const BlobFrame& frame : frames) {
    ASSERT_EQ(frame.views[0].blobs_px.size(), 1u);
    EXPECT_LT(frame.views[0].blobs_px[0].x(), 400.0);  // the moving one
    EXPECT_EQ(frame.views[1].blobs_px.size(), 1u);
  }
}

TEST(RemoveStaticBlobs, AStaticBlobOnACellEdgeIsStillFound) {
  std::vector<BlobFrame> frames;
  std::mt19937 rng(9);
  std::normal_distribution<double> jitter(0.0, 0.2);
  for (int f = 0; f < 50; ++f) {
    // 1.5 px cells: x = 3.0 is a cell boundary, so the jitter splits it.
    frames.push_back({f, {{0, {Eigen::Vector2d(3.0 + jitter(rng), 4.5 + jitter(rng))}}}});
  }
  const auto removed = RemoveStaticBlobs(frames, 1);
  EXPECT_EQ(removed[0], 50);
}

TEST(RemoveStaticBlobs, LeavesShortTakesAndBadIndicesAlone) {
  std::vector<BlobFrame> frames = StrobeAndMarker(5);  // below min_frames
  frames[0].views.push_back({7, {Eigen::Vector2d(1, 1)}});  // camera outside the rig
  const auto removed = RemoveStaticBlobs(frames, 2);
  EXPECT_EQ(removed[0], 0);
  EXPECT_EQ(frames[0].views[0].blobs_px.size(), 2u);
  EXPECT_EQ(frames[0].views[2].blobs_px.size(), 1u);
}

TEST(RemoveStaticBlobs, NonFiniteAndFarOffBlobsAreNoPlace) {
  // A broken detector's NaN centroid in every frame of camera 1, and values
  // far beyond int's range: none is a static blob (casting them to a cell
  // index was undefined, and put them all in one cell).
  std::vector<BlobFrame> frames = StrobeAndMarker(20);
  for (BlobFrame& frame : frames) {
    frame.views[1].blobs_px.emplace_back(std::nan(""), 5.0);
    frame.views[1].blobs_px.emplace_back(1e30, -1e30);
  }
  const auto removed = RemoveStaticBlobs(frames, 2);
  EXPECT_EQ(removed[0], 20);  // the strobe still goes
  EXPECT_EQ(removed[1], 0);
  for (const BlobFrame& frame : frames) EXPECT_EQ(frame.views[1].blobs_px.size(), 3u);
}

}  // namespace
}  // namespace mocap::calib
