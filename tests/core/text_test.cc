#include "mocap/core/text.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace mocap::text {
namespace {

using namespace std::string_literals;

std::vector<std::string> AllLines(std::string_view text) {
  LineReader reader(text, "t.txt");
  std::vector<std::string> lines;
  std::string_view line;
  while (reader.Next(&line)) {
    lines.emplace_back(line);
    EXPECT_EQ(reader.line_number(), static_cast<int>(lines.size()));
  }
  // Stays at the end.
  EXPECT_FALSE(reader.Next(&line));
  EXPECT_EQ(reader.line_number(), static_cast<int>(lines.size()));
  return lines;
}

using Lines = std::vector<std::string>;

TEST(LineReaderTest, LineEnds) {
  EXPECT_EQ(AllLines("a\nbb\nccc\n"), (Lines{"a", "bb", "ccc"}));
  EXPECT_EQ(AllLines("a\r\nbb\r\nccc\r\n"), (Lines{"a", "bb", "ccc"}));
  EXPECT_EQ(AllLines("a\rbb\rccc\r"), (Lines{"a", "bb", "ccc"}));
  // Mixed line ends in one text.
  EXPECT_EQ(AllLines("a\nbb\r\nccc\rd"), (Lines{"a", "bb", "ccc", "d"}));
}

TEST(LineReaderTest, NoFinalNewline) {
  EXPECT_EQ(AllLines("a\nlast"), (Lines{"a", "last"}));
  EXPECT_EQ(AllLines("only"), (Lines{"only"}));
}

TEST(LineReaderTest, EmptyLinesAndEmptyText) {
  EXPECT_EQ(AllLines(""), Lines{});
  EXPECT_EQ(AllLines("\n"), (Lines{""}));
  EXPECT_EQ(AllLines("a\n\nb\n"), (Lines{"a", "", "b"}));
  EXPECT_EQ(AllLines("a\r\n\r\nb"), (Lines{"a", "", "b"}));
  EXPECT_EQ(AllLines("a\r\rb"), (Lines{"a", "", "b"}));
  // LF then CR is two line ends, not one.
  EXPECT_EQ(AllLines("a\n\rb"), (Lines{"a", "", "b"}));
  // CR then CRLF is two.
  EXPECT_EQ(AllLines("a\r\r\nb"), (Lines{"a", "", "b"}));
  EXPECT_EQ(AllLines("\n\n\n"), (Lines{"", "", ""}));
}

TEST(LineReaderTest, KeepsOtherBytes) {
  EXPECT_EQ(AllLines("tab\there \n\xe9t\xe9\n"s), (Lines{"tab\there ", "\xe9t\xe9"}));
  EXPECT_EQ(AllLines("nul\0byte\n"s), (Lines{"nul\0byte"s}));
}

TEST(LineReaderTest, SkipsByteOrderMarkWhenAsked) {
  const std::string text = "\xEF\xBB\xBFPathFileType\t4\nrow\n";
  LineReader plain(text, "t.trc");
  std::string_view line;
  ASSERT_TRUE(plain.Next(&line));
  EXPECT_EQ(line, "\xEF\xBB\xBFPathFileType\t4");  // kept unless asked
  LineReader skipping(text, "t.trc");
  skipping.SkipByteOrderMark();
  ASSERT_TRUE(skipping.Next(&line));
  EXPECT_EQ(line, "PathFileType\t4");
  EXPECT_EQ(skipping.line_number(), 1);
  // Only at the very start: a mark on a later line is text.
  LineReader later(
      "a\n\xEF\xBB\xBF"
      "b",
      "t.trc");
  ASSERT_TRUE(later.Next(&line));
  later.SkipByteOrderMark();
  ASSERT_TRUE(later.Next(&line));
  EXPECT_EQ(line,
            "\xEF\xBB\xBF"
            "b");
  // A text that is only the mark has no lines.
  LineReader only("\xEF\xBB\xBF", "t.trc");
  only.SkipByteOrderMark();
  EXPECT_FALSE(only.Next(&line));
}

TEST(LineReaderTest, TerminatedSaysWhetherTheLineHadALineEnd) {
  for (std::string_view text : {"a\nb", "a\r\nb", "a\rb"}) {
    LineReader reader(text, "t.txt");
    std::string_view line;
    ASSERT_TRUE(reader.Next(&line));
    EXPECT_TRUE(reader.terminated()) << text;
    ASSERT_TRUE(reader.Next(&line));
    EXPECT_FALSE(reader.terminated()) << text;  // the text ends inside "b"
  }
  LineReader ended("a\n\n", "t.txt");
  std::string_view line;
  while (ended.Next(&line)) EXPECT_TRUE(ended.terminated());
  EXPECT_EQ(ended.line_number(), 2);
}

TEST(LineReaderTest, LineNumbersInErrors) {
  LineReader reader("first\r\nsecond\r\n\r\nfourth", "walk.bvh");
  EXPECT_EQ(reader.file_name(), "walk.bvh");
  EXPECT_EQ(reader.line_number(), 0);
  EXPECT_EQ(reader.Error("empty").message(), "walk.bvh: empty");
  std::string_view line;
  ASSERT_TRUE(reader.Next(&line));
  ASSERT_TRUE(reader.Next(&line));
  EXPECT_EQ(line, "second");
  EXPECT_EQ(reader.line_number(), 2);
  const Status error = reader.Error("expected ROOT");
  EXPECT_EQ(error.code(), ErrorCode::kParseError);
  EXPECT_EQ(error.message(), "walk.bvh:2: expected ROOT");
  ASSERT_TRUE(reader.Next(&line));
  ASSERT_TRUE(reader.Next(&line));
  EXPECT_EQ(line, "fourth");
  EXPECT_EQ(reader.line_number(), 4);
  EXPECT_EQ(reader.ErrorAt(1, "opened here").message(), "walk.bvh:1: opened here");
  EXPECT_EQ(reader.ErrorAt(1, "x").code(), ErrorCode::kParseError);
}

TEST(StripCommentTest, CutsAtFirstMarker) {
  EXPECT_EQ(StripComment("a b # c # d", '#'), "a b ");
  EXPECT_EQ(StripComment("# all comment", '#'), "");
  EXPECT_EQ(StripComment("no comment", '#'), "no comment");
  EXPECT_EQ(StripComment("", '#'), "");
  EXPECT_EQ(StripComment("x;y", ';'), "x");
  EXPECT_EQ(StripComment("x#y", ';'), "x#y");
}

TEST(TrimTest, RemovesSpacesTabsAndCr) {
  EXPECT_EQ(Trim("  a b\t\r"), "a b");
  EXPECT_EQ(Trim("\t\v\fx"), "x");
  EXPECT_EQ(Trim("x"), "x");
  EXPECT_EQ(Trim(""), "");
  EXPECT_EQ(Trim(" \t \r "), "");
  EXPECT_EQ(Trim("a  b"), "a  b");  // inner space kept
}

TEST(SplitFieldsTest, SpacesTabsAndStrayCr) {
  using Fields = std::vector<std::string_view>;
  EXPECT_EQ(SplitFields("a b c"), (Fields{"a", "b", "c"}));
  EXPECT_EQ(SplitFields("  a\t\tb \t c  "), (Fields{"a", "b", "c"}));
  EXPECT_EQ(SplitFields("1.0\t-2.5\r"), (Fields{"1.0", "-2.5"}));
  EXPECT_EQ(SplitFields(""), Fields{});
  EXPECT_EQ(SplitFields(" \t "), Fields{});
  EXPECT_EQ(SplitFields("single"), (Fields{"single"}));
  // Fields view into the line.
  const std::string line = "ab cd";
  const auto fields = SplitFields(line);
  ASSERT_EQ(fields.size(), 2u);
  EXPECT_EQ(fields[1].data(), line.data() + 3);
}

TEST(ParseDoubleTest, AcceptsNumbers) {
  const std::vector<std::pair<std::string_view, double>> cases = {
      {"1", 1.0},
      {"-2.5", -2.5},
      {"+3", 3.0},
      {".0083333", 0.0083333},
      {"1e-3", 1e-3},
      {"1E+3", 1000.0},
      {"-.5", -0.5},
      {"0", 0.0},
      {"1.5e3", 1500.0},
      {"9999999", 9999999.0},
      {"-0", 0.0},
      {"5.", 5.0},
      {"123.456789012345", 123.456789012345}};
  for (const auto& [text, expected] : cases) {
    double value = -12345.0;
    EXPECT_TRUE(ParseDouble(text, &value)) << "'" << text << "'";
    EXPECT_EQ(value, expected) << "'" << text << "'";
  }
}

TEST(ParseDoubleTest, RejectsNonNumbers) {
  for (std::string_view text :
       {"",  "1.2.3", "abc", "1x",  "nan", "NaN",  "inf", "-inf", "+inf", "infinity", " 1",   "1 ",
        "+", "-",     "++3", "+-3", "-+3", "0x10", "1e",  "e3",   ".",    "1,5",      "1e999"}) {
    double value = 0.0;
    EXPECT_FALSE(ParseDouble(text, &value)) << "'" << text << "'";
  }
}

TEST(ParseFloatTest, AcceptsFloatsAndRejectsOutOfRange) {
  float value = 0.0f;
  EXPECT_TRUE(ParseFloat("1.5", &value));
  EXPECT_EQ(value, 1.5f);
  EXPECT_TRUE(ParseFloat("+0.1", &value));
  EXPECT_EQ(value, 0.1f);
  EXPECT_TRUE(ParseFloat("-3e38", &value));
  EXPECT_EQ(value, -3e38f);
  // A double would hold these; a float does not.
  for (std::string_view text : {"1e39", "-1e39", "nan", "inf", "", "1x", "+-3", " 1"}) {
    EXPECT_FALSE(ParseFloat(text, &value)) << "'" << text << "'";
  }
}

TEST(ParseIntTest, AcceptsAndRejects) {
  const std::vector<std::pair<std::string_view, long long>> good = {
      {"0", 0}, {"42", 42}, {"-7", -7}, {"+9", 9}, {"9223372036854775807", 9223372036854775807LL}};
  for (const auto& [text, expected] : good) {
    long long value = -1;
    EXPECT_TRUE(ParseInt(text, &value)) << "'" << text << "'";
    EXPECT_EQ(value, expected) << "'" << text << "'";
  }
  long long min_value = 0;
  EXPECT_TRUE(ParseInt("-9223372036854775808", &min_value));
  EXPECT_EQ(min_value, std::numeric_limits<long long>::min());
  for (std::string_view text : {"", "1.0", "1e3", "abc", "12a", " 1", "1 ", "+", "-", "++1", "+-1",
                                "9223372036854775808", "0x1f"}) {
    long long value = 0;
    EXPECT_FALSE(ParseInt(text, &value)) << "'" << text << "'";
  }
}

TEST(EqualsIgnoreCaseTest, Basics) {
  EXPECT_TRUE(EqualsIgnoreCase("Hierarchy", "HIERARCHY"));
  EXPECT_TRUE(EqualsIgnoreCase("", ""));
  EXPECT_TRUE(EqualsIgnoreCase("abc123_", "ABC123_"));
  EXPECT_FALSE(EqualsIgnoreCase("abc", "abd"));
  EXPECT_FALSE(EqualsIgnoreCase("abc", "abcd"));
  EXPECT_FALSE(EqualsIgnoreCase("abcd", "abc"));
  EXPECT_FALSE(EqualsIgnoreCase("a", ""));
  EXPECT_EQ(ToLower("MiXeD 12"), "mixed 12");
}

TEST(ShellQuoteTest, SingleQuotesAndEscapesQuotes) {
  EXPECT_EQ(ShellQuote("out/demo"), "'out/demo'");
  EXPECT_EQ(ShellQuote(""), "''");
  EXPECT_EQ(ShellQuote("it's"), "'it'\\''s'");
  // Spaces, $ and ; stay inside the quotes: one word, nothing expanded.
  EXPECT_EQ(ShellQuote("a b;$HOME"), "'a b;$HOME'");
}

TEST(ShellQuoteTest, TheShellReadsItBackAsIs) {
  for (const std::string word :
       {"plain", "it's", "two  spaces", "$(echo no)", "'", "back\\slash"}) {
    const std::string command = "printf %s " + ShellQuote(word);
    FILE* pipe = popen(command.c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::string read;
    char buffer[256];
    std::size_t n = 0;
    while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) read.append(buffer, n);
    ASSERT_EQ(pclose(pipe), 0);
    EXPECT_EQ(read, word);
  }
}

TEST(QuoteTest, PrintableFieldsAreQuotedAsIs) {
  EXPECT_EQ(Quote("abc"), "'abc'");
  EXPECT_EQ(Quote(""), "''");
  EXPECT_EQ(Quote("a b~"), "'a b~'");
}

TEST(QuoteTest, EscapesControlAndHighBytes) {
  EXPECT_EQ(Quote("a\tb"), "'a\\x09b'");
  EXPECT_EQ(Quote("\r\n"), "'\\x0d\\x0a'");
  EXPECT_EQ(Quote("\x7f"), "'\\x7f'");
  EXPECT_EQ(Quote("\xe9t\xe9"), "'\\xe9t\\xe9'");
  EXPECT_EQ(Quote("\xff"), "'\\xff'");
  EXPECT_EQ(Quote("\x1b[2J"), "'\\x1b[2J'");
  EXPECT_EQ(Quote("nul\0"s), "'nul\\x00'");
  // Nothing outside printable ASCII survives, for any byte.
  for (int c = 0; c < 256; ++c) {
    const std::string quoted = Quote(std::string(1, static_cast<char>(c)));
    for (char q : quoted) {
      const auto u = static_cast<unsigned char>(q);
      EXPECT_TRUE(u >= 0x20 && u < 0x7f) << "byte " << c;
    }
  }
}

TEST(QuoteTest, TruncatesLongFields) {
  const std::string forty(40, 'x');
  EXPECT_EQ(Quote(forty), "'" + forty + "'");
  EXPECT_EQ(Quote(forty + "y"), "'" + forty + "...'");
  const std::string huge(100000, '\x01');
  const std::string quoted = Quote(huge);
  EXPECT_LT(quoted.size(), 200u);
  EXPECT_EQ(quoted.substr(quoted.size() - 4), "...'");
}

class ReadFileBytesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        std::filesystem::temp_directory_path() / ("mocap_text_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::filesystem::path dir_;
};

TEST_F(ReadFileBytesTest, ReadsBytesExactly) {
  const std::string bytes = "line1\r\nline2\0\xe9\xff\n"s;
  const auto path = dir_ / "f.bin";
  {
    std::ofstream out(path, std::ios::binary);
    out << bytes;
  }
  auto read = ReadFileBytes(path);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(*read, bytes);
}

TEST_F(ReadFileBytesTest, MissingFileAndDirectory) {
  auto missing = ReadFileBytes(dir_ / "nope.htr");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
  EXPECT_NE(missing.status().message().find("nope.htr"), std::string::npos);

  auto directory = ReadFileBytes(dir_);
  ASSERT_FALSE(directory.ok());
  EXPECT_EQ(directory.status().code(), ErrorCode::kIoError);
}

TEST(FormatSignificantTest, PrintsSignificantDigitsNotFixedDecimals) {
  EXPECT_EQ(FormatSignificant(0.1), "0.1");
  EXPECT_EQ(FormatSignificant(1.5e-7), "1.5e-07");
  EXPECT_EQ(FormatSignificant(1.0 / 3.0), "0.333333333");
  EXPECT_EQ(FormatSignificant(1.0 / 3.0, 6), "0.333333");
  EXPECT_EQ(FormatSignificant(120.0, 6), "120");
  EXPECT_EQ(FormatSignificant(-2.5e10, 3), "-2.5e+10");
}

}  // namespace
}  // namespace mocap::text
