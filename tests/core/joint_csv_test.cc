#include "mocap/core/joint_csv.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <limits>
#include <string>

#include "mocap/core/text.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

JointTrajectories TwoJoints() {
  JointTrajectories t;
  t.frame_rate_hz = 3.0;
  t.joint_names = {"hip", "knee"};
  t.positions_m.resize(2, 6);
  t.positions_m << 0.1, 0.2, 0.3, 1.0 / 3.0, -2.0, 1e-10,  //
      0.4, 0.5, 0.6, std::numeric_limits<double>::quiet_NaN(), 7, 8;
  return t;
}

TEST(JointCsvTest, HeaderTimesAndPositionsWithEmptyCellsWhereMissing) {
  EXPECT_EQ(FormatJointTrajectoriesCsv(TwoJoints()),
            "frame,time_s,hip_x,hip_y,hip_z,knee_x,knee_y,knee_z\n"
            "0,0.000000,0.1,0.2,0.3,0.333333333,-2,1e-10\n"
            "1,0.333333,0.4,0.5,0.6,,7,8\n");
}

TEST(JointCsvTest, WritesTheSameTextToAFileAndFailsOnAMissingFolder) {
  const fs::path dir = fs::temp_directory_path() / ("joint_csv_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const JointTrajectories t = TwoJoints();
  ASSERT_TRUE(WriteJointTrajectoriesCsv(t, dir / "p.csv").ok());
  auto text = text::ReadFileBytes(dir / "p.csv");
  ASSERT_TRUE(text.ok()) << text.status();
  EXPECT_EQ(*text, FormatJointTrajectoriesCsv(t));
  EXPECT_FALSE(WriteJointTrajectoriesCsv(t, dir / "absent" / "p.csv").ok());
  EXPECT_FALSE(fs::exists(dir / "absent"));
  fs::remove_all(dir);
}

TEST(JointCsvTest, LongTakesAreWrittenWhole) {
  // Over the 1 MiB piece size: the pieces join without loss.
  JointTrajectories t;
  t.frame_rate_hz = 120.0;
  t.joint_names = {"a", "b", "c", "d"};
  t.positions_m = Eigen::MatrixXd::Constant(20000, 12, 0.123456789);
  const std::string text = FormatJointTrajectoriesCsv(t);
  EXPECT_GT(text.size(), 2u << 20);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 20001);
}

}  // namespace
}  // namespace mocap
