// The analysis commands end to end on the real CMU calisthenics: build a
// database on one sequence, index, recognise and search with the other.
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

#include "mocap/testing/cli.h"
#include "mocap/testing/shared_data.h"

namespace {

using mocap::testing::CommandResult;
using mocap::testing::Mocap;

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

class AnalysisCliTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = mocap::testing::TempDir(); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(AnalysisCliTest, BuildIndexRecognizeSearchReport) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(train, "cmu_calisthenics/13_29.amc");
  MOCAP_SHARED_DATA_OR_SKIP(train_labels, "cmu_calisthenics/13_29.labels.txt");
  MOCAP_SHARED_DATA_OR_SKIP(test, "cmu_calisthenics/13_30.amc");
  MOCAP_SHARED_DATA_OR_SKIP(test_labels, "cmu_calisthenics/13_30.labels.txt");
  MOCAP_SHARED_DATA_OR_SKIP(names, "cmu_calisthenics/BehaviorNames.txt");
  const fs::path db = dir_ / "motions.db";
  const std::string skeleton = " --skeleton " + Q(asf);

  const CommandResult build =
      Mocap("db build --db " + Q(db) + skeleton + " --labels " + Q(train_labels) +
            " --label-names " + Q(names) + " " + Q(train) + " --json");
  ASSERT_EQ(build.exit_code, 0) << build.output;
  const auto b = nlohmann::json::parse(build.stdout_text);
  EXPECT_EQ(b["motions"], 1);
  EXPECT_EQ(b["parts"].size(), 8u);
  EXPECT_THAT(b["references"].get<std::vector<std::string>>(), ::testing::Contains("JumpJack"));

  const CommandResult index = Mocap("index --db " + Q(db) + skeleton + " " + Q(test) + " --json");
  ASSERT_EQ(index.exit_code, 0) << index.output;
  const auto i = nlohmann::json::parse(index.stdout_text);
  ASSERT_EQ(i["parts"].size(), 8u);
  for (const auto& p : i["parts"]) {
    EXPECT_LE(p["unknown_after_repair"].get<int>(), p["unknown_before_repair"].get<int>());
    EXPECT_EQ(p["after"].size(), p["segments"].get<std::size_t>());
  }

  const CommandResult rec = Mocap("recognize --db " + Q(db) + skeleton + " " + Q(test) + " --json");
  ASSERT_EQ(rec.exit_code, 0) << rec.output;
  const auto r = nlohmann::json::parse(rec.stdout_text);
  int next = 0;
  for (const auto& interval : r["intervals"]) {
    EXPECT_EQ(interval["start_frame"].get<int>(), next);
    next = interval["end_frame"].get<int>() + 1;
  }
  EXPECT_EQ(next, 2465) << "intervals cover every frame in order";

  const CommandResult arms = Mocap("recognize --db " + Q(db) + skeleton + " " + Q(test) +
                                   " --parts left_wrist,right_wrist --method literal --json");
  ASSERT_EQ(arms.exit_code, 0) << arms.output;
  const CommandResult bad_part =
      Mocap("recognize --db " + Q(db) + skeleton + " " + Q(test) + " --parts left_tail");
  EXPECT_EQ(bad_part.exit_code, 1);
  EXPECT_THAT(bad_part.output, HasSubstr("left_tail"));

  const CommandResult search = Mocap("search --db " + Q(db) + skeleton + " " + Q(test) +
                                     " --start-frame 0 --end-frame 359 --top 3 --json");
  ASSERT_EQ(search.exit_code, 0) << search.output;
  const auto s = nlohmann::json::parse(search.stdout_text);
  EXPECT_EQ(s["hits"].size(), 3u);

  const fs::path report = dir_ / "report";
  const CommandResult paper =
      Mocap("report paper --db " + Q(db) + skeleton + " --test " + Q(test) + " --test-labels " +
            Q(test_labels) + " --label-names " + Q(names) + " -o " + Q(report) + " --json");
  ASSERT_EQ(paper.exit_code, 0) << paper.output;
  const auto p = nlohmann::json::parse(paper.stdout_text);
  EXPECT_EQ(p["table1"].size(), 8u);
  EXPECT_EQ(p["table2"].size(), 8u);
  EXPECT_TRUE(p["recognition"].contains("literal"));
  EXPECT_TRUE(fs::exists(report / "report.md"));
  EXPECT_GT(fs::file_size(report / "symbol_table.png"), 1000u);
  EXPECT_GT(fs::file_size(report / "segmented_trajectory.png"), 1000u);
}

TEST_F(AnalysisCliTest, BadDatabaseAndLabelsLeaveTheDatabaseUnchanged) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(train, "cmu_calisthenics/13_30.amc");
  MOCAP_SHARED_DATA_OR_SKIP(labels, "cmu_calisthenics/13_29.labels.txt");
  MOCAP_SHARED_DATA_OR_SKIP(names, "cmu_calisthenics/BehaviorNames.txt");
  const fs::path db = dir_ / "motions.db";
  // 13_29's labels do not cover 13_30: refused, and no database is written.
  const CommandResult wrong =
      Mocap("db build --db " + Q(db) + " --skeleton " + Q(asf) + " --labels " + Q(labels) +
            " --label-names " + Q(names) + " " + Q(train));
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_THAT(wrong.output, HasSubstr("13_29.labels.txt"));
  EXPECT_FALSE(fs::exists(db));

  const fs::path text = dir_ / "notes.db";
  std::ofstream(text) << "hello, this is not an SQLite database but a text file of some length\n";
  const CommandResult not_db =
      Mocap("index --db " + Q(text) + " --skeleton " + Q(asf) + " " + Q(train));
  EXPECT_EQ(not_db.exit_code, 1);
  EXPECT_THAT(not_db.output, HasSubstr("notes.db"));
  const CommandResult absent =
      Mocap("recognize --db " + Q(dir_ / "absent.db") + " --skeleton " + Q(asf) + " " + Q(train));
  EXPECT_EQ(absent.exit_code, 1);
  EXPECT_THAT(absent.output, HasSubstr("db build"));
}

}  // namespace
