#include "mocap/live/coverage.h"

#include <gtest/gtest.h>

#include <limits>
#include <vector>

namespace mocap::live {
namespace {

TEST(CoverageGridTest, CountsOnlyFramesWithEveryWandMarker) {
  CoverageGrid grid({{640, 480}, {320, 240}}, 3);
  const std::vector<Eigen::Vector2d> three = {{0, 0}, {639, 479}, {320, 240}};
  const std::vector<Eigen::Vector2d> two = {{0, 0}, {10, 10}};
  grid.Add(0, three);
  grid.Add(0, two);  // a marker hidden: not a sample
  grid.Add(1, three);
  EXPECT_EQ(grid.samples(0), 1);
  EXPECT_EQ(grid.samples(1), 1);
  const auto cells = grid.cells(0);
  EXPECT_EQ(cells[0], 1);          // top-left
  EXPECT_EQ(cells[63], 1);         // bottom-right
  EXPECT_EQ(cells[4 * 8 + 4], 1);  // the centre falls in cell (4, 4)
  EXPECT_DOUBLE_EQ(grid.filled_fraction(0), 3.0 / 64);
  // Camera 1 is smaller: (639, 479) is beyond it and clamps to the corner.
  EXPECT_EQ(grid.cells(1)[63], 2);
}

TEST(CoverageGridTest, WildCentroidsClampAndResetClears) {
  CoverageGrid grid({{640, 480}}, 2);
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<Eigen::Vector2d> wild = {{-1e300, 1e300}, {inf, 5}};
  grid.Add(0, wild);
  EXPECT_EQ(grid.samples(0), 1);
  EXPECT_EQ(grid.cells(0)[7 * 8 + 0], 1);  // bottom-left; the infinite one is skipped
  grid.Add(5, wild);                       // no such camera: ignored
  grid.Reset();
  EXPECT_EQ(grid.samples(0), 0);
  EXPECT_DOUBLE_EQ(grid.filled_fraction(0), 0.0);
}

}  // namespace
}  // namespace mocap::live
