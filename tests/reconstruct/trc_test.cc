// TRC reader and writer: the sloppiness of real files (all of OpenSim's
// samples), exact write/read round trips, errors that say file:line.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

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
  EXPECT_TRUE(loaded->warnings.empty()) << loaded->warnings.front();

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
