// Runs the `mocap` binary as a user would, on the real sample files.
#include "mocap/testing/cli.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "mocap/testing/shared_data.h"

namespace {

using mocap::testing::CommandResult;
using mocap::testing::Mocap;
using mocap::testing::TempDir;

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string Quoted(const fs::path& p) { return "'" + p.string() + "'"; }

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

// ---- marker files (TRC, C3D)

TEST(CliTest, InfoOnMarkerFiles) {
  MOCAP_SHARED_DATA_OR_SKIP(c3d, "opensim/walking2.c3d");
  const CommandResult info = Mocap("info " + Quoted(c3d) + " --json");
  ASSERT_EQ(info.exit_code, 0) << info.output;
  const auto j = nlohmann::json::parse(info.stdout_text);
  EXPECT_EQ(j["format"], "C3D");
  EXPECT_EQ(j["markers"], 44);
  EXPECT_EQ(j["frames"], 1249);
  EXPECT_DOUBLE_EQ(j["frame_rate_hz"].get<double>(), 250.0);
  EXPECT_EQ(j["length_unit"], "mm");
  EXPECT_EQ(j["up_axis"], "Z");
  EXPECT_EQ(j["processor"], "Intel");
  EXPECT_EQ(j["storage"], "float");
  EXPECT_EQ(j["analog_channels"], 12);
  EXPECT_EQ(j["marker_names"][0], "RTH1");
  EXPECT_TRUE(j["warnings"].empty());

  MOCAP_SHARED_DATA_OR_SKIP(trc, "opensim/walk_free_01.trc");
  const CommandResult text = Mocap("info " + Quoted(trc));
  ASSERT_EQ(text.exit_code, 0) << text.output;
  EXPECT_THAT(text.stdout_text, HasSubstr("TRC"));
  EXPECT_THAT(text.stdout_text, HasSubstr("markers:       41"));
  EXPECT_THAT(text.stdout_text, HasSubstr("73 at 60 Hz"));
  EXPECT_THAT(text.stderr_text, HasSubstr("warning"));
  EXPECT_THAT(text.stderr_text, HasSubstr("NumFrames is 900"));
  const auto jt = nlohmann::json::parse(Mocap("info " + Quoted(trc) + " --json").stdout_text);
  EXPECT_EQ(jt["frames"], 73);
  EXPECT_EQ(jt["markers"], 41);
  EXPECT_EQ(jt["first_frame"], 185);
  EXPECT_EQ(jt["warnings"].size(), 1u);
}

TEST(CliTest, ConvertBetweenTrcAndC3d) {
  MOCAP_SHARED_DATA_OR_SKIP(c3d, "opensim/walking2.c3d");
  const fs::path dir = TempDir();
  const fs::path trc = dir / "walking2.trc";
  const CommandResult to_trc =
      Mocap("convert " + Quoted(c3d) + " " + Quoted(trc) + " --units m --json");
  ASSERT_EQ(to_trc.exit_code, 0) << to_trc.output;
  const auto summary = nlohmann::json::parse(to_trc.stdout_text);
  EXPECT_EQ(summary["output_format"], "TRC");
  EXPECT_EQ(summary["length_unit"], "m");
  EXPECT_EQ(summary["frames"], 1249);

  // TRC (in metres) -> C3D keeps metres without --units; -> C3D -> TRC in mm.
  const fs::path back = dir / "again.c3d";
  ASSERT_EQ(Mocap("convert " + Quoted(trc) + " " + Quoted(back)).exit_code, 0);
  const fs::path mm = dir / "again.trc";
  const CommandResult to_mm = Mocap("convert " + Quoted(back) + " " + Quoted(mm) + " --units mm");
  ASSERT_EQ(to_mm.exit_code, 0) << to_mm.output;
  EXPECT_THAT(to_mm.stdout_text, HasSubstr("44 markers, 1249 frames at 250 Hz, mm (C3D -> TRC)"));
  for (const fs::path& p : {trc, back, mm}) {
    const CommandResult info = Mocap("info " + Quoted(p) + " --json");
    ASSERT_EQ(info.exit_code, 0) << info.output;
    const auto j = nlohmann::json::parse(info.stdout_text);
    EXPECT_EQ(j["markers"], 44) << p;
    EXPECT_EQ(j["frames"], 1249) << p;
    EXPECT_DOUBLE_EQ(j["frame_rate_hz"].get<double>(), 250.0) << p;
    EXPECT_EQ(j["length_unit"], p == mm ? "mm" : "m") << p;
    EXPECT_NEAR(j["missing_fraction"].get<double>(), 1.0 - 27389.0 / 54956.0, 1e-12) << p;
  }
  // C3D -> C3D and TRC -> TRC.
  ASSERT_EQ(Mocap("convert " + Quoted(c3d) + " " + Quoted(dir / "copy.c3d")).exit_code, 0);
  ASSERT_EQ(Mocap("convert " + Quoted(mm) + " " + Quoted(dir / "copy.trc")).exit_code, 0);
  const std::string copy = mocap::testing::ReadFileText(dir / "copy.trc");
  const std::string original = mocap::testing::ReadFileText(mm);
  ASSERT_FALSE(copy.empty());
  // The same after line 1 (which names the file).
  EXPECT_EQ(copy.substr(copy.find('\n')), original.substr(original.find('\n')));
  fs::remove_all(dir);
}

TEST(CliTest, MarkerConversionErrors) {
  const fs::path dir = TempDir();
  const fs::path trc = dir / "m.trc";
  std::ofstream(trc) << "PathFileType\t4\t(X/Y/Z)\tm.trc\n"
                        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
                        "100\t100\t1\t1\tmm\n"
                        "Frame#\tTime\tA\t\t\n"
                        "\t\tX1\tY1\tZ1\n\n"
                        "1\t0\t1\t2\tthree\n";
  const CommandResult bad = Mocap("info " + Quoted(trc));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("m.trc:7: marker A Z: 'three' is not a number"));

  std::ofstream(trc) << "PathFileType\t4\t(X/Y/Z)\tm.trc\n"
                        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
                        "100\t100\t1\t1\tmm\n"
                        "Frame#\tTime\tA\t\t\n"
                        "\t\tX1\tY1\tZ1\n\n"
                        "1\t0\t1\t2\t3\n";
  const CommandResult to_htr = Mocap("convert " + Quoted(trc) + " " + Quoted(dir / "x.htr"));
  EXPECT_EQ(to_htr.exit_code, 1);
  EXPECT_THAT(to_htr.output, HasSubstr(".trc or .c3d"));
  const CommandResult inches =
      Mocap("convert " + Quoted(trc) + " " + Quoted(dir / "x.c3d") + " --units in");
  EXPECT_EQ(inches.exit_code, 1);
  EXPECT_THAT(inches.output, HasSubstr("mm, cm or m"));
  const CommandResult euler =
      Mocap("convert " + Quoted(trc) + " " + Quoted(dir / "x.c3d") + " --euler-order XYZ");
  EXPECT_EQ(euler.exit_code, 1);
  EXPECT_THAT(euler.output, HasSubstr("--euler-order"));
  const CommandResult skeleton = Mocap("info " + Quoted(trc) + " --skeleton " + Quoted(trc));
  EXPECT_EQ(skeleton.exit_code, 1);
  EXPECT_THAT(skeleton.output, HasSubstr("--skeleton"));

  const fs::path c3d = dir / "junk.c3d";
  std::ofstream(c3d) << std::string(600, 'j');
  const CommandResult junk = Mocap("info " + Quoted(c3d));
  EXPECT_EQ(junk.exit_code, 1);
  EXPECT_THAT(junk.output, HasSubstr("junk.c3d: byte 1: not a C3D file"));

  MOCAP_SHARED_DATA_OR_SKIP(htr, "htr/animal3D_egnaro_skel_anim.htr");
  const CommandResult motion = Mocap("convert " + Quoted(htr) + " " + Quoted(dir / "x.trc"));
  EXPECT_EQ(motion.exit_code, 1);
  EXPECT_THAT(motion.output, HasSubstr("is a motion"));
  fs::remove_all(dir);
}

}  // namespace
