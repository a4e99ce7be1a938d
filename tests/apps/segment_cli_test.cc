// Runs `mocap segment` as a user would, on the real CMU calisthenics files.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mocap/testing/cli.h"
#include "mocap/testing/shared_data.h"

namespace {

using mocap::testing::CommandResult;
using mocap::testing::Mocap;
using mocap::testing::TempDir;

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

// with_stderr = false: stdout only (for JSON).
CommandResult Mocap(const std::string& args, bool with_stderr) {
  CommandResult run = mocap::testing::Mocap(args);
  if (!with_stderr) run.output = run.stdout_text;
  return run;
}

std::string Quoted(const fs::path& p) { return "'" + p.string() + "'"; }

TEST(SegmentCliTest, HelpNamesTheOptions) {
  const CommandResult run = Mocap("segment --help");
  EXPECT_EQ(run.exit_code, 0);
  for (const char* option : {"--part", "--frame", "--literal", "--tolerance", "--smooth",
                             "--variance", "--json", "left_wrist"}) {
    EXPECT_THAT(run.output, HasSubstr(option));
  }
}

TEST(SegmentCliTest, JsonOnTheLeftWrist) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(amc, "cmu_calisthenics/13_29.amc");
  const std::string input = Quoted(amc) + " --skeleton " + Quoted(asf);
  const CommandResult run = Mocap("segment " + input + " --part left_wrist --json", false);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto j = nlohmann::json::parse(run.output);
  EXPECT_EQ(j["part"], "left_wrist");
  EXPECT_EQ(j["segment"], "lwrist");
  EXPECT_EQ(j["frame"], "root");
  EXPECT_EQ(j["frames"], 4592);
  EXPECT_DOUBLE_EQ(j["frame_rate_hz"].get<double>(), 120.0);
  const auto breakpoints = j["breakpoints"].get<std::vector<int>>();
  ASSERT_GE(breakpoints.size(), 2u);
  EXPECT_EQ(breakpoints.front(), 0);
  EXPECT_EQ(breakpoints.back(), 4591);
  EXPECT_EQ(j["segments"].get<int>(), static_cast<int>(breakpoints.size()) - 1);
  // 41 measured with the defaults (segmentation.cc).
  EXPECT_GE(j["segments"].get<int>(), 19);
  EXPECT_LE(j["segments"].get<int>(), 96);
  EXPECT_GE(j["velocity_candidates"].get<int>(), j["after_variance_check"].get<int>());
  EXPECT_GE(j["after_variance_check"].get<int>(), static_cast<int>(breakpoints.size()));
  EXPECT_EQ(j["options"]["preset"], "default");
  EXPECT_EQ(j["options"]["spatial_match"], "nearest");

  // A raw segment name gives the same breakpoints, with no part.
  const CommandResult raw = Mocap("segment " + input + " --part lwrist --json", false);
  ASSERT_EQ(raw.exit_code, 0) << raw.output;
  const auto jr = nlohmann::json::parse(raw.output);
  EXPECT_TRUE(jr["part"].is_null());
  EXPECT_EQ(jr["breakpoints"], j["breakpoints"]);
}

TEST(SegmentCliTest, OverridesAndLiteral) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(amc, "cmu_calisthenics/13_30.amc");
  const std::string input = Quoted(amc) + " --skeleton " + Quoted(asf) + " --part right_knee";
  const CommandResult literal = Mocap("segment " + input + " --literal --json", false);
  ASSERT_EQ(literal.exit_code, 0) << literal.output;
  const auto jl = nlohmann::json::parse(literal.output);
  EXPECT_EQ(jl["options"]["preset"], "literal");
  EXPECT_EQ(jl["options"]["smoothing_window_frames"], 1);
  EXPECT_EQ(jl["options"]["spatial_match"], "exact");

  const CommandResult custom =
      Mocap("segment " + input +
                " --literal --smooth 5 --tolerance 0.2 --variance 0.002 --spatial-match nearest "
                "--frame parent --json",
            false);
  ASSERT_EQ(custom.exit_code, 0) << custom.output;
  const auto jc = nlohmann::json::parse(custom.output);
  EXPECT_EQ(jc["frame"], "parent");
  EXPECT_EQ(jc["options"]["smoothing_window_frames"], 5);
  EXPECT_DOUBLE_EQ(jc["options"]["zero_velocity_tolerance_m_per_s"].get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(jc["options"]["variance_threshold_m2"].get<double>(), 0.002);
  EXPECT_EQ(jc["options"]["spatial_match"], "nearest");
  EXPECT_LT(jc["velocity_candidates"].get<int>(), jl["velocity_candidates"].get<int>());
}

TEST(SegmentCliTest, TextOutput) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(amc, "cmu_calisthenics/13_30.amc");
  const CommandResult run =
      Mocap("segment " + Quoted(amc) + " --skeleton " + Quoted(asf) + " --part left_elbow");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("left_elbow (segment lradius, root frame): 2465 frames"));
  EXPECT_THAT(run.output, HasSubstr("breakpoints: 0 "));
  EXPECT_THAT(run.output, HasSubstr(" 2464\n"));
}

TEST(SegmentCliTest, ErrorsAreClear) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(amc, "cmu_calisthenics/13_30.amc");
  const std::string input = Quoted(amc) + " --skeleton " + Quoted(asf);

  const CommandResult unknown = Mocap("segment " + input + " --part left_pinky");
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_THAT(unknown.output, HasSubstr("mocap: error:"));
  EXPECT_THAT(unknown.output, HasSubstr("left_pinky"));
  EXPECT_THAT(unknown.output, HasSubstr("left_wrist, left_hip"));

  const CommandResult even = Mocap("segment " + input + " --part left_wrist --smooth 4");
  EXPECT_EQ(even.exit_code, 1);
  EXPECT_THAT(even.output, HasSubstr("smoothing_window_frames must be odd"));

  const CommandResult negative = Mocap("segment " + input + " --part left_wrist --variance -1");
  EXPECT_EQ(negative.exit_code, 1);
  EXPECT_THAT(negative.output, HasSubstr("variance_threshold_m2"));

  const CommandResult no_skeleton = Mocap("segment " + Quoted(amc) + " --part left_wrist");
  EXPECT_EQ(no_skeleton.exit_code, 1);
  EXPECT_THAT(no_skeleton.output, HasSubstr("--skeleton"));

  const CommandResult skeleton_only = Mocap("segment " + Quoted(asf) + " --part left_wrist");
  EXPECT_EQ(skeleton_only.exit_code, 1);
  EXPECT_THAT(skeleton_only.output, HasSubstr("0 frames"));

  const CommandResult no_part = Mocap("segment " + input);
  EXPECT_NE(no_part.exit_code, 0);
  EXPECT_THAT(no_part.output, HasSubstr("--part"));
}

// A missing sample (a gap in an HTR file) is reported with its frame.
TEST(SegmentCliTest, MissingSampleNamesTheFrame) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(amc, "cmu_calisthenics/13_30.amc");
  const fs::path dir = TempDir();
  const fs::path htr = dir / "gap.htr";
  const CommandResult convert =
      Mocap("convert " + Quoted(amc) + " --skeleton " + Quoted(asf) + " " + Quoted(htr));
  ASSERT_EQ(convert.exit_code, 0) << convert.output;
  // Mark the root's sample on HTR frame 10 (1-based, so frame index 9)
  // missing, as Motion Analysis does (9999999); every joint then lacks its
  // body-frame position there.
  std::ifstream in(htr);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  in.close();
  bool in_root = false;
  bool replaced = false;
  for (std::string& line : lines) {
    if (line.rfind("[", 0) == 0) in_root = line == "[root]";
    if (in_root && !replaced && line.rfind("10\t", 0) == 0) {
      line = "10";
      for (int i = 0; i < 7; ++i) line += "\t9999999";
      replaced = true;
    }
  }
  ASSERT_TRUE(replaced) << "no [root] section with a frame 10 line in " << htr;
  std::ofstream out(htr);
  for (const std::string& line : lines) out << line << '\n';
  out.close();

  const CommandResult run = Mocap("segment " + Quoted(htr) + " --part left_wrist");
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.output, HasSubstr("no position at frame 9 "));
  EXPECT_THAT(run.output, Not(HasSubstr("breakpoints:")));
  fs::remove_all(dir);
}

}  // namespace
