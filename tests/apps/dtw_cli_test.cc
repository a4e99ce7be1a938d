// Runs `mocap dtw` as a user would, on small CSV files written here.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "mocap/testing/cli.h"

namespace {

using mocap::testing::CommandResult;
using mocap::testing::Mocap;

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class DtwCliTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = mocap::testing::TempDir(); }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes `content` to dir/name and returns the quoted path.
  std::string File(const std::string& name, const std::string& content) {
    const fs::path path = dir_ / name;
    std::ofstream(path) << content;
    return "'" + path.string() + "'";
  }

  fs::path dir_;
};

// dtw-python's published case (../shared/reference/dtw_reference_values.md).
TEST_F(DtwCliTest, PrintsThePublishedDistance) {
  const std::string a = File("a.csv", "1\n2\n3\n");
  const std::string b = File("b.csv", "2\n3\n4\n5\n6\n");
  const CommandResult run = Mocap("dtw " + a + " " + b);
  EXPECT_EQ(run.exit_code, 0) << run.output;
  EXPECT_EQ(run.output, "7\n");
}

TEST_F(DtwCliTest, ReadsHeadersSpacesAndCrLfAndPrintsFullPrecision) {
  // The reference table's 2D-AB case: EU 5.23606797749979 (= 3 + sqrt(5)).
  const std::string a = File("a.csv", "x,y\r\n0,0\r\n 1 , 2\r\n1,0\r\n1,0\r\n");
  const std::string b = File("b.csv", "0,1\n2,0\n\n0,0\n0,0\n");
  const CommandResult run = Mocap("dtw " + a + " " + b);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_EQ(run.output, "5.2360679774997898\n");
  EXPECT_NEAR(std::strtod(run.output.c_str(), nullptr), 5.23606797749979, 1e-12);
}

TEST_F(DtwCliTest, JsonReportsTheInputsAndOptions) {
  const std::string a = File("a.csv", "0,0,0\n1,0,0\n2,0,0\n");
  const std::string b = File("b.csv", "0,0,1\n1,0,1\n2,0,1\n3,0,1\n");
  const CommandResult run = Mocap("dtw " + a + " " + b + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto j = nlohmann::json::parse(run.output);
  EXPECT_EQ(j["a_points"], 3);
  EXPECT_EQ(j["b_points"], 4);
  EXPECT_EQ(j["dimensions"], 3);
  EXPECT_TRUE(j["band"].is_null());
  EXPECT_EQ(j["normalized"], false);
  const double plain = j["distance"].get<double>();
  EXPECT_GT(plain, 0.0);

  // Equal x and y, z off by 1 everywhere: the diagonal path costs 1 a point,
  // 2 with z weighted by 4; 3 points each, so / (3 + 3).
  const std::string c = File("c.csv", "0,0,1\n1,0,1\n2,0,1\n");
  const CommandResult normalized =
      Mocap("dtw " + a + " " + c + " --json --normalize --band 1 --weights 1,1,4");
  ASSERT_EQ(normalized.exit_code, 0) << normalized.output;
  const auto jn = nlohmann::json::parse(normalized.output);
  EXPECT_EQ(jn["band"], 1);
  EXPECT_EQ(jn["normalized"], true);
  EXPECT_NEAR(jn["distance"].get<double>(), 6.0 / 6.0, 1e-12);
  const CommandResult unweighted = Mocap("dtw " + a + " " + c);
  EXPECT_EQ(unweighted.output, "3\n");
}

TEST_F(DtwCliTest, BandThatAdmitsNoPathGivesInfinity) {
  const std::string a = File("a.csv", "0\n0\n0\n0\n0\n");
  const std::string b = File("b.csv", "0\n0\n");
  const CommandResult text = Mocap("dtw " + a + " " + b + " --band 2");
  EXPECT_EQ(text.exit_code, 0) << text.output;
  EXPECT_EQ(text.output, "inf\n");
  const CommandResult json = Mocap("dtw " + a + " " + b + " --band 2 --json");
  ASSERT_EQ(json.exit_code, 0) << json.output;
  EXPECT_TRUE(nlohmann::json::parse(json.output)["distance"].is_null());
}

TEST_F(DtwCliTest, BadInputNamesFileAndLine) {
  const std::string good = File("good.csv", "0,1\n2,0\n");
  struct Case {
    const char* name;
    const char* content;
    const char* message;
  };
  const Case cases[] = {
      {"word.csv", "0,1\n2,abc\n", "word.csv:2: column 2: 'abc' is not a number"},
      {"ragged.csv", "0,1\n2,0\n3\n", "ragged.csv:3: 1 column, expected 2 as on line 1"},
      {"empty.csv", "", "empty.csv: no points"},
      {"header_only.csv", "x,y\n", "header_only.csv: no points"},
      {"nan.csv", "0,1\nnan,0\n", "nan.csv:2: column 1: 'nan' is not a finite number"},
      {"inf.csv", "0,inf\n", "inf.csv:1: column 2: 'inf' is not a finite number"},
      {"blank_field.csv", "0,,1\n", "blank_field.csv:1: column 2: '' is not a number"},
  };
  for (const Case& c : cases) {
    const CommandResult run = Mocap("dtw " + File(c.name, c.content) + " " + good);
    EXPECT_EQ(run.exit_code, 1) << c.name << ": " << run.output;
    EXPECT_THAT(run.output, HasSubstr("mocap: error: ")) << c.name;
    EXPECT_THAT(run.output, HasSubstr(c.message)) << c.name;
  }

  const CommandResult missing = Mocap("dtw /nonexistent/a.csv " + good);
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("/nonexistent/a.csv"));

  const std::string one_dim = File("one.csv", "0\n1\n");
  const CommandResult dims = Mocap("dtw " + one_dim + " " + good);
  EXPECT_EQ(dims.exit_code, 1);
  EXPECT_THAT(dims.output, HasSubstr("A has 1 dimensions, B has 2"));

  const CommandResult weights = Mocap("dtw " + good + " " + good + " --weights 1,2,3");
  EXPECT_EQ(weights.exit_code, 1);
  EXPECT_THAT(weights.output, HasSubstr("3 values for 2 dimensions"));
  const CommandResult negative = Mocap("dtw " + good + " " + good + " --weights 1,-1");
  EXPECT_EQ(negative.exit_code, 1);
  EXPECT_THAT(negative.output, HasSubstr(">= 0"));
  const CommandResult band = Mocap("dtw " + good + " " + good + " --band -1");
  EXPECT_EQ(band.exit_code, 1);
  EXPECT_THAT(band.output, HasSubstr("--band"));

  EXPECT_NE(Mocap("dtw " + good).exit_code, 0);  // B missing
}

}  // namespace
