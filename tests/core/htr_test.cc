#include "mocap/core/htr.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "mocap/core/kinematics.h"
#include "mocap/testing/random_motion.h"
#include "mocap/testing/shared_data.h"

namespace mocap {
namespace {

using ::testing::HasSubstr;

// Two roots, a chain under the first, negative bone length, a missing value,
// 0-based frame numbers, comments, and keywords in odd case.
constexpr char kSmallHtr[] = R"(# a comment line
[Header]   # comment after a section
filetype htr
DATATYPE HTRS
FileVersion 1
NumSegments 3
NumFrames 2
DataFrameRate 60
EulerRotationOrder XYZ
CalibrationUnits mm
RotationUnits Degrees
GlobalAxisOfGravity Z
BoneLengthAxis Y
ScaleFactor 1.0
[SegmentNames&Hierarchy]
hip	GLOBAL
knee	hip
prop	GLOBAL
[BasePosition]
hip	0 0 1000 0 0 0 -500
knee	0 -500 0 0 0 0 400
prop	100 200 300 0 0 90 10
[hip]
0	10 0 0 0 0 0 1
1	20 0 0 90 0 0 1
[knee]
0	0 0 0 0 0 0 1
1	0 0 0 9999999 9999999 9999999 1
[prop]
0	0 0 0 0 0 0 1
1	0 0 0 0 0 0 1
[EndOfFile]
)";

Result<LoadedMotion> Parse(const std::string& text,
                           HtrReading reading = HtrReading::kFrameTranslationBeforeBaseRotation) {
  return ParseHtr(text, "test.htr", HtrReadOptions{reading});
}

TEST(HtrTest, ParsesHeaderHierarchyAndFrames) {
  auto loaded = Parse(kSmallHtr);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Motion& m = loaded->motion;
  EXPECT_EQ(loaded->format, MotionFormat::kHtr);
  EXPECT_EQ(loaded->length_unit, "mm");
  EXPECT_EQ(loaded->angle_unit, "degrees");
  EXPECT_EQ(m.num_segments(), 3);
  EXPECT_EQ(m.num_frames(), 2);
  EXPECT_DOUBLE_EQ(m.frame_rate_hz(), 60.0);
  EXPECT_EQ(m.up_axis(), Axis::kZ);
  EXPECT_EQ(m.skeleton().Roots().size(), 2u);
  EXPECT_DOUBLE_EQ(m.skeleton().segment(*m.skeleton().Find("hip")).bone_length_m, -0.5);

  const auto w0 = ComputeWorldFromSegment(m, FrameIndex(0));
  ASSERT_TRUE(w0[1]);
  EXPECT_TRUE(w0[1]->translation_m().isApprox(Eigen::Vector3d(0.010, -0.5, 1.0), 1e-12));
  // Frame 1: hip rotated 90 degrees about x, so the knee offset -y maps to -z.
  const auto w1 = ComputeWorldFromSegment(m, FrameIndex(1));
  ASSERT_TRUE(w1[0]);
  EXPECT_FALSE(w1[1]) << "9999999 marks the knee sample missing";
  EXPECT_FALSE(m.present(FrameIndex(1), SegmentIndex(1)));
  EXPECT_TRUE(w1[0]->translation_m().isApprox(Eigen::Vector3d(0.020, 0, 1.0), 1e-12));
  // prop: base rotation 90 degrees about z.
  const Eigen::Vector3d x_in_world = w0[2]->rotation() * Eigen::Vector3d::UnitX();
  EXPECT_TRUE(x_in_world.isApprox(Eigen::Vector3d::UnitY(), 1e-12));
}

TEST(HtrTest, ReadingsDifferOnlyWhenBaseRotationMeetsFrameTranslation) {
  // Root with base rotation and frame translation: the two readings differ.
  std::string text = kSmallHtr;
  text.replace(text.find("prop	100 200 300 0 0 90 10"), 26, "prop	100 200 300 0 0 90 10");
  text.replace(text.find("[prop]\n0	0 0 0"), 14, "[prop]\n0	5 0 0");
  auto a = Parse(text);
  auto b = Parse(text, HtrReading::kFrameTranslationAfterBaseRotation);
  ASSERT_TRUE(a.ok() && b.ok());
  const auto wa = ComputeWorldFromSegment(a->motion, FrameIndex(0));
  const auto wb = ComputeWorldFromSegment(b->motion, FrameIndex(0));
  EXPECT_TRUE(wa[2]->translation_m().isApprox(Eigen::Vector3d(0.105, 0.2, 0.3), 1e-12));
  EXPECT_TRUE(wb[2]->translation_m().isApprox(Eigen::Vector3d(0.1, 0.205, 0.3), 1e-12));
}

TEST(HtrTest, AllEulerOrdersAndUnits) {
  for (EulerOrder order : {EulerOrder::kXYZ, EulerOrder::kXZY, EulerOrder::kYXZ, EulerOrder::kYZX,
                           EulerOrder::kZXY, EulerOrder::kZYX}) {
    std::string text = kSmallHtr;
    text.replace(text.find("EulerRotationOrder XYZ"), 22,
                 "EulerRotationOrder " + std::string(EulerOrderName(order)));
    text.replace(text.find("hip	0 0 1000 0 0 0 -500"), 23, "hip	0 0 1000 10 20 30 -500");
    auto loaded = Parse(text);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    // Angles are in Rx Ry Rz columns; the order says how they multiply.
    const auto axes = EulerAxes(order);
    const double by_axis[3] = {10, 20, 30};
    const Eigen::Quaterniond expected = RotationFromEuler(
        order, Eigen::Vector3d(DegToRad(by_axis[axes[0]]), DegToRad(by_axis[axes[1]]),
                               DegToRad(by_axis[axes[2]])));
    const auto& base = loaded->motion.skeleton().segments()[0].parent_from_segment_base;
    EXPECT_LT(expected.angularDistance(base.rotation()), 1e-12) << EulerOrderName(order);
  }
  std::string metres = kSmallHtr;
  metres.replace(metres.find("CalibrationUnits mm"), 19, "CalibrationUnits m");
  metres.replace(metres.find("RotationUnits Degrees"), 21, "RotationUnits Radians");
  auto loaded = Parse(metres);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_DOUBLE_EQ(
      loaded->motion.skeleton().segments()[0].parent_from_segment_base.translation_m().z(), 1000.0);
  EXPECT_EQ(loaded->angle_unit, "radians");
}

TEST(HtrTest, RandomMotionsRoundTripBelowOneMicrometre) {
  for (std::uint32_t seed = 1; seed <= 24; ++seed) {
    testing::RandomMotionOptions options;
    options.num_roots = 1 + seed % 3;
    options.translating_children = seed % 2 == 0;
    options.with_missing = seed % 4 == 1;
    const Motion motion = testing::RandomMotion(seed, options);
    HtrWriteOptions write;
    write.euler_order = static_cast<EulerOrder>(seed % 6);
    write.length_unit = static_cast<LengthUnit>(seed % 4);
    write.degrees = seed % 5 != 0;
    auto text = FormatHtr(motion, write);
    ASSERT_TRUE(text.ok()) << text.status();
    for (HtrReading reading : {HtrReading::kFrameTranslationBeforeBaseRotation,
                               HtrReading::kFrameTranslationAfterBaseRotation}) {
      auto back = ParseHtr(*text, "roundtrip.htr", HtrReadOptions{reading});
      ASSERT_TRUE(back.ok()) << back.status();
      EXPECT_TRUE(back->warnings.empty());
      EXPECT_LT(testing::MaxWorldJointDistanceM(motion, back->motion), 1e-6)
          << "seed " << seed << " reading " << static_cast<int>(reading);
      EXPECT_DOUBLE_EQ(back->motion.frame_rate_hz(), motion.frame_rate_hz());
    }
  }
}

TEST(HtrTest, WriterRejectsUnwritableNames) {
  Skeleton skeleton;
  ASSERT_TRUE(skeleton.AddSegment(Segment{"left arm", {}, {}, 0.0, false}).ok());
  auto text = FormatHtr(Motion(skeleton, 1, 30.0));
  ASSERT_FALSE(text.ok());
  EXPECT_EQ(text.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_THAT(text.status().message(), HasSubstr("left arm"));
}

TEST(HtrTest, RealMotionAnalysisFile) {
  MOCAP_SHARED_DATA_OR_SKIP(path, "htr/animal3D_egnaro_skel_anim.htr");
  auto loaded = ReadHtr(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Motion& m = loaded->motion;
  EXPECT_EQ(m.num_segments(), 89);
  EXPECT_EQ(m.num_frames(), 81);
  EXPECT_DOUBLE_EQ(m.frame_rate_hz(), 24.0);
  EXPECT_EQ(m.up_axis(), Axis::kY);
  EXPECT_EQ(m.skeleton().bone_axis(), Axis::kY);
  EXPECT_EQ(loaded->length_unit, "mm");
  EXPECT_TRUE(loaded->warnings.empty()) << ::testing::PrintToString(loaded->warnings);
  const Skeleton& s = m.skeleton();
  ASSERT_EQ(s.Roots().size(), 1u);
  EXPECT_EQ(s.segments()[0].name, "main");
  // [BasePosition] L_football 0 -34.485360 0 9.479367 0 0 -18.286752 (mm, deg).
  const Segment& football = s.segment(*s.Find("L_football"));
  EXPECT_EQ(s.segment(football.parent).name, "L_ankle");
  EXPECT_NEAR(football.bone_length_m, -0.018286752, 1e-12);
  EXPECT_TRUE(football.parent_from_segment_base.translation_m().isApprox(
      Eigen::Vector3d(0, -0.034485360, 0), 1e-12));
  EXPECT_NEAR(RadToDeg(football.parent_from_segment_base.rotation().angularDistance(
                  Eigen::Quaterniond::Identity())),
              9.479367, 1e-9);
  // main, frame 28 (row 29): 0 0.4 -1.25 added to base 0 80 0 (mm).
  const auto& main28 = m.parent_from_segment(FrameIndex(28), SegmentIndex(0));
  EXPECT_TRUE(main28.translation_m().isApprox(Eigen::Vector3d(0, 0.0804, -0.00125), 1e-12));
  // ZYX: R = Rz * Ry * Rx with the Rx, Ry, Rz columns -90, -89.999997, 0.
  const Eigen::Quaterniond main_base =
      Eigen::AngleAxisd(DegToRad(0.0), Eigen::Vector3d::UnitZ()) *
      Eigen::AngleAxisd(DegToRad(-89.999997), Eigen::Vector3d::UnitY()) *
      Eigen::AngleAxisd(DegToRad(-90.0), Eigen::Vector3d::UnitX());
  EXPECT_LT(main_base.angularDistance(s.segments()[0].parent_from_segment_base.rotation()), 1e-12);
  int negative = 0;
  for (const Segment& seg : s.segments()) negative += seg.bone_length_m < 0 ? 1 : 0;
  EXPECT_GE(negative, 1);
}

TEST(HtrTest, RealFileRoundTripsAndReadsTheSameUnderBothReadings) {
  MOCAP_SHARED_DATA_OR_SKIP(path, "htr/animal3D_egnaro_skel_anim.htr");
  auto loaded = ReadHtr(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  auto text = FormatHtr(loaded->motion);
  ASSERT_TRUE(text.ok());
  auto a = ParseHtr(*text, "a.htr");
  auto b = ParseHtr(*text, "b.htr", {HtrReading::kFrameTranslationAfterBaseRotation});
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_LT(testing::MaxWorldJointDistanceM(loaded->motion, a->motion), 1e-6);
  EXPECT_LT(testing::MaxWorldJointDistanceM(loaded->motion, b->motion), 1e-6);
  // The source file itself is ambiguous (its root has a base rotation and
  // frame translations), which is why the writer avoids that shape.
  auto source_b = ReadHtr(path, {HtrReading::kFrameTranslationAfterBaseRotation});
  ASSERT_TRUE(source_b.ok());
  EXPECT_GT(testing::MaxWorldJointDistanceM(loaded->motion, source_b->motion), 1e-4);
}

TEST(HtrTest, GtrWithoutHierarchyHasOnlyRoots) {
  std::string text = kSmallHtr;
  text.replace(text.find("filetype htr"), 12, "FileType GTR");
  const auto begin = text.find("[SegmentNames&Hierarchy]");
  text.erase(begin, text.find("[BasePosition]") - begin);
  auto loaded = Parse(text);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->motion.skeleton().Roots().size(), 3u);
}

TEST(HtrTest, DuplicatedHierarchyLineIsAWarning) {
  std::string text = kSmallHtr;
  text.replace(text.find("knee	hip\n"), 9, "knee	hip\nknee	hip\n");
  auto loaded = Parse(text);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ASSERT_EQ(loaded->warnings.size(), 1u);
  EXPECT_THAT(loaded->warnings[0], HasSubstr("duplicated"));
}

struct BadHtrCase {
  const char* name;
  const char* find;     // text to replace in kSmallHtr
  const char* replace;  // replacement
  const char* message;  // expected in the error
  int line;             // expected line in "test.htr:<line>:", 0 = whole file
};

class HtrErrorTest : public ::testing::TestWithParam<BadHtrCase> {};

TEST_P(HtrErrorTest, NamesFileLineAndWhat) {
  const BadHtrCase& c = GetParam();
  std::string text = kSmallHtr;
  const auto at = text.find(c.find);
  ASSERT_NE(at, std::string::npos) << c.find;
  text.replace(at, std::string(c.find).size(), c.replace);
  auto loaded = Parse(text);
  ASSERT_FALSE(loaded.ok()) << c.name;
  EXPECT_THAT(loaded.status().message(), HasSubstr(c.message)) << loaded.status();
  const std::string where = c.line > 0 ? "test.htr:" + std::to_string(c.line) + ":" : "test.htr: ";
  EXPECT_THAT(loaded.status().message(), HasSubstr(where)) << loaded.status();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, HtrErrorTest,
    ::testing::Values(
        BadHtrCase{"unknown_euler", "EulerRotationOrder XYZ", "EulerRotationOrder XYQ",
                   "unknown EulerRotationOrder 'XYQ'", 9},
        BadHtrCase{"non_numeric", "1	20 0 0 90 0 0 1", "1	20 0 zero 90 0 0 1",
                   "expected a number, got 'zero'", 25},
        BadHtrCase{"short_row", "1	20 0 0 90 0 0 1", "1	20 0 0 90 0 0", "expected 8 fields",
                   25},
        BadHtrCase{"truncated", "1	0 0 0 0 0 0 1\n[EndOfFile]\n", "",
                   "has 1 frame rows, expected 2", 29},
        BadHtrCase{"missing_block", "[prop]\n0	0 0 0 0 0 0 1\n1	0 0 0 0 0 0 1\n", "",
                   "no frame block [prop]", 29},
        BadHtrCase{"wrong_segment_count", "NumSegments 3", "NumSegments 4",
                   "NumSegments 4 but the hierarchy lists 3", 0},
        BadHtrCase{"unknown_parent", "knee	hip", "knee	thigh", "parent 'thigh'", 17},
        BadHtrCase{"unknown_base_segment", "prop	100", "propp	100",
                   "unknown segment 'propp'", 22},
        BadHtrCase{"unknown_block", "[prop]", "[propp]", "[propp] names a segment", 29},
        BadHtrCase{"cycle", "hip	GLOBAL", "hip	knee", "cycle", 17},
        BadHtrCase{"second_parent", "prop	GLOBAL", "prop	GLOBAL\nprop	hip",
                   "second parent", 19},
        BadHtrCase{"bad_frame_number", "1	20 0 0", "x	20 0 0", "expected a frame number",
                   25},
        BadHtrCase{"no_rate", "DataFrameRate 60\n", "", "no DataFrameRate", 0},
        BadHtrCase{"zero_rate", "DataFrameRate 60", "DataFrameRate 0",
                   "DataFrameRate must be positive", 8},
        BadHtrCase{"bad_units", "CalibrationUnits mm", "CalibrationUnits furlong",
                   "unknown CalibrationUnits", 10},
        BadHtrCase{"bad_count", "NumFrames 2", "NumFrames -2",
                   "non-negative integer after NumFrames", 7},
        BadHtrCase{"after_eof", "[EndOfFile]\n", "[EndOfFile]\nhip 1 2 3\n",
                   "content after [EndOfFile]", 33},
        BadHtrCase{"no_header", "[Header]", "", "expected [Header]", 3},
        BadHtrCase{"bad_section", "[BasePosition]", "[BasePosition", "malformed section", 19},
        BadHtrCase{"htr2", "DATATYPE HTRS", "DataType HTR2", "HTR2", 4},
        BadHtrCase{"missing_base", "prop	100 200 300 0 0 90 10\n", "",
                   "has no [BasePosition] entry", 28}),
    [](const auto& bad) { return std::string(bad.param.name); });

TEST(HtrTest, EveryTruncationIsAnErrorOrAWarningNeverACrash) {
  const std::string text = kSmallHtr;
  for (std::size_t n = 0; n < text.size(); ++n) {
    auto loaded = ParseHtr(std::string_view(text).substr(0, n), "cut.htr");
    if (loaded.ok()) {
      // Only a cut inside or after the [EndOfFile] line can still be whole.
      EXPECT_FALSE(loaded->warnings.empty() && n < text.find("[EndOfFile]")) << n;
    }
  }
}

TEST(HtrTest, WriteHtrCreatesFileAtomically) {
  const Motion motion = testing::RandomMotion(7);
  const auto path = std::filesystem::temp_directory_path() / "mocap_htr_test_out.htr";
  ASSERT_TRUE(WriteHtr(motion, path).ok());
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".partial"));
  auto back = ReadHtr(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_LT(testing::MaxWorldJointDistanceM(motion, back->motion), 1e-6);
  std::filesystem::remove(path);
  auto missing = ReadHtr(path);
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
  auto bad_dir = WriteHtr(motion, "/nonexistent-dir/x.htr");
  EXPECT_EQ(bad_dir.code(), ErrorCode::kIoError);
}

}  // namespace
}  // namespace mocap
