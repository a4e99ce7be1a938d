// Point sequences from CSV: headers, spacing, and errors naming file:line
// and the column.
#include "mocap/core/analysis/point_csv.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mocap::analysis {
namespace {

using ::testing::HasSubstr;

TEST(PointCsvTest, ReadsRowsAsPointsAfterAHeader) {
  auto points = ParsePointCsv("x, y\r\n\n 1, 2\n3 ,-4.5e0\n", "p.csv");
  ASSERT_TRUE(points.ok()) << points.status();
  ASSERT_EQ(points->rows(), 2);
  ASSERT_EQ(points->cols(), 2);
  EXPECT_DOUBLE_EQ((*points)(0, 0), 1.0);
  EXPECT_DOUBLE_EQ((*points)(0, 1), 2.0);
  EXPECT_DOUBLE_EQ((*points)(1, 1), -4.5);
  auto headless = ParsePointCsv("5\n6\n7\n", "q.csv");
  ASSERT_TRUE(headless.ok());
  EXPECT_EQ(headless->rows(), 3);
  EXPECT_EQ(headless->cols(), 1);
}

TEST(PointCsvTest, ErrorsNameFileLineAndColumn) {
  const struct {
    const char* text;
    const char* message;
  } cases[] = {
      {"0,1\n2,abc\n", "w.csv:2: column 2: 'abc' is not a number"},
      {"0,1\n2,0\n3\n", "w.csv:3: 1 column, expected 2 as on line 1"},
      {"0,1\nnan,0\n", "w.csv:2: column 1: 'nan' is not a finite number"},
      {"0,-inf\n", "w.csv:1: column 2: '-inf' is not a finite number"},
      {"0,,1\n", "w.csv:1: column 2: '' is not a number"},
      {"x,y\n\n", "w.csv: no points"},
      {"nan,1\n", "w.csv:1: column 1: 'nan' is not a finite number"},  // not taken for a header
  };
  for (const auto& c : cases) {
    const Status status = ParsePointCsv(c.text, "w.csv").status();
    EXPECT_EQ(status.code(), ErrorCode::kParseError) << c.text;
    EXPECT_THAT(status.message(), HasSubstr(c.message)) << c.text;
  }
  EXPECT_EQ(ReadPointCsv("/nonexistent/p.csv").status().code(), ErrorCode::kNotFound);
}

}  // namespace
}  // namespace mocap::analysis
