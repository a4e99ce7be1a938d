// The CSV reader: columns by header name, whole-field numbers, errors that
// name file:line and the column.
#include "mocap/core/csv.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mocap {
namespace {

using ::testing::HasSubstr;

TEST(CsvReaderTest, FindsColumnsByNameInAnyOrder) {
  for (const char* text : {"a,b,c\n1,2.5,x\n\n 3 , -4e1 ,y\r\n", "c,a,b\r\nx,1,2.5\ny,3,-4e1",
                           "a,b,c\r1,2.5,x\r\r3,-4e1,y"}) {
    auto csv = CsvReader::FromText(text, "t.csv");
    ASSERT_TRUE(csv.ok()) << csv.status();
    const int a = csv->Column("a").value();
    const int b = csv->Column("b").value();
    const int c = csv->Column("c").value();
    ASSERT_TRUE(csv->Next());
    EXPECT_EQ(csv->Int(a).value(), 1);
    EXPECT_DOUBLE_EQ(csv->Double(b).value(), 2.5);
    EXPECT_EQ(csv->Field(c).value(), "x");
    ASSERT_TRUE(csv->Next());  // the blank line is skipped, fields trimmed
    EXPECT_EQ(csv->Int(a).value(), 3);
    EXPECT_DOUBLE_EQ(csv->Double(b).value(), -40.0);
    EXPECT_EQ(csv->Field(c).value(), "y");
    EXPECT_FALSE(csv->Next());
    EXPECT_FALSE(csv->Next());  // stays at the end
  }
}

TEST(CsvReaderTest, ErrorsNameFileLineAndColumn) {
  auto csv = CsvReader::FromText("frame,x_m\n0,1\n\n1,abc\n2\n", "take/markers.csv");
  ASSERT_TRUE(csv.ok());
  const Status missing = csv->Column("y_m").status();
  EXPECT_EQ(missing.code(), ErrorCode::kParseError);
  EXPECT_THAT(missing.message(), HasSubstr("take/markers.csv:1: the header has no column 'y_m'"));
  EXPECT_FALSE(csv->FindColumn("y_m").has_value());
  ASSERT_TRUE(csv->Next());
  ASSERT_TRUE(csv->Next());
  EXPECT_EQ(csv->line_number(), 4);
  const Status bad = csv->Double(1).status();
  EXPECT_THAT(bad.message(), HasSubstr("take/markers.csv:4: column 'x_m': 'abc' is not a number"));
  EXPECT_THAT(csv->Int(1).status().message(), HasSubstr("is not a whole number"));
  ASSERT_TRUE(csv->Next());
  EXPECT_THAT(csv->Field(1).status().message(),
              HasSubstr("take/markers.csv:5: no field for column 'x_m' (the row has 1 fields)"));
  EXPECT_THAT(csv->Error("frames must increase").message(),
              HasSubstr("take/markers.csv:5: frames must"));
}

TEST(CsvReaderTest, RefusesPartialNumbersAndEmptyFiles) {
  auto csv = CsvReader::FromText("v\n1.5x\nnan\ninf\n+2\n0x10\n", "n.csv");
  ASSERT_TRUE(csv.ok());
  std::vector<bool> parsed;
  while (csv->Next()) parsed.push_back(csv->Double(0).ok());
  EXPECT_EQ(parsed, (std::vector<bool>{false, false, false, true, false}));
  for (const char* empty : {"", "\n\n  \r\n"}) {
    const Status status = CsvReader::FromText(empty, "e.csv").status();
    EXPECT_EQ(status.code(), ErrorCode::kParseError);
    EXPECT_THAT(status.message(), HasSubstr("no header row"));
  }
  EXPECT_EQ(CsvReader::Open("/nonexistent/x.csv").status().code(), ErrorCode::kNotFound);
}

TEST(CsvReaderTest, ViewsStayValidAfterTheReaderMoves) {
  auto csv =
      CsvReader::FromText("name\nshort\n", "m.csv");  // small enough for the string's own buffer
  ASSERT_TRUE(csv.ok());
  CsvReader moved = std::move(csv).value();
  ASSERT_TRUE(moved.Next());
  EXPECT_EQ(moved.Field(0).value(), "short");
  EXPECT_EQ(moved.header(), std::vector<std::string>{"name"});
}

}  // namespace
}  // namespace mocap
