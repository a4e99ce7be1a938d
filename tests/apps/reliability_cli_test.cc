// The command line against hostile and damaged input, as issue 15 found it:
// JSON that aborted on bytes that are not UTF-8, outputs that destroyed
// inputs, exit statuses that were CLI11's, a FIFO that blocked, raw control
// bytes on the terminal, damaged takes read without a word. Every input is
// made here, small.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "mocap/testing/cli.h"

namespace {

namespace fs = std::filesystem;
using mocap::testing::CommandResult;
using mocap::testing::Mocap;
using mocap::testing::ShellQuote;
using ::testing::HasSubstr;
using ::testing::Not;

void Write(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}
std::string Read(const fs::path& path) { return mocap::testing::ReadFileText(path); }

// A two-joint BVH of `frames` frames; `joint` names the second joint.
std::string Bvh(const std::string& joint, int frames) {
  std::string text =
      "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition "
      "Zrotation "
      "Xrotation Yrotation\n  JOINT " +
      joint +
      "\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Xrotation "
      "Yrotation\n    End Site\n    {\n      OFFSET 0 10 0\n    }\n  }\n}\nMOTION\nFrames: " +
      std::to_string(frames) + "\nFrame Time: 0.01\n";
  for (int f = 0; f < frames; ++f)
    text += std::to_string(f) + " 90 0 0 " + std::to_string(f % 90) + " 0 5 0 0\n";
  return text;
}

// A two-marker TRC; `name` names the first marker.
std::string Trc(const std::string& name) {
  return "PathFileType\t4\t(X/Y/Z)\tm.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOri"
         "gNumFrames\n"
         "100\t100\t2\t2\tmm\t100\t1\t2\n"
         "Frame#\tTime\t" +
         name +
         "\t\t\tRASI\t\t\n"
         "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
         "1\t0\t1\t2\t3\t4\t5\t6\n"
         "2\t0.01\t1\t2\t3\t4\t5\t6\n";
}

class ReliabilityCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        mocap::testing::ScratchDir(std::string("mocap_reliability_") +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  int PartialFiles() {
    int n = 0;
    for (const auto& entry : fs::recursive_directory_iterator(dir_)) {
      n += entry.path().string().find(".partial") != std::string::npos;
    }
    return n;
  }
  fs::path dir_;
};

// ------------------------------------------------------------------ JSON

TEST_F(ReliabilityCli, JsonOfNamesThatAreNotUtf8IsValidAndSaysSo) {
  // A Latin-1 file name and joint name (nlohmann's dump threw: exit 134).
  const fs::path bvh = dir_ / "w\xe9.bvh";
  Write(bvh, Bvh("J\xf6int", 3));
  CommandResult run = Mocap("info " + ShellQuote(bvh) + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  nlohmann::json j = nlohmann::json::parse(run.stdout_text);
  EXPECT_THAT(j.dump(), HasSubstr("w\\\\xe9.bvh"));
  EXPECT_THAT(run.stderr_text, HasSubstr("not UTF-8"));

  const fs::path trc = dir_ / "markers.trc";
  Write(trc, Trc("M\xe9t"));
  run = Mocap("info " + ShellQuote(trc) + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  j = nlohmann::json::parse(run.stdout_text);
  EXPECT_EQ(j.at("marker_names").at(0), "M\\xe9t");
  EXPECT_EQ(j.at("marker_names").at(1), "RASI");

  // Converting keeps the summary valid too.
  run = Mocap("convert " + ShellQuote(bvh) + " " + ShellQuote(dir_ / "out.htr") + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_FALSE(nlohmann::json::parse(run.stdout_text, nullptr, false).is_discarded());
}

// -------------------------------------------------------------- outputs

TEST_F(ReliabilityCli, AnOutputIsNeverAnInput) {
  const fs::path bvh = dir_ / "s.bvh";
  const std::string motion = Bvh("Spine", 3);
  Write(bvh, motion);
  // Same path (the wrong extension as well), and through a symlink.
  CommandResult run = Mocap("positions " + ShellQuote(bvh) + " -o " + ShellQuote(bvh));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  fs::create_symlink(bvh, dir_ / "s.csv");
  run = Mocap("positions " + ShellQuote(bvh) + " -o " + ShellQuote(dir_ / "s.csv"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.stderr_text, HasSubstr("is an input of this command"));
  EXPECT_EQ(Read(bvh), motion);

  const fs::path trc = dir_ / "m.trc";
  Write(trc, Trc("LASI"));
  run = Mocap("convert " + ShellQuote(trc) + " " + ShellQuote(trc));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_EQ(Read(trc), Trc("LASI"));
}

TEST_F(ReliabilityCli, ATakesFilesAreNeverWrittenOver) {
  // The output checks come before anything of the take is read, so a
  // stand-in take is enough.
  const fs::path take = dir_ / "T";
  fs::create_directories(take);
  Write(take / "detections.bin", "MOCAPDET only copy of the capture");
  Write(take / "rig.yaml", "rig");
  Write(take / "session.txt", "session");
  Write(take / "markerset.yaml", "set");
  Write(take / "old.c3d", "earlier result");
  const std::string base = "reconstruct --take " + ShellQuote(take) + " --no-skeleton ";
  for (const std::string& option :
       {"--c3d " + ShellQuote(take / "detections.bin"), "--trc " + ShellQuote(take / "rig.yaml"),
        "-o " + ShellQuote(take / "session.txt"), "--c3d " + ShellQuote(take / "old.c3d")}) {
    SCOPED_TRACE(option);
    const CommandResult run = Mocap(base + option);
    EXPECT_EQ(run.exit_code, 1) << run.output;
    EXPECT_THAT(run.stderr_text, HasSubstr("error"));
  }
  EXPECT_EQ(Read(take / "detections.bin"), "MOCAPDET only copy of the capture");
  EXPECT_EQ(Read(take / "rig.yaml"), "rig");
  EXPECT_EQ(Read(take / "session.txt"), "session");
  EXPECT_EQ(Read(take / "old.c3d"), "earlier result");
  EXPECT_THAT(Mocap(base + "--c3d " + ShellQuote(take / "detections.bin")).stderr_text,
              HasSubstr("expected a file ending in .c3d"));
}

TEST_F(ReliabilityCli, OutputsGoThroughSymlinksAndNeverReplaceOtherFiles) {
  const fs::path bvh = dir_ / "s.bvh";
  Write(bvh, Bvh("Spine", 3));
  fs::create_directories(dir_ / "real");
  Write(dir_ / "real" / "p.csv", "old");
  fs::create_symlink(fs::path("real") / "p.csv", dir_ / "p.csv");
  CommandResult run = Mocap("positions " + ShellQuote(bvh) + " -o " + ShellQuote(dir_ / "p.csv"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(fs::is_symlink(dir_ / "p.csv"));
  EXPECT_THAT(Read(dir_ / "real" / "p.csv"), HasSubstr("frame,time_s"));

  const fs::path fifo = dir_ / "f.csv";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  run = Mocap("positions " + ShellQuote(bvh) + " -o " + ShellQuote(fifo));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.stderr_text, HasSubstr("is a FIFO"));
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_EQ(PartialFiles(), 0);
}

// A full disk, as the file-size limit of a shell stands in for it: the
// reason is named (not "write failed" of X.partial) and nothing is left.
TEST_F(ReliabilityCli, AFailedWriteNamesTheReasonAndLeavesNothing) {
  const fs::path bvh = dir_ / "long.bvh";
  Write(bvh, Bvh("Spine", 3000));  // about 200 kB of positions
  const fs::path script = dir_ / "limited.sh";
  Write(script, "#!/bin/sh\ntrap '' XFSZ\nulimit -f 32\nexec \"$@\"\n");
  fs::permissions(script, fs::perms::owner_all);
  const CommandResult run = mocap::testing::RunCommand(
      ShellQuote(script), mocap::testing::MocapBinary() + " positions " + ShellQuote(bvh) + " -o " +
                              ShellQuote(dir_ / "p.csv"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.stderr_text, HasSubstr("File too large"));
  EXPECT_THAT(run.stderr_text, HasSubstr("p.csv"));
  EXPECT_THAT(run.stderr_text, Not(HasSubstr(".partial")));
  EXPECT_FALSE(fs::exists(dir_ / "p.csv"));
  EXPECT_EQ(PartialFiles(), 0);
}

// ---------------------------------------------------- statuses, messages

TEST_F(ReliabilityCli, ExitStatusIsZeroOneOrTwo) {
  fs::create_directories(dir_ / "folder.bvh");
  EXPECT_EQ(Mocap("info " + ShellQuote(dir_ / "missing.bvh")).exit_code, 1);  // was 105
  EXPECT_EQ(Mocap("info " + ShellQuote(dir_ / "folder.bvh")).exit_code, 1);
  EXPECT_EQ(Mocap("info").exit_code, 2);  // missing argument (was 106)
  Write(dir_ / "s.bvh", Bvh("Spine", 3));
  const std::string bvh = ShellQuote(dir_ / "s.bvh");
  EXPECT_EQ(Mocap("info " + bvh + " b c").exit_code, 2);  // extras (was 109)
  EXPECT_EQ(Mocap("info --no-such-option " + bvh).exit_code, 2);
  EXPECT_EQ(Mocap("info " + bvh + " --amc-rate fast").exit_code, 2);  // malformed value
  EXPECT_EQ(Mocap("--help").exit_code, 0);
  EXPECT_EQ(Mocap("--version").exit_code, 0);
  Write(dir_ / "bad.bvh", "HIERARCHY\nROOT\n");
  EXPECT_EQ(Mocap("info " + ShellQuote(dir_ / "bad.bvh")).exit_code, 1);
}

TEST_F(ReliabilityCli, AnUnknownVerbNamesTheNearestOne) {
  CommandResult run = Mocap("simulat --out x");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.stderr_text, HasSubstr("unknown command 'simulat'; did you mean 'simulate'?"));
  run = Mocap("calibrate wnd --take x -o y.yaml");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.stderr_text, HasSubstr("did you mean 'wand'?"));
  run = Mocap("zzzzzzzz");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.stderr_text, HasSubstr("unknown command"));
  EXPECT_THAT(run.stderr_text, Not(HasSubstr("did you mean")));
}

TEST_F(ReliabilityCli, AFifoIsRefusedAtOnce) {
  const fs::path fifo = dir_ / "pipe.bvh";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // `timeout` turns the old hang into exit 124 instead of a stuck suite.
  const CommandResult run = mocap::testing::RunCommand(
      "timeout 120 " + mocap::testing::MocapBinary(), "info " + ShellQuote(fifo));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.stderr_text, HasSubstr("FIFO"));
}

TEST_F(ReliabilityCli, ControlBytesAreNeverPrintedRaw) {
  // A file name with ESC, BEL and a newline: its message is escaped.
  const CommandResult run = Mocap("info " + ShellQuote(dir_ / "a\x1b[2J\a\nb.bvh"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.stderr_text, Not(HasSubstr("\x1b")));
  EXPECT_THAT(run.stderr_text, Not(HasSubstr("\a")));
  EXPECT_THAT(run.stderr_text, HasSubstr("a\\x1b[2J\\x07\\x0ab.bvh"));
  // A marker name with ESC in a warning or error of a TRC.
  const fs::path trc = dir_ / "esc.trc";
  Write(trc, Trc("L\x1b]0;owned\aASI") + "3\t0.02\t1\t2\n");
  const CommandResult info = Mocap("info " + ShellQuote(trc));
  EXPECT_THAT(info.stderr_text, Not(HasSubstr("\x1b")));
}

// ------------------------------------------------------------ takes

TEST_F(ReliabilityCli, DamageInARecordingIsReported) {
  const fs::path take = dir_ / "take";
  CommandResult run =
      Mocap("capture --default-rig --source sim --scene wand --duration 0.5 --fast --quiet --out " +
            ShellQuote(take));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const std::string calibrate =
      "calibrate wand --quiet --take " + ShellQuote(take) + " -o " + ShellQuote(dir_ / "rig.yaml");
  run = Mocap(calibrate);
  EXPECT_THAT(run.stderr_text, Not(HasSubstr("warning: "))) << run.output;

  // A flipped byte in the last chunk's payload.
  std::string bytes = Read(take / "detections.bin");
  ASSERT_GT(bytes.size(), 200u);
  bytes[bytes.size() - 40] = static_cast<char>(bytes[bytes.size() - 40] ^ 0x5a);
  Write(take / "detections.bin", bytes);
  run = Mocap(calibrate);
  EXPECT_THAT(run.stderr_text, HasSubstr("warning: "));
  EXPECT_THAT(run.stderr_text, HasSubstr("damaged chunk(s) skipped")) << run.output;

  // A killed take: session.txt never got complete = true.
  std::string session = Read(take / "session.txt");
  const std::size_t at = session.find("complete = true");
  ASSERT_NE(at, std::string::npos) << session;
  session.replace(at, 15, "complete = false");
  Write(take / "session.txt", session);
  run = Mocap(calibrate);
  EXPECT_THAT(run.stderr_text, HasSubstr("never closed")) << run.output;
}

}  // namespace
