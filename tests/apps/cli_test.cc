// Runs the `mocap` binary as a user would, on the real sample files.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/wait.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "mocap/testing/command.h"
#include <nlohmann/json.hpp>

#include "mocap/testing/shared_data.h"

namespace {

using mocap::testing::CommandResult;

namespace fs = std::filesystem;
using ::testing::HasSubstr;

CommandResult Mocap(const std::string& args) {
  return mocap::testing::RunCommand(MOCAP_BINARY, args);
}

std::string Quoted(const fs::path& p) { return "'" + p.string() + "'"; }

fs::path TempDir() {
  const fs::path dir = fs::temp_directory_path() / ("mocap_cli_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  return dir;
}

TEST(CliTest, HelpListsCommands) {
  const CommandResult run = Mocap("--help");
  EXPECT_EQ(run.exit_code, 0);
  for (const char* cmd : {"info", "convert", "positions"}) EXPECT_THAT(run.output, HasSubstr(cmd));
  for (const char* cmd : {"info", "convert", "positions"}) {
    EXPECT_EQ(Mocap(std::string(cmd) + " --help").exit_code, 0) << cmd;
  }
}

struct Sample {
  const char* file;
  const char* skeleton;  // or nullptr
  const char* format;
  int frames;
  double rate_hz;
};

TEST(CliTest, InfoAndConvertWorkOnEverySampleFile) {
  const Sample samples[] = {
      {"htr/animal3D_egnaro_skel_anim.htr", nullptr, "HTR", 81, 24.0},
      {"cmu_bvh/131_01.bvh", nullptr, "BVH", 994, 120.0},
      {"cmu_calisthenics/13_29.amc", "cmu_calisthenics/13.asf", "ASF/AMC", 4592, 120.0},
      {"cmu_calisthenics/13_30.amc", "cmu_calisthenics/13.asf", "ASF/AMC", 2465, 120.0},
      {"cmu_calisthenics/13.asf", nullptr, "ASF/AMC", 0, 120.0},
  };
  const fs::path dir = TempDir();
  for (const Sample& s : samples) {
    MOCAP_SHARED_DATA_OR_SKIP(path, s.file);
    std::string input = Quoted(path);
    if (s.skeleton != nullptr) {
      MOCAP_SHARED_DATA_OR_SKIP(skeleton, s.skeleton);
      input += " --skeleton " + Quoted(skeleton);
    }
    const CommandResult info = Mocap("info " + input + " --json");
    ASSERT_EQ(info.exit_code, 0) << info.output;
    const auto j = nlohmann::json::parse(info.output);
    EXPECT_EQ(j["format"], s.format) << s.file;
    EXPECT_EQ(j["frames"], s.frames) << s.file;
    EXPECT_NEAR(j["frame_rate_hz"].get<double>(), s.rate_hz, 1e-9) << s.file;
    EXPECT_GT(j["segments"].get<int>(), 20) << s.file;

    const CommandResult text = Mocap("info " + input);
    EXPECT_EQ(text.exit_code, 0) << text.output;
    EXPECT_THAT(text.output, HasSubstr(s.format));

    const fs::path out = dir / (fs::path(s.file).stem().string() + ".htr");
    const CommandResult convert = Mocap("convert " + input + " " + Quoted(out));
    ASSERT_EQ(convert.exit_code, 0) << convert.output;
    const CommandResult back = Mocap("info " + Quoted(out) + " --json");
    ASSERT_EQ(back.exit_code, 0) << back.output;
    const auto jb = nlohmann::json::parse(back.output);
    EXPECT_EQ(jb["format"], "HTR");
    EXPECT_EQ(jb["frames"], s.frames);
    EXPECT_EQ(jb["segments"], j["segments"]);
  }
  fs::remove_all(dir);
}

TEST(CliTest, PositionsWritesMetresPerJoint) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(amc, "cmu_calisthenics/13_30.amc");
  const fs::path dir = TempDir();
  const fs::path csv = dir / "positions.csv";
  const CommandResult run = Mocap("positions " + Quoted(amc) + " --skeleton " + Quoted(asf) +
                                  " --frame root -o " + Quoted(csv) + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto summary = nlohmann::json::parse(run.output);
  EXPECT_EQ(summary["frames"], 2465);
  EXPECT_EQ(summary["unit"], "m");
  std::ifstream in(csv);
  std::string header, first;
  std::getline(in, header);
  std::getline(in, first);
  EXPECT_EQ(header.rfind("frame,time_s,root_x,root_y,root_z,", 0), 0u) << header;
  EXPECT_THAT(header, HasSubstr("lwrist_x,lwrist_y,lwrist_z"));
  // Root frame: the root sits at the origin.
  EXPECT_EQ(first.rfind("0,0.000000,0,0,0,", 0), 0u) << first.substr(0, 60);
  int rows = 1;
  for (std::string line; std::getline(in, line);) ++rows;
  EXPECT_EQ(rows, 2465);
  fs::remove_all(dir);
}

TEST(CliTest, AmcRateOverridesTheAssumedRate) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(amc, "cmu_calisthenics/13_30.amc");
  const CommandResult run =
      Mocap("info " + Quoted(amc) + " --skeleton " + Quoted(asf) + " --amc-rate 60 --json");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto j = nlohmann::json::parse(run.output);
  EXPECT_DOUBLE_EQ(j["frame_rate_hz"].get<double>(), 60.0);
  EXPECT_TRUE(j["warnings"].empty()) << j["warnings"];
}

TEST(CliTest, BadInputGivesClearErrors) {
  const fs::path dir = TempDir();
  const CommandResult missing = Mocap("info /nonexistent/file.htr");
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_THAT(missing.output, HasSubstr("/nonexistent/file.htr"));

  const fs::path bad = dir / "bad.htr";
  std::ofstream(bad) << "[Header]\nNumFrames lots\n";
  const CommandResult malformed = Mocap("info " + Quoted(bad));
  EXPECT_EQ(malformed.exit_code, 1);
  EXPECT_THAT(malformed.output, HasSubstr("bad.htr:2:"));
  EXPECT_THAT(malformed.output, HasSubstr("'lots'"));

  const fs::path amc = dir / "walk.amc";
  std::ofstream(amc) << ":FULLY-SPECIFIED\n:DEGREES\n";
  const CommandResult no_skeleton = Mocap("info " + Quoted(amc));
  EXPECT_EQ(no_skeleton.exit_code, 1);
  EXPECT_THAT(no_skeleton.output, HasSubstr("--skeleton"));

  const CommandResult wrong_ext = Mocap("convert " + Quoted(bad) + " " + Quoted(dir / "x.csv"));
  EXPECT_EQ(wrong_ext.exit_code, 1);
  EXPECT_THAT(wrong_ext.output, HasSubstr(".htr"));

  const CommandResult rate_on_htr = Mocap("info " + Quoted(bad) + " --amc-rate 60");
  EXPECT_EQ(rate_on_htr.exit_code, 1);
  EXPECT_THAT(rate_on_htr.output, HasSubstr("--amc-rate"));

  const CommandResult unknown = Mocap("info " + Quoted(bad) + " --frobnicate");
  EXPECT_NE(unknown.exit_code, 0);
  fs::remove_all(dir);
}

}  // namespace
