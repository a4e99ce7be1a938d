#include "mocap/reconstruct/marker_trajectories.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mocap::reconstruct {
namespace {

TEST(NeverPresentMarkersTest, NamesTheMarkersMissingInEveryFrame) {
  MarkerTrajectories trajectories = MakeEmptyTrajectories({"A", "B", "C", "D"}, 100.0, 3);
  trajectories.At(2, 1) = Eigen::Vector3d(0.0, 0.0, 1.0);  // B seen in the last frame only
  trajectories.At(0, 3) = Eigen::Vector3d(1.0, 0.0, 1.0);  // D in the first
  EXPECT_THAT(NeverPresentMarkers(trajectories), ::testing::ElementsAre("A", "C"));
  EXPECT_TRUE(NeverPresentMarkers(MakeEmptyTrajectories({}, 100.0, 3)).empty());
  EXPECT_THAT(NeverPresentMarkers(MakeEmptyTrajectories({"A"}, 100.0, 0)),
              ::testing::ElementsAre("A"));
}

}  // namespace
}  // namespace mocap::reconstruct
