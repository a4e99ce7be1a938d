// TRC reader and writer: the sloppiness of real files (all of OpenSim's
// samples), exact write/read round trips, errors that say file:line.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "mocap/reconstruct/marker_files.h"
#include "mocap/testing/command.h"
#include "mocap/testing/marker_comparison.h"
#include "mocap/testing/shared_data.h"

namespace mocap::reconstruct {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

void ExpectIdentical(const MarkerTrajectories& a, const MarkerTrajectories& b) {
  mocap::testing::ExpectIdenticalTrajectories(a, b, /*compare_up_axis=*/false);
}

// A small tab-separated file in the OpenSim layout; `rows` follow line 5.
std::string SmallTrc(const std::string& rows, const std::string& units = "mm", int num_frames = 2) {
  return "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
         "100\t100\t" +
         std::to_string(num_frames) + "\t2\t" + units +
         "\t100\t1\t2\n"
         "Frame#\tTime\tA\t\t\tB\t\t\n"
         "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n" +
         rows;
}

// ------------------------------------------------------------ real files

TEST(TrcTest, EveryOpenSimSampleReads) {
  MOCAP_SHARED_DATA_OR_SKIP(example, "opensim/exampleFormat.trc");
  int files = 0;
  for (const auto& entry : fs::directory_iterator(example.parent_path())) {
    if (entry.path().extension() != ".trc") continue;
    ++files;
    auto loaded = ReadTrc(entry.path());
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    const MarkerTrajectories& t = loaded->trajectories;
    EXPECT_TRUE(ValidateTrajectories(t).ok()) << entry.path();
    EXPECT_GT(t.num_frames, 0) << entry.path();
    EXPECT_GT(t.num_markers(), 0) << entry.path();
    EXPECT_EQ(t.up_axis, Axis::kY);
    EXPECT_EQ(loaded->frame_times_s.size(), static_cast<std::size_t>(t.num_frames));
    for (const std::string& name : t.marker_names) {
      EXPECT_EQ(name.find_first_of(" \t\r"), std::string::npos) << entry.path() << ": " << name;
    }
    // Every present coordinate is a plausible lab position (within 10 m).
    for (const Eigen::Vector3d& p : t.positions_m) {
      if (p.allFinite()) {
        ASSERT_LT(p.cwiseAbs().maxCoeff(), 10.0) << entry.path();
      }
    }
  }
  EXPECT_EQ(files, 9);
}

TEST(TrcTest, WalkFreeHasMoreHeaderFramesThanRows) {
  MOCAP_SHARED_DATA_OR_SKIP(path, "opensim/walk_free_01.trc");
  auto loaded = ReadTrc(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const MarkerTrajectories& t = loaded->trajectories;
  EXPECT_EQ(t.frame_rate_hz, 60.0);
  EXPECT_EQ(t.num_markers(), 41);
  EXPECT_EQ(t.num_frames, 73);  // the header says 900
  ASSERT_EQ(loaded->warnings.size(), 1u);
  EXPECT_THAT(loaded->warnings[0], HasSubstr("NumFrames is 900 but the file has 73 rows"));
  EXPECT_THAT(loaded->warnings[0], HasSubstr("walk_free_01.trc:3:"));
  EXPECT_EQ(t.first_frame_number, 185);  // a cut from a longer take
  EXPECT_EQ(t.first_time_s, 3.067);
  EXPECT_EQ(loaded->length_unit, "mm");
  EXPECT_EQ(t.marker_names.front(), "R.ASIS");
  // First row, first value: 596.881230 mm.
  EXPECT_EQ(t.At(0, 0).x(), 0.59688123);
}

TEST(TrcTest, MissingMarkersAsBlankCellsAndNanInAnyCase) {
  MOCAP_SHARED_DATA_OR_SKIP(example, "opensim/exampleFormat.trc");
  auto loaded = ReadTrc(example);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const MarkerTrajectories& t = loaded->trajectories;
  EXPECT_EQ(loaded->length_unit, "m");
  EXPECT_EQ(t.marker_names, (std::vector<std::string>{"marker1", "marker2", "marker3"}));
  EXPECT_EQ(t.num_frames, 5);
  EXPECT_FALSE(t.Present(0, 0));  // blank cells
  EXPECT_TRUE(t.Present(0, 1));
  EXPECT_FALSE(t.Present(2, 1));  // Nan nan NAN
  EXPECT_EQ(t.At(1, 0), Eigen::Vector3d(-0.273, 0.0745, -1.57));
  EXPECT_EQ(t.first_time_s, 0.01);
  // The sample ends inside its last row, without a newline: its last value
  // could have been cut, which the reader cannot tell, so it says so.
  ASSERT_EQ(loaded->warnings.size(), 1u);
  EXPECT_THAT(loaded->warnings[0],
              HasSubstr("exampleFormat.trc:10: the file ends without a newline inside the data"));

  MOCAP_SHARED_DATA_OR_SKIP(nans, "opensim/dataWithNaNsOfDifferentCases.trc");
  auto mixed = ReadTrc(nans);
  ASSERT_TRUE(mixed.ok()) << mixed.status();
  int missing = 0;
  for (const Eigen::Vector3d& p : mixed->trajectories.positions_m) missing += !p.allFinite();
  EXPECT_GT(missing, 0);
  EXPECT_EQ(mixed->trajectories.num_markers(), 14);

  MOCAP_SHARED_DATA_OR_SKIP(blanks, "opensim/dataWithBlanksForMissingMarkers.trc");
  auto blank = ReadTrc(blanks);
  ASSERT_TRUE(blank.ok()) << blank.status();
  EXPECT_EQ(blank->trajectories.num_frames, 464);
  EXPECT_EQ(blank->trajectories.num_markers(), 40);
  EXPECT_FALSE(blank->trajectories.Present(0, 0));  // row 1 is all blank
  EXPECT_TRUE(blank->trajectories.Present(463, 0));
  EXPECT_EQ(blank->trajectories.At(463, 0).x(), 1.5527605);  // 1552.76050 mm
}

TEST(TrcTest, ENotationValues) {
  MOCAP_SHARED_DATA_OR_SKIP(path, "opensim/dataWithEformat.trc");
  auto loaded = ReadTrc(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const MarkerTrajectories& t = loaded->trajectories;
  EXPECT_EQ(t.frame_rate_hz, 119.88012);
  EXPECT_EQ(t.num_markers(), 14);
  EXPECT_EQ(t.num_frames, 5);  // data starts on line 6, no blank line
  EXPECT_EQ(t.At(0, 0), Eigen::Vector3d(-2.73E-01, 7.46E-02, -1.57E+00));
}

TEST(TrcTest, CrlfAndLoneCrLineEnds) {
  // The shared "CRLF" sample has plain LF line ends (its CRs were lost on
  // the way), so the CRLF form is made here from it.
  MOCAP_SHARED_DATA_OR_SKIP(path, "opensim/gait10dof18musc_walk_CRLF_line_ending.trc");
  const std::string lf = mocap::testing::ReadFileText(path);
  auto plain = ParseTrc(lf, "lf.trc");
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_EQ(plain->trajectories.num_frames, 10);
  EXPECT_EQ(plain->trajectories.num_markers(), 41);
  for (const char* end : {"\r\n", "\r"}) {
    std::string converted;
    for (char c : lf) {
      if (c == '\n') {
        converted += end;
      } else {
        converted += c;
      }
    }
    auto loaded = ParseTrc(converted, "crlf.trc");
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    ExpectIdentical(plain->trajectories, loaded->trajectories);
  }
}

// ------------------------------------------------------------- leniency

TEST(TrcTest, SpacesPaddingBlankLinesAndTrailingTabs) {
  const std::string spaced =
      "PathFileType  4 (X/Y/Z) spaced.trc\r\n"
      "DataRate CameraRate NumFrames NumMarkers Units\r\n"
      "  50.0    50.0      3        2    cm\r\n"
      "Frame# Time A B\r\n"
      "X1 Y1 Z1 X2 Y2 Z2\r\n"
      "\r\n"
      "\r\n"
      "1 0.00 1 2 3 +4.5 5e1 6E-1\r\n"
      "2 0.02 NaN nan NAN 7 8 9\r\n"
      "3 0.04 1.5 2.5 3.5 -0 1e0 2.\r\n"
      "\r\n";
  auto loaded = ParseTrc(spaced, "spaced.trc");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const MarkerTrajectories& t = loaded->trajectories;
  EXPECT_EQ(t.frame_rate_hz, 50.0);
  EXPECT_EQ(t.num_frames, 3);
  EXPECT_EQ(t.At(0, 1), Eigen::Vector3d(0.045, 0.5, 0.006));  // cm, divided exactly
  EXPECT_FALSE(t.Present(1, 0));
  EXPECT_TRUE(std::signbit(t.At(2, 1).x()));
  EXPECT_TRUE(loaded->warnings.empty()) << loaded->warnings.front();

  // Tabs with padded cells, trailing tabs, a row short of its last marker.
  auto padded = ParseTrc(SmallTrc("1\t 0.0 \t 1 \t2\t3\t\t\t\t\n2\t0.01\t4\t5\t6\n"), "p.trc");
  ASSERT_TRUE(padded.ok()) << padded.status();
  EXPECT_EQ(padded->trajectories.At(0, 0), Eigen::Vector3d(0.001, 0.002, 0.003));
  EXPECT_FALSE(padded->trajectories.Present(0, 1));
  EXPECT_FALSE(padded->trajectories.Present(1, 1));

  // A marker with one coordinate blank is missing as a whole.
  auto partial = ParseTrc(SmallTrc("1\t0\t1\t\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n"), "q.trc");
  ASSERT_TRUE(partial.ok()) << partial.status();
  EXPECT_FALSE(partial->trajectories.Present(0, 0));
  EXPECT_TRUE(partial->trajectories.Present(0, 1));
}

TEST(TrcTest, HeaderAndRowsDisagreeing) {
  // NumFrames 5, two rows; NumMarkers says 3, two names; Frame# jumps.
  std::string text = SmallTrc("1\t0\t1\t2\t3\t4\t5\t6\n4\t0.01\t1\t2\t3\t4\t5\t6\n", "mm", 5);
  text.replace(text.find("\t2\tmm"), 5, "\t3\tmm");
  auto loaded = ParseTrc(text, "d.trc");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->trajectories.num_frames, 2);
  EXPECT_EQ(loaded->trajectories.num_markers(), 2);
  ASSERT_EQ(loaded->warnings.size(), 3u);
  EXPECT_THAT(loaded->warnings[0], HasSubstr("d.trc:4: NumMarkers is 3"));
  EXPECT_THAT(loaded->warnings[1], HasSubstr("NumFrames is 5 but the file has 2 rows"));
  EXPECT_THAT(loaded->warnings[2], HasSubstr("Frame# goes from 1 to 4"));

  // Time column at another rate than DataRate: kept, and said.
  auto slow = ParseTrc(SmallTrc("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.5\t1\t2\t3\t4\t5\t6\n"), "t.trc");
  ASSERT_TRUE(slow.ok());
  EXPECT_EQ(slow->frame_times_s, (std::vector<double>{0.0, 0.5}));
  ASSERT_EQ(slow->warnings.size(), 1u);
  EXPECT_THAT(slow->warnings[0], HasSubstr("row 2 has time"));

  // Repeated names become unique.
  std::string twice = SmallTrc("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n");
  twice.replace(twice.find("\tB\t"), 3, "\tA\t");
  auto renamed = ParseTrc(twice, "r.trc");
  ASSERT_TRUE(renamed.ok());
  EXPECT_EQ(renamed->trajectories.marker_names, (std::vector<std::string>{"A", "A_2"}));
}

TEST(TrcTest, ErrorsSayFileLineAndWhat) {
  struct Case {
    std::string text;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"", "e.trc: empty file"},
      {"hello\n", "e.trc:1: not a TRC file"},
      {"PathFileType\t4\n", "e.trc:1: file ends before the DataRate"},
      {SmallTrc("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\tfoo\t3\t4\t5\t6\n"), "e.trc:7: marker A Y: 'foo' is not a number"},
      {SmallTrc("1\t0\t1\t2\t3\t4\t5\t6\t7\n"), "e.trc:6: 7 coordinates for the 2 markers"},
      {SmallTrc("x\t0\t1\t2\t3\t4\t5\t6\n"), "e.trc:6: frame number 'x'"},
      {SmallTrc("1\tsoon\t1\t2\t3\t4\t5\t6\n"), "e.trc:6: time 'soon'"},
      {SmallTrc("1\t0\t1e999\t2\t3\t4\t5\t6\n"), "'1e999' is out of range"},
      {SmallTrc("1\t0\tinf\t2\t3\t4\t5\t6\n"), "'inf' is not a number"},
      {SmallTrc("", "furlong"), "e.trc:3: unknown Units 'furlong'"},
      {SmallTrc("").replace(SmallTrc("").find("100\t100"), 7, "0\tfast"), "e.trc:3: no positive DataRate"},
  };
  for (const Case& c : cases) {
    auto loaded = ParseTrc(c.text, "e.trc");
    ASSERT_FALSE(loaded.ok()) << c.expected;
    EXPECT_EQ(loaded.status().code(), ErrorCode::kParseError);
    EXPECT_THAT(loaded.status().message(), HasSubstr(c.expected));
  }
  // Files in inches read (converted by multiplication).
  auto inches = ParseTrc(SmallTrc("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n", "in"), "i.trc");
  ASSERT_TRUE(inches.ok()) << inches.status();
  EXPECT_DOUBLE_EQ(inches->trajectories.At(0, 0).x(), 0.0254);
}

// -------------------------------------------------------- strict ends

TEST(TrcTest, FileCutInsideItsLastRowIsSaid) {
  const std::string whole = SmallTrc("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t-16.7771\n");
  auto complete = ParseTrc(whole, "w.trc");
  ASSERT_TRUE(complete.ok()) << complete.status();
  EXPECT_TRUE(complete->warnings.empty()) << complete->warnings.front();

  // Cut inside the last number: it reads as a shorter number, and is said.
  const std::string cut = whole.substr(0, whole.size() - 3);  // ...\t-16.77
  auto in_number = ParseTrc(cut, "c.trc");
  ASSERT_TRUE(in_number.ok()) << in_number.status();
  EXPECT_EQ(in_number->trajectories.At(1, 1).z(), -0.01677);
  ASSERT_EQ(in_number->warnings.size(), 1u);
  EXPECT_THAT(
      in_number->warnings[0],
      HasSubstr(
          "c.trc:7: the file ends without a newline inside the data; its last value may be cut"));

  // Cut between two cells: the row is short, too.
  auto in_row = ParseTrc(whole.substr(0, whole.find("\t5\t-16")), "r.trc");
  ASSERT_TRUE(in_row.ok()) << in_row.status();
  ASSERT_EQ(in_row->warnings.size(), 1u);
  EXPECT_THAT(in_row->warnings[0], HasSubstr("r.trc:7: the file ends without a newline"));
  EXPECT_THAT(in_row->warnings[0], HasSubstr("the row holds 4 of the 6 values line 4 promises"));
  EXPECT_FALSE(in_row->trajectories.Present(1, 1));

  // A last row shorter than the rows before it, even with its newline.
  auto short_last = ParseTrc(SmallTrc("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\n"), "s.trc");
  ASSERT_TRUE(short_last.ok()) << short_last.status();
  ASSERT_EQ(short_last->warnings.size(), 1u);
  EXPECT_THAT(short_last->warnings[0], HasSubstr("s.trc:7: the last row holds 4 of the 6 values"));

  // Rows that all leave their missing last marker out are a writer's habit.
  auto habit = ParseTrc(SmallTrc("1\t0\t1\t2\t3\n2\t0.01\t1\t2\t3\n"), "h.trc");
  ASSERT_TRUE(habit.ok()) << habit.status();
  EXPECT_TRUE(habit->warnings.empty()) << habit->warnings.front();
  // Blank lines after the data end it cleanly.
  auto trailing = ParseTrc(whole + "\n  \n", "t.trc");
  ASSERT_TRUE(trailing.ok());
  EXPECT_TRUE(trailing->warnings.empty()) << trailing->warnings.front();
}

// ---------------------------------------------------- memory and counts

// A header, `names` one-letter marker names (repeats, renamed) and `rows`
// rows holding Frame#, Time and the first `written` markers.
std::string ManyNamesTrc(std::size_t names, int rows, int written = 1) {
  std::string text =
      "PathFileType\t4\t(X/Y/Z)\tmany.trc\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "100\t100\t" +
      std::to_string(rows) + "\t" + std::to_string(names) + "\tmm\nFrame#\tTime";
  text.reserve(text.size() + 2 * names + 64 * static_cast<std::size_t>(rows));
  for (std::size_t i = 0; i < names; ++i) text += "\ta";
  text += "\n\t\tX1\tY1\tZ1\n\n";
  for (int r = 0; r < rows; ++r) {
    text += std::to_string(r + 1) + "\t" + std::to_string(r * 0.01);
    for (int m = 0; m < written; ++m) text += "\t1\t2\t3";
    text += "\n";
  }
  return text;
}

TEST(TrcTest, MemoryStaysInProportionToTheFile) {
  // A 2 MB file naming a million markers over two short rows used to be
  // read as 2 million samples (and 40 rows as 1.7 GB): refused now, naming
  // the line of names.
  for (int rows : {2, 40}) {
    const std::string text = ManyNamesTrc(1000000, rows);
    auto loaded = ParseTrc(text, "many.trc");
    ASSERT_FALSE(loaded.ok()) << rows << " rows read as " << loaded->trajectories.positions_m.size()
                              << " samples";
    EXPECT_EQ(loaded.status().code(), ErrorCode::kParseError);
    EXPECT_THAT(loaded.status().message(),
                HasSubstr("many.trc:4: 1000000 marker names for " + std::to_string(rows) +
                          " rows are more samples than"));
  }
  // What is accepted is stored in a small multiple of the file's size:
  // many names over rows that write few of them, just under the limit
  // (two samples per byte of rows).
  const std::string near = ManyNamesTrc(3000, 200, 260);
  auto loaded = ParseTrc(near, "near.trc");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const MarkerTrajectories& t = loaded->trajectories;
  EXPECT_EQ(t.num_markers(), 3000);
  EXPECT_EQ(t.num_frames, 200);
  const std::size_t stored = t.positions_m.capacity() * sizeof(Eigen::Vector3d);
  EXPECT_LE(stored, 64 * near.size() + 2 * (std::size_t{1} << 20)) << near.size() << " bytes";
  EXPECT_EQ(t.positions_m.capacity(), t.positions_m.size());  // reserved once, not grown
  EXPECT_EQ(t.marker_names[1], "a_2");

  // Declared counts the file cannot hold are refused, naming the line.
  std::string frames = SmallTrc("1\t0\t1\t2\t3\t4\t5\t6\n", "mm", 1);
  frames.replace(frames.find("100\t100\t1\t"), 10, "100\t100\t1000000000\t");
  auto many_frames = ParseTrc(frames, "f.trc");
  ASSERT_FALSE(many_frames.ok());
  EXPECT_THAT(many_frames.status().message(),
              HasSubstr("f.trc:3: NumFrames 1000000000 is more rows than a file of"));
  std::string markers = SmallTrc("1\t0\t1\t2\t3\t4\t5\t6\n");
  markers.replace(markers.find("\t2\tmm"), 6, "\t99999999999\tmm");
  auto many_markers = ParseTrc(markers, "m.trc");
  ASSERT_FALSE(many_markers.ok());
  EXPECT_THAT(many_markers.status().message(),
              HasSubstr("m.trc:3: NumMarkers 99999999999 is more names"));
}

// ------------------------------------------------------------- round trip

MarkerTrajectories RandomTrajectories(std::uint32_t seed) {
  std::mt19937_64 rng(seed);
  MarkerTrajectories t = MakeEmptyTrajectories({"R.ASIS", "L ASIS", "V.Sacral", "x"}, 0.0, 40);
  t.frame_rate_hz = std::uniform_real_distribution<double>(1.0, 1000.0)(rng);
  t.first_frame_number = static_cast<int>(seed % 500);
  t.first_time_s = std::uniform_real_distribution<double>(-2.0, 100.0)(rng);
  t.up_axis = Axis::kY;
  std::normal_distribution<double> coordinate(0.0, 1.5);
  std::uniform_int_distribution<int> chance(0, 19);
  for (Eigen::Vector3d& p : t.positions_m) {
    if (chance(rng) == 0) continue;  // missing
    for (int k = 0; k < 3; ++k) {
      // Any double: wide exponents, and raw random bit patterns now and then.
      const int kind = chance(rng);
      if (kind == 1) {
        p[k] = std::ldexp(coordinate(rng), std::uniform_int_distribution<int>(-300, 300)(rng));
      } else if (kind == 2) {
        std::uint64_t bits = rng();
        std::memcpy(&p[k], &bits, sizeof(bits));
        if (!std::isfinite(p[k]) || std::abs(p[k]) > 1e300 || std::abs(p[k]) < 1e-300) p[k] = -0.0;
      } else {
        p[k] = coordinate(rng);
      }
    }
  }
  return t;
}

TEST(TrcTest, WriteThenReadGivesTheSameDoubles) {
  for (LengthUnit unit : {LengthUnit::kMillimetre, LengthUnit::kCentimetre, LengthUnit::kMetre}) {
    for (std::uint32_t seed = 1; seed <= 20; ++seed) {
      const MarkerTrajectories t = RandomTrajectories(seed);
      auto text = FormatTrc(t, {unit, "rt.trc"});
      ASSERT_TRUE(text.ok()) << text.status();
      auto back = ParseTrc(*text, "rt.trc");
      ASSERT_TRUE(back.ok()) << back.status() << "\n" << text->substr(0, 400);
      EXPECT_EQ(back->length_unit, LengthUnitName(unit));
      ExpectIdentical(t, back->trajectories);
      // Frame times agree with the rate: no warning.
      EXPECT_TRUE(back->warnings.empty()) << back->warnings.front();
    }
  }
}

TEST(TrcTest, WrittenFileLooksLikeOpenSims) {
  MarkerTrajectories t = MakeEmptyTrajectories({"A", "B"}, 60.0, 2);
  t.At(0, 0) = {0.6172476, 1.05527502, 0.17078198};
  t.At(1, 1) = {-0.001, 0.0, 1e-9};
  auto text = FormatTrc(t, {LengthUnit::kMillimetre, "out.trc"});
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(*text,
            "PathFileType\t4\t(X/Y/Z)\tout.trc\n"
            "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
            "60\t60\t2\t2\tmm\t60\t1\t2\n"
            "Frame#\tTime\tA\t\t\tB\t\t\n"
            "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
            "\n"
            "1\t0\t617.2476\t1055.27502\t170.78198\t\t\t\n"
            "2\t0.016666666666666666\t\t\t\t-1\t0\t1e-6\n");
}

TEST(TrcTest, WriterRejectsWhatTrcCannotHold) {
  MarkerTrajectories t = MakeEmptyTrajectories({"a\tb"}, 100.0, 1);
  EXPECT_THAT(FormatTrc(t).status().message(), HasSubstr("tabs"));
  t.marker_names = {" a"};
  EXPECT_EQ(FormatTrc(t).status().code(), ErrorCode::kInvalidArgument);
  t.marker_names = {"a"};
  TrcWriteOptions inches;
  inches.unit = LengthUnit::kInch;
  EXPECT_EQ(FormatTrc(t, inches).status().code(), ErrorCode::kInvalidArgument);
  t.frame_rate_hz = 0;
  EXPECT_EQ(FormatTrc(t).status().code(), ErrorCode::kInvalidArgument);
}

// A downsampled file (every other frame kept: Frame# 1, 3, 5 at times
// 0, 0.02, 0.04 under DataRate 100) and one with uneven times.
std::string DownsampledTrc(const std::string& times) {
  std::string rows;
  std::istringstream in(times);
  int frame = 1;
  for (std::string time; in >> time; frame += 2) {
    rows += std::to_string(frame) + "\t" + time + "\t1\t2\t3\t4\t5\t6\n";
  }
  return SmallTrc(rows, "mm", 3);
}

TEST(TrcTest, ConversionKeepsFrameNumbersAndTimes) {
  const fs::path dir = mocap::testing::ScratchDir("trc_times_test");
  for (const std::string times : {"0 0.02 0.04", "0 0.013 0.05"}) {
    SCOPED_TRACE(times);
    std::ofstream(dir / "in.trc") << DownsampledTrc(times);
    auto source = ReadTrc(dir / "in.trc");
    ASSERT_TRUE(source.ok()) << source.status();
    EXPECT_EQ(source->frame_numbers, (std::vector<long long>{1, 3, 5}));
    auto written = WriteMarkerFile(*source, dir / "out.trc", LengthUnit::kMillimetre);
    ASSERT_TRUE(written.ok()) << written.status();
    EXPECT_TRUE(written->empty()) << written->front();  // TRC -> TRC loses nothing
    auto back = ReadTrc(dir / "out.trc");
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->frame_numbers, source->frame_numbers);
    EXPECT_EQ(back->frame_times_s, source->frame_times_s);
    ExpectIdentical(source->trajectories, back->trajectories);
    EXPECT_EQ(back->warnings.size(), source->warnings.size());  // the same oddities, said again
  }

  // To C3D: a regular grid keeps its times (here at 50 Hz, not DataRate).
  std::ofstream(dir / "in.trc") << DownsampledTrc("0 0.02 0.04");
  auto regular = ReadTrc(dir / "in.trc");
  ASSERT_TRUE(regular.ok());
  auto to_c3d = WriteMarkerFile(*regular, dir / "out.c3d", LengthUnit::kMillimetre);
  ASSERT_TRUE(to_c3d.ok()) << to_c3d.status();
  ASSERT_EQ(to_c3d->size(), 2u);
  EXPECT_THAT((*to_c3d)[0], HasSubstr("the C3D is written at 50 Hz, keeping the times"));
  EXPECT_THAT((*to_c3d)[1], HasSubstr("Frame# 3 (row 2) becomes C3D frame 2"));
  auto c3d = ReadMarkerFile(dir / "out.c3d");
  ASSERT_TRUE(c3d.ok()) << c3d.status();
  EXPECT_EQ(c3d->trajectories.frame_rate_hz, 50.0);
  for (int f = 0; f < 3; ++f) EXPECT_DOUBLE_EQ(c3d->trajectories.TimeS(f), 0.02 * f);
  EXPECT_EQ(c3d->trajectories.positions_m, regular->trajectories.positions_m);

  // Uneven times: C3D cannot hold them, which is said with the largest move.
  std::ofstream(dir / "in.trc") << DownsampledTrc("0 0.013 0.05");
  auto uneven = ReadTrc(dir / "in.trc");
  ASSERT_TRUE(uneven.ok());
  auto uneven_c3d = WriteMarkerFile(*uneven, dir / "out.c3d", LengthUnit::kMillimetre);
  ASSERT_TRUE(uneven_c3d.ok()) << uneven_c3d.status();
  ASSERT_EQ(uneven_c3d->size(), 1u);
  EXPECT_THAT((*uneven_c3d)[0],
              HasSubstr("the Time column is not a regular grid that C3D can hold (uneven steps)"));
  EXPECT_THAT((*uneven_c3d)[0], HasSubstr("moves row 3 from 0.05 s to 0.02 s"));

  // A TRC we wrote (times at the rate, a cut from frame 185) converts
  // without a word, frame numbers and all.
  MarkerTrajectories cut = MakeEmptyTrajectories({"A", "B"}, 60.0, 10);
  cut.first_frame_number = 185;
  cut.first_time_s = 184 / 60.0;
  cut.At(3, 1) = {0.25, -0.5, 1.0};
  ASSERT_TRUE(WriteMarkerFile(cut, dir / "plain.trc", LengthUnit::kMetre).ok());
  auto plain = ReadTrc(dir / "plain.trc");
  ASSERT_TRUE(plain.ok());
  auto plain_c3d = WriteMarkerFile(*plain, dir / "plain.c3d", LengthUnit::kMetre);
  ASSERT_TRUE(plain_c3d.ok()) << plain_c3d.status();
  EXPECT_TRUE(plain_c3d->empty()) << plain_c3d->front();
  auto plain_back = ReadMarkerFile(dir / "plain.c3d");
  ASSERT_TRUE(plain_back.ok()) << plain_back.status();
  EXPECT_EQ(plain_back->trajectories.first_frame_number, 185);
  EXPECT_EQ(plain_back->trajectories.At(3, 1), cut.At(3, 1));
  fs::remove_all(dir);
}

TEST(TrcTest, FilesOnDiskAndDispatchByExtension) {
  const fs::path dir = mocap::testing::ScratchDir("trc_test");
  MarkerTrajectories t = RandomTrajectories(99);
  ASSERT_TRUE(WriteMarkerFile(t, dir / "a.TRC", LengthUnit::kMetre).ok());
  EXPECT_TRUE(IsMarkerFile(dir / "a.TRC"));
  EXPECT_FALSE(IsMarkerFile(dir / "a.htr"));
  auto back = ReadMarkerFile(dir / "a.TRC");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->format, MarkerFileFormat::kTrc);
  ExpectIdentical(t, back->trajectories);
  EXPECT_THAT(mocap::testing::ReadFileText(dir / "a.TRC"), HasSubstr("(X/Y/Z)\ta.TRC\n"));
  EXPECT_EQ(ReadTrc(dir / "none.trc").status().code(), ErrorCode::kNotFound);
  EXPECT_EQ(ReadMarkerFile(dir / "a.txt").status().code(), ErrorCode::kUnsupported);
  EXPECT_EQ(WriteMarkerFile(t, dir / "a.txt").code(), ErrorCode::kInvalidArgument);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mocap::reconstruct
