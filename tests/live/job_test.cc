#include "mocap/live/job.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace mocap::live {
namespace {

namespace fs = std::filesystem;

bool WaitUntilDone(const Job& job) {
  // Counted in polls, not seconds: a busy machine only makes it slower.
  for (int i = 0; i < 6000 && job.running(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return !job.running();
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(JobTest, KeepsStdoutProgressAndExitStatus) {
  const fs::path dir = fs::path(::testing::TempDir()) / "job_test";
  fs::create_directories(dir);
  auto job = Job::Start({"/bin/sh", "-c",
                         "echo '{\"a\":1}'; echo 'round 1/4' >&2; "
                         "printf 'round 3/4\\r' >&2; echo done >&2; exit 3"},
                        dir / "out.json", dir / "out.log");
  ASSERT_TRUE(job.ok()) << job.status();
  ASSERT_TRUE(WaitUntilDone(**job));
  EXPECT_EQ((*job)->exit_status(), 3);
  EXPECT_EQ((*job)->last_line(), "done");
  EXPECT_EQ(ReadAll(dir / "out.json"), "{\"a\":1}\n");
  EXPECT_NE(ReadAll(dir / "out.log").find("round 3/4"), std::string::npos);
  EXPECT_NE((*job)->log_tail().find("round 1/4"), std::string::npos);
}

TEST(JobTest, KilledWhenDestroyedAndMissingProgramFails) {
  const fs::path dir = fs::path(::testing::TempDir()) / "job_test_kill";
  fs::create_directories(dir);
  {
    auto job = Job::Start({"/bin/sleep", "600"}, dir / "o", dir / "l");
    ASSERT_TRUE(job.ok());
    EXPECT_TRUE((*job)->running());
  }  // would hang for 10 minutes if the destructor did not kill it
  auto missing = Job::Start({"/no/such/program"}, dir / "o", dir / "l");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("/no/such/program"), std::string::npos);
}

TEST(JobTest, ProgressFraction) {
  EXPECT_DOUBLE_EQ(ProgressFraction("round 2/4: 30 iterations"), 0.5);
  EXPECT_DOUBLE_EQ(ProgressFraction("frame 10 / 10"), 1.0);
  EXPECT_DOUBLE_EQ(ProgressFraction("7/0"), -1.0);
  EXPECT_DOUBLE_EQ(ProgressFraction("no ratio here"), -1.0);
  EXPECT_DOUBLE_EQ(ProgressFraction("9/3"), 1.0);                         // clamped
  EXPECT_DOUBLE_EQ(ProgressFraction(std::string(400, '9') + "/1"), 1.0);  // no overflow throw
}

}  // namespace
}  // namespace mocap::live
