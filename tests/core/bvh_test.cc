#include "mocap/core/bvh.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "mocap/core/euler.h"
#include "mocap/core/kinematics.h"
#include "mocap/testing/matchers.h"
#include "mocap/testing/shared_data.h"

namespace mocap {
namespace {

using ::testing::HasSubstr;
using testing::RotationNear;
using ::testing::StartsWith;

constexpr double kTol = 1e-9;

Eigen::Quaterniond Rot(int axis, double deg) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(DegToRad(deg), Eigen::Vector3d::Unit(axis)));
}
constexpr int kX = 0;
constexpr int kY = 1;
constexpr int kZ = 2;

LoadedMotion ParseOk(const std::string& text,
                     std::optional<LengthUnit> unit = LengthUnit::kCentimetre) {
  BvhReadOptions options;
  options.length_unit = unit;
  Result<LoadedMotion> loaded = ParseBvh(text, "test.bvh", options);
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  if (!loaded.ok()) return {};
  return std::move(loaded).value();
}

SegmentIndex Find(const Motion& motion, const std::string& name) {
  const std::optional<SegmentIndex> index = motion.skeleton().Find(name);
  EXPECT_TRUE(index.has_value()) << name;
  return index.value_or(SegmentIndex(0));
}

Eigen::Vector3d WorldPosition(const Motion& motion, int frame, const std::string& name) {
  const auto world = ComputeWorldFromSegment(motion, FrameIndex(frame));
  const SegmentIndex index = Find(motion, name);
  EXPECT_TRUE(world[index.value()].has_value());
  return world[index.value()].value_or(RigidTransform()).translation_m();
}

void ExpectNear(const Eigen::Vector3d& actual, const Eigen::Vector3d& expected, double tol = kTol) {
  EXPECT_LT((actual - expected).norm(), tol)
      << "actual " << actual.transpose() << ", expected " << expected.transpose();
}

// A root with six channels, a chain of two joints and an End Site, in cm.
// Frame 0 translates the root to (1, 2, 3) m and turns Spine 90 degrees
// about Z; frame 1 turns the root 90 degrees about Y and Spine 90 degrees
// about X.
constexpr const char* kChain =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "  OFFSET 0 0 0\n"
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "  JOINT Spine\n"
    "  {\n"
    "    OFFSET 0 10 0\n"
    "    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    JOINT Head\n"
    "    {\n"
    "      OFFSET 0 10 0\n"
    "      CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "      End Site\n"
    "      {\n"
    "        OFFSET 0 5 0\n"
    "      }\n"
    "    }\n"
    "  }\n"
    "}\n"
    "MOTION\n"
    "Frames: 2\n"
    "Frame Time: 0.0333333\n"
    "100 200 300 0 0 0 90 0 0 0 0 0\n"
    "0 0 0 0 0 90 0 90 0 0 0 0\n";

TEST(BvhTest, ChainWorldPositionsMatchHandComputedValues) {
  const LoadedMotion loaded = ParseOk(kChain);
  const Motion& motion = loaded.motion;
  EXPECT_EQ(loaded.format, MotionFormat::kBvh);
  EXPECT_EQ(loaded.angle_unit, "degrees");
  EXPECT_EQ(loaded.length_unit, "cm");
  EXPECT_TRUE(loaded.warnings.empty());
  EXPECT_EQ(motion.up_axis(), Axis::kY);
  ASSERT_EQ(motion.num_segments(), 4);
  ASSERT_EQ(motion.num_frames(), 2);
  EXPECT_DOUBLE_EQ(motion.frame_rate_hz(), 30.0);

  ExpectNear(WorldPosition(motion, 0, "Hips"), {1.0, 2.0, 3.0});
  ExpectNear(WorldPosition(motion, 0, "Spine"), {1.0, 2.1, 3.0});
  // Rz(90) maps +Y to -X.
  ExpectNear(WorldPosition(motion, 0, "Head"), {0.9, 2.1, 3.0});
  ExpectNear(WorldPosition(motion, 0, "Head_end"), {0.85, 2.1, 3.0});

  // Ry(90) * Rx(90) maps +Y to +Z and then to +X.
  ExpectNear(WorldPosition(motion, 1, "Hips"), {0.0, 0.0, 0.0});
  ExpectNear(WorldPosition(motion, 1, "Spine"), {0.0, 0.1, 0.0});
  ExpectNear(WorldPosition(motion, 1, "Head"), {0.1, 0.1, 0.0});
  ExpectNear(WorldPosition(motion, 1, "Head_end"), {0.15, 0.1, 0.0});
}

TEST(BvhTest, BasePoseIsOffsetsInMetres) {
  const LoadedMotion loaded = ParseOk(kChain);
  const Skeleton& skeleton = loaded.motion.skeleton();
  const Segment& spine = skeleton.segment(Find(loaded.motion, "Spine"));
  EXPECT_EQ(spine.parent, Find(loaded.motion, "Hips"));
  ExpectNear(spine.parent_from_segment_base.translation_m(), {0.0, 0.1, 0.0});
  EXPECT_THAT(spine.parent_from_segment_base.rotation(),
              RotationNear(Eigen::Quaterniond::Identity(), 1e-9));
  EXPECT_FALSE(skeleton.segment(Find(loaded.motion, "Hips")).parent.valid());
}

// Joint A lists Z X Y, joint B lists X Y Z, with the same non-commuting
// angles: a reader that applies one order to every joint gets one of them
// wrong.
TEST(BvhTest, EveryJointUsesItsOwnChannelOrder) {
  const std::string text =
      "HIERARCHY\n"
      "ROOT A\n"
      "{\n"
      "  OFFSET 0 0 0\n"
      "  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  JOINT B\n"
      "  {\n"
      "    OFFSET 0 10 0\n"
      "    CHANNELS 3 Xrotation Yrotation Zrotation\n"
      "    JOINT C\n"
      "    {\n"
      "      OFFSET 0 10 0\n"
      "      CHANNELS 3 Yrotation Zrotation Xrotation\n"
      "    }\n"
      "  }\n"
      "}\n"
      "MOTION\n"
      "Frames: 1\n"
      "Frame Time: 0.01\n"
      "30 40 50 30 40 50 30 40 50\n";
  const LoadedMotion loaded = ParseOk(text);
  const Motion& motion = loaded.motion;
  const Eigen::Quaterniond a = Rot(kZ, 30) * Rot(kX, 40) * Rot(kY, 50);
  const Eigen::Quaterniond b = Rot(kX, 30) * Rot(kY, 40) * Rot(kZ, 50);
  const Eigen::Quaterniond c = Rot(kY, 30) * Rot(kZ, 40) * Rot(kX, 50);
  // The orders really disagree for these angles.
  ASSERT_GT(a.angularDistance(b), 0.1);
  EXPECT_THAT(motion.parent_from_segment(FrameIndex(0), Find(motion, "A")).rotation(),
              RotationNear(a, 1e-9));
  EXPECT_THAT(motion.parent_from_segment(FrameIndex(0), Find(motion, "B")).rotation(),
              RotationNear(b, 1e-9));
  EXPECT_THAT(motion.parent_from_segment(FrameIndex(0), Find(motion, "C")).rotation(),
              RotationNear(c, 1e-9));
  // Same through the library's Euler helper: ZXY means Rz * Rx * Ry.
  EXPECT_THAT(
      motion.parent_from_segment(FrameIndex(0), Find(motion, "A")).rotation(),
      RotationNear(RotationFromEuler(EulerOrder::kZXY, {DegToRad(30), DegToRad(40), DegToRad(50)}),
                   1e-9));
}

TEST(BvhTest, SixChannelChildAddsPositionsToOffsetInAnyOrder) {
  const std::string text =
      "HIERARCHY\n"
      "ROOT Root\n"
      "{\n"
      "  OFFSET 1 2 3\n"
      "  CHANNELS 3 Xposition Yposition Zposition\n"
      "  JOINT Child\n"
      "  {\n"
      "    OFFSET 10 20 30\n"
      "    CHANNELS 6 Zrotation Xposition Yrotation Yposition Xrotation "
      "Zposition\n"
      "  }\n"
      "}\n"
      "MOTION\n"
      "Frames: 1\n"
      "Frame Time: 0.01\n"
      "100 200 300 15 1 25 2 35 3\n";
  const LoadedMotion loaded = ParseOk(text);
  const Motion& motion = loaded.motion;
  const RigidTransform& root = motion.parent_from_segment(FrameIndex(0), Find(motion, "Root"));
  ExpectNear(root.translation_m(), {1.01, 2.02, 3.03});
  EXPECT_THAT(root.rotation(), RotationNear(Eigen::Quaterniond::Identity(), 1e-9));
  const RigidTransform& child = motion.parent_from_segment(FrameIndex(0), Find(motion, "Child"));
  ExpectNear(child.translation_m(), {0.11, 0.22, 0.33});
  EXPECT_THAT(child.rotation(), RotationNear(Rot(kZ, 15) * Rot(kY, 25) * Rot(kX, 35), 1e-9));
}

TEST(BvhTest, JointsWithFewOrNoChannels) {
  const std::string text =
      "HIERARCHY\n"
      "ROOT Root\n"
      "{\n"
      "  OFFSET 0 0 0\n"
      "  CHANNELS 1 Yrotation\n"
      "  JOINT Fixed\n"
      "  {\n"
      "    OFFSET 0 10 0\n"
      "    CHANNELS 0\n"
      "    JOINT Bare\n"
      "    {\n"
      "      OFFSET 0 10 0\n"
      "      CHANNELS 2 Xrotation Zrotation\n"
      "    }\n"
      "  }\n"
      "}\n"
      "MOTION\n"
      "Frames: 1\n"
      "Frame Time: 0.01\n"
      "90 20 30\n";
  const LoadedMotion loaded = ParseOk(text);
  const Motion& motion = loaded.motion;
  EXPECT_THAT(motion.parent_from_segment(FrameIndex(0), Find(motion, "Root")).rotation(),
              RotationNear(Rot(kY, 90), 1e-9));
  const RigidTransform& fixed = motion.parent_from_segment(FrameIndex(0), Find(motion, "Fixed"));
  ExpectNear(fixed.translation_m(), {0.0, 0.1, 0.0});
  EXPECT_THAT(fixed.rotation(), RotationNear(Eigen::Quaterniond::Identity(), 1e-9));
  EXPECT_THAT(motion.parent_from_segment(FrameIndex(0), Find(motion, "Bare")).rotation(),
              RotationNear(Rot(kX, 20) * Rot(kZ, 30), 1e-9));
}

TEST(BvhTest, EndSitesAreNamedAfterTheirParent) {
  const std::string text =
      "HIERARCHY\n"
      "ROOT Root\n"
      "{\n"
      "  OFFSET 0 0 0\n"
      "  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  End Site\n"
      "  {\n"
      "    OFFSET 1 0 0\n"
      "  }\n"
      "  End Site\n"
      "  {\n"
      "    OFFSET 0 0 2\n"
      "  }\n"
      "}\n"
      "MOTION\n"
      "Frames: 3\n"
      "Frame Time: 0.01\n"
      "0 0 0\n"
      "0 90 0\n"
      "0 0 90\n";
  const LoadedMotion loaded = ParseOk(text);
  const Motion& motion = loaded.motion;
  ASSERT_EQ(motion.num_segments(), 3);
  const Segment& first = motion.skeleton().segment(Find(motion, "Root_end"));
  EXPECT_TRUE(first.end_site);
  EXPECT_EQ(first.parent, Find(motion, "Root"));
  ExpectNear(first.parent_from_segment_base.translation_m(), {0.01, 0.0, 0.0});
  const Segment& second = motion.skeleton().segment(Find(motion, "Root_end2"));
  EXPECT_TRUE(second.end_site);
  EXPECT_FALSE(motion.skeleton().segment(Find(motion, "Root")).end_site);
  // End Sites keep their base pose at every frame and move with the parent.
  for (int f = 0; f < 3; ++f) {
    ExpectNear(motion.parent_from_segment(FrameIndex(f), Find(motion, "Root_end")).translation_m(),
               {0.01, 0.0, 0.0});
  }
  ExpectNear(WorldPosition(motion, 2, "Root_end"), {0.0, 0.0, -0.01});
}

std::string ReplaceAll(std::string text, const std::string& from, const std::string& to) {
  std::size_t pos = 0;
  while ((pos = text.find(from, pos)) != std::string::npos) {
    text.replace(pos, from.size(), to);
    pos += to.size();
  }
  return text;
}

void ExpectSameMotion(const Motion& a, const Motion& b) {
  ASSERT_EQ(a.num_segments(), b.num_segments());
  ASSERT_EQ(a.num_frames(), b.num_frames());
  EXPECT_EQ(a.frame_rate_hz(), b.frame_rate_hz());
  for (int s = 0; s < a.num_segments(); ++s) {
    EXPECT_EQ(a.skeleton().segments()[s].name, b.skeleton().segments()[s].name);
    for (int f = 0; f < a.num_frames(); ++f) {
      const RigidTransform& ta = a.parent_from_segment(FrameIndex(f), SegmentIndex(s));
      const RigidTransform& tb = b.parent_from_segment(FrameIndex(f), SegmentIndex(s));
      ExpectNear(ta.translation_m(), tb.translation_m());
      EXPECT_THAT(ta.rotation(), RotationNear(tb.rotation(), 1e-9));
    }
  }
}

TEST(BvhTest, CrlfAndMixedLineEndingsReadTheSame) {
  const LoadedMotion lf = ParseOk(kChain);
  const std::string crlf = ReplaceAll(kChain, "\n", "\r\n");
  ExpectSameMotion(ParseOk(crlf).motion, lf.motion);
  // As in the CMU sample: CRLF in the hierarchy, LF in the motion section.
  std::string mixed = kChain;
  const std::size_t motion_at = mixed.find("MOTION");
  mixed = ReplaceAll(mixed.substr(0, motion_at), "\n", "\r\n") + mixed.substr(motion_at);
  ExpectSameMotion(ParseOk(mixed).motion, lf.motion);
  // Lone CR line ends (old Mac writers).
  ExpectSameMotion(ParseOk(ReplaceAll(kChain, "\n", "\r")).motion, lf.motion);
}

TEST(BvhTest, TokensMaySplitAcrossLinesAndBracesMayBeGlued) {
  const std::string text =
      "HIERARCHY ROOT Hips{OFFSET 0 0\n"
      "0 CHANNELS 6 Xposition Yposition Zposition\n"
      "  Zrotation Xrotation Yrotation JOINT\n"
      "Spine {\tOFFSET 0 10 0 CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "JOINT Head{ OFFSET 0 10 0\n"
      "CHANNELS 3 Zrotation Xrotation Yrotation End Site { OFFSET 0 5 0 } } "
      "}}\n"
      "MOTION Frames:2\n"
      "Frame Time:0.0333333\n"
      "\n"
      "100 200 300 0 0 0 90 0 0 0 0 0   \n"
      "\t0 0 0 0 0 90 0 90 0 0 0 0\n"
      "\n"
      "\n";
  ExpectSameMotion(ParseOk(text).motion, ParseOk(kChain).motion);
}

TEST(BvhTest, KeywordsAndChannelNamesAreCaseInsensitive) {
  std::string text = ReplaceAll(kChain, "Zrotation", "ZROTATION");
  text = ReplaceAll(text, "Xposition", "XPosition");
  text = ReplaceAll(text, "End Site", "end site");
  text = ReplaceAll(text, "OFFSET", "Offset");
  ExpectSameMotion(ParseOk(text).motion, ParseOk(kChain).motion);
}

TEST(BvhTest, SeveralRoots) {
  const std::string text =
      "HIERARCHY\n"
      "ROOT A\n{\n OFFSET 1 0 0\n CHANNELS 1 Xposition\n}\n"
      "ROOT B\n{\n OFFSET 0 1 0\n CHANNELS 1 Yposition\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.01\n"
      "5 7\n";
  const LoadedMotion loaded = ParseOk(text, LengthUnit::kMetre);
  const Motion& motion = loaded.motion;
  ASSERT_EQ(motion.skeleton().Roots().size(), 2u);
  ExpectNear(WorldPosition(motion, 0, "A"), {6.0, 0.0, 0.0});
  ExpectNear(WorldPosition(motion, 0, "B"), {0.0, 8.0, 0.0});
}

TEST(BvhTest, NoFramesIsASkeletonOnly) {
  std::string text = kChain;
  text = text.substr(0, text.find("Frames: 2")) + "Frames: 0\nFrame Time: 0.01\n";
  const LoadedMotion loaded = ParseOk(text);
  EXPECT_EQ(loaded.motion.num_frames(), 0);
  EXPECT_EQ(loaded.motion.num_segments(), 4);
}

TEST(BvhTest, ExplicitUnitScalesOffsetsAndPositions) {
  const LoadedMotion mm = ParseOk(kChain, LengthUnit::kMillimetre);
  EXPECT_EQ(mm.length_unit, "mm");
  ExpectNear(WorldPosition(mm.motion, 0, "Hips"), {0.1, 0.2, 0.3});
  ExpectNear(WorldPosition(mm.motion, 0, "Head_end"), {0.085, 0.21, 0.3});
  const LoadedMotion cmu = ParseOk(kChain, LengthUnit::kCmuAsf);
  EXPECT_EQ(cmu.length_unit, "cmu");
  ExpectNear(WorldPosition(cmu.motion, 0, "Spine"), Eigen::Vector3d(100, 210, 300) * 0.0254 / 0.45);
}

// kChain with its two bones of 10 file units replaced by `bone_length`, so
// that its base pose is 2 * bone_length + 5 file units high.
std::string ScaledChain(const std::string& bone_length) {
  return ReplaceAll(kChain, "OFFSET 0 10 0", "OFFSET 0 " + bone_length + " 0");
}

TEST(BvhTest, GuessesUnitFromHeightAndWarns) {
  // Heights 10 + 10 + 5 = 25 file units: CMU units (1.4 m).
  const LoadedMotion cmu = ParseOk(kChain, std::nullopt);
  EXPECT_THAT(cmu.length_unit, StartsWith("cmu (guessed from height 25"));
  ASSERT_EQ(cmu.warnings.size(), 1u);
  EXPECT_THAT(cmu.warnings[0], HasSubstr("guessed 'cmu'"));
  EXPECT_THAT(cmu.warnings[0], HasSubstr("BvhReadOptions::length_unit"));
  ExpectNear(WorldPosition(cmu.motion, 0, "Spine"), Eigen::Vector3d(100, 210, 300) * 0.0254 / 0.45);

  // 70 + 70 + 5 = 145: centimetres.
  const LoadedMotion cm = ParseOk(ScaledChain("70"), std::nullopt);
  EXPECT_THAT(cm.length_unit, StartsWith("cm (guessed"));
  ExpectNear(WorldPosition(cm.motion, 0, "Spine"), {1.0, 2.7, 3.0});

  // 700 + 700 + 5 = 1405: millimetres.
  const LoadedMotion mm = ParseOk(ScaledChain("700"), std::nullopt);
  EXPECT_THAT(mm.length_unit, StartsWith("mm (guessed"));

  // 0.7 + 0.7 + 5: 6.4 fits nothing; centimetres with a warning.
  const LoadedMotion none = ParseOk(ScaledChain("0.7"), std::nullopt);
  EXPECT_THAT(none.length_unit, StartsWith("cm (default"));
  ASSERT_EQ(none.warnings.size(), 1u);
  EXPECT_THAT(none.warnings[0], HasSubstr("assumed 'cm'"));
}

TEST(BvhTest, GuessLengthUnitFromHeightRanges) {
  EXPECT_EQ(GuessLengthUnitFromHeight(1.7), LengthUnit::kMetre);
  EXPECT_EQ(GuessLengthUnitFromHeight(0.5), LengthUnit::kMetre);
  EXPECT_EQ(GuessLengthUnitFromHeight(3.0), LengthUnit::kMetre);
  EXPECT_EQ(GuessLengthUnitFromHeight(9.0), LengthUnit::kCmuAsf);
  EXPECT_EQ(GuessLengthUnitFromHeight(31.0), LengthUnit::kCmuAsf);
  EXPECT_EQ(GuessLengthUnitFromHeight(49.9), LengthUnit::kCmuAsf);
  EXPECT_EQ(GuessLengthUnitFromHeight(50.0), LengthUnit::kCentimetre);
  EXPECT_EQ(GuessLengthUnitFromHeight(170.0), LengthUnit::kCentimetre);
  EXPECT_EQ(GuessLengthUnitFromHeight(300.0), LengthUnit::kCentimetre);
  EXPECT_EQ(GuessLengthUnitFromHeight(500.0), LengthUnit::kMillimetre);
  EXPECT_EQ(GuessLengthUnitFromHeight(1700.0), LengthUnit::kMillimetre);
  EXPECT_EQ(GuessLengthUnitFromHeight(3000.0), LengthUnit::kMillimetre);
  for (double h : {0.0, 0.3, 5.0, 400.0, 5000.0, -1.0, std::nan("")}) {
    EXPECT_EQ(GuessLengthUnitFromHeight(h), std::nullopt) << h;
  }
}

TEST(BvhTest, FrameRateRoundsToAWholeNumberOnlyWhenClose) {
  auto rate = [](const std::string& frame_time) {
    const std::string text =
        ReplaceAll(kChain, "Frame Time: 0.0333333", "Frame Time: " + frame_time);
    return ParseOk(text).motion.frame_rate_hz();
  };
  EXPECT_EQ(rate(".0083333"), 120.0);
  EXPECT_EQ(rate("0.0166667"), 60.0);
  EXPECT_EQ(rate("0.04"), 25.0);
  EXPECT_EQ(rate("1e-2"), 100.0);
  EXPECT_NEAR(rate("0.011"), 1.0 / 0.011, 1e-9);      // 90.909 Hz
  EXPECT_NEAR(rate("0.00834"), 1.0 / 0.00834, 1e-9);  // 0.07% off 120
  EXPECT_NEAR(rate("3"), 1.0 / 3.0, 1e-12);
}

// ---- The real CMU sample ----

// Fields of line `line_number` (1-based) of a file.
std::vector<double> NumbersOnLine(const std::filesystem::path& path, int line_number) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  for (int i = 0; i < line_number; ++i) std::getline(in, line);
  std::istringstream fields(line);
  std::vector<double> values;
  double value = 0.0;
  while (fields >> value) values.push_back(value);
  return values;
}

int CountOccurrences(const std::filesystem::path& path, const std::string& word) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  int count = 0;
  for (std::size_t pos = s.find(word); pos != std::string::npos; pos = s.find(word, pos + 1)) {
    ++count;
  }
  return count;
}

TEST(BvhTest, ReadsCmuSample) {
  MOCAP_SHARED_DATA_OR_SKIP(path, "cmu_bvh/131_01.bvh");
  const Result<LoadedMotion> loaded = ReadBvh(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Motion& motion = loaded->motion;
  const int end_sites = CountOccurrences(path, "End Site");
  EXPECT_EQ(end_sites, 7);
  int joints = 0;
  int end_site_segments = 0;
  for (const Segment& segment : motion.skeleton().segments()) {
    if (segment.end_site) {
      ++end_site_segments;
      EXPECT_THAT(segment.name, ::testing::EndsWith("_end"));
    } else {
      ++joints;
    }
  }
  EXPECT_EQ(joints, 31);
  EXPECT_EQ(end_site_segments, end_sites);
  EXPECT_EQ(motion.num_frames(), 994);
  EXPECT_EQ(motion.frame_rate_hz(), 120.0);
  EXPECT_EQ(motion.up_axis(), Axis::kY);
  EXPECT_THAT(loaded->length_unit, StartsWith("cmu (guessed"));
  EXPECT_EQ(loaded->warnings.size(), 1u);

  const double m_per_unit = 0.0254 / 0.45;
  const SegmentIndex hips = Find(motion, "Hips");
  EXPECT_FALSE(motion.skeleton().segment(hips).parent.valid());
  ExpectNear(motion.parent_from_segment(FrameIndex(0), hips).translation_m(),
             Eigen::Vector3d(5.2300, 16.9002, -33.8986) * m_per_unit, 1e-12);

  // Line 188 is frame 0. Hips has six channels (ZYX rotations), every other
  // joint three, in skeleton order; LeftShoulder and its arm are ZXY.
  const std::vector<double> row = NumbersOnLine(path, 188);
  ASSERT_EQ(row.size(), 6u + 3u * 30u);
  EXPECT_THAT(motion.parent_from_segment(FrameIndex(0), hips).rotation(),
              RotationNear(Rot(kZ, row[3]) * Rot(kY, row[4]) * Rot(kX, row[5]), 1e-9));
  auto column = [&](const std::string& name) {
    int ordinal = 0;  // among joints with channels, skeleton order
    for (const Segment& segment : motion.skeleton().segments()) {
      if (segment.name == name) break;
      if (!segment.end_site) ++ordinal;
    }
    return 6 + 3 * (ordinal - 1);
  };
  for (const std::string name : {"LeftShoulder", "RightElbow", "lhand"}) {
    const int c = column(name);
    const Eigen::Quaterniond zxy = Rot(kZ, row[c]) * Rot(kX, row[c + 1]) * Rot(kY, row[c + 2]);
    const Eigen::Quaterniond zyx = Rot(kZ, row[c]) * Rot(kY, row[c + 1]) * Rot(kX, row[c + 2]);
    const Eigen::Quaterniond actual =
        motion.parent_from_segment(FrameIndex(0), Find(motion, name)).rotation();
    EXPECT_THAT(actual, RotationNear(zxy, 1e-9));
    if (zxy.angularDistance(zyx) > 1e-6) {
      EXPECT_GT(actual.angularDistance(zyx), 1e-6) << name;
    }
  }
  for (const std::string name : {"LeftHip", "LeftKnee", "Chest"}) {
    const int c = column(name);
    EXPECT_THAT(motion.parent_from_segment(FrameIndex(0), Find(motion, name)).rotation(),
                RotationNear(Rot(kZ, row[c]) * Rot(kY, row[c + 1]) * Rot(kX, row[c + 2]), 1e-9));
  }
  // In CMU units the subject stands plausibly at frame 0: toes at the floor,
  // the head's End Site (mid-head, not the crown) at about 1.45 m.
  const auto world = ComputeWorldFromSegment(motion, FrameIndex(0));
  const double head_y = world[Find(motion, "Head_end").value()]->translation_m().y();
  const double toe_y = world[Find(motion, "LeftToe_end").value()]->translation_m().y();
  EXPECT_GT(toe_y, -0.05);
  EXPECT_LT(toe_y, 0.15);
  EXPECT_GT(head_y, 1.3);
  EXPECT_LT(head_y, 2.0);
}

TEST(BvhTest, ReadMissingFileIsNotFound) {
  const Result<LoadedMotion> loaded = ReadBvh("/nonexistent/walk.bvh");
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), ErrorCode::kNotFound);
}

// ---- Errors ----

// A small valid file whose lines the error tests replace one at a time.
//  1 HIERARCHY          8     OFFSET 0 10 0       15 }
//  2 ROOT Hips          9     CHANNELS 3 ...      16 MOTION
//  3 {                 10     End Site            17 Frames: 2
//  4   OFFSET 0 0 0    11     {                   18 Frame Time: 0.04
//  5   CHANNELS 6 ...  12       OFFSET 0 5 0      19 row 0
//  6   JOINT Spine     13     }                   20 row 1
//  7   {               14   }
const std::vector<std::string> kBaseLines = {
    "HIERARCHY",
    "ROOT Hips",
    "{",
    "  OFFSET 0 0 0",
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    "  JOINT Spine",
    "  {",
    "    OFFSET 0 10 0",
    "    CHANNELS 3 Zrotation Xrotation Yrotation",
    "    End Site",
    "    {",
    "      OFFSET 0 5 0",
    "    }",
    "  }",
    "}",
    "MOTION",
    "Frames: 2",
    "Frame Time: 0.04",
    "1 2 3 4 5 6 7 8 9",
    "9 8 7 6 5 4 3 2 1",
};

std::string Join(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  return text;
}

// The base file with line `line_number` (1-based) replaced.
std::string WithLine(int line_number, const std::string& replacement) {
  std::vector<std::string> lines = kBaseLines;
  lines.at(line_number - 1) = replacement;
  return Join(lines);
}

// The first `count` lines of the base file.
std::string FirstLines(int count) {
  return Join(std::vector<std::string>(kBaseLines.begin(), kBaseLines.begin() + count));
}

// 1-based line of the "Frames:" header.
int LineOfFrames(const std::string& text) {
  const std::size_t pos = text.find("Frames:");
  return 1 +
         static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

void ExpectParseError(const std::string& text, int line, const std::string& what) {
  const Result<LoadedMotion> loaded = ParseBvh(text, "bad.bvh");
  ASSERT_FALSE(loaded.ok()) << "parsed:\n" << text;
  EXPECT_EQ(loaded.status().code(), ErrorCode::kParseError);
  EXPECT_THAT(loaded.status().message(), StartsWith("bad.bvh:" + std::to_string(line) + ": "));
  EXPECT_THAT(loaded.status().message(), HasSubstr(what));
}

TEST(BvhErrorTest, BaseFileIsValid) {
  const LoadedMotion loaded = ParseOk(Join(kBaseLines));
  EXPECT_EQ(loaded.motion.num_frames(), 2);
}

TEST(BvhErrorTest, MissingHierarchy) {
  ExpectParseError(WithLine(1, "HIERARCH"), 1, "expected HIERARCHY");
  ExpectParseError(WithLine(2, "BONE Hips"), 2, "expected ROOT");
  const Result<LoadedMotion> empty = ParseBvh("", "bad.bvh");
  ASSERT_FALSE(empty.ok());
  EXPECT_THAT(empty.status().message(), HasSubstr("unexpected end of file"));
}

TEST(BvhErrorTest, MissingBraceAfterName) {
  ExpectParseError(WithLine(7, "("), 7, "expected '{' after JOINT 'Spine'");
  ExpectParseError(WithLine(6, "  JOINT"), 7, "expected a name after JOINT");
}

TEST(BvhErrorTest, MissingOffset) {
  ExpectParseError(WithLine(8, ""), 10, "expected OFFSET in JOINT 'Spine'");
  ExpectParseError(WithLine(12, "  CHANNELS 0"), 12, "expected OFFSET in End Site");
}

TEST(BvhErrorTest, NonNumericOffset) {
  ExpectParseError(WithLine(8, "OFFSET 0 ten 0"), 8, "expected the OFFSET y value, got 'ten'");
  ExpectParseError(WithLine(4, "OFFSET 0 0 nan"), 4, "OFFSET z value");
}

TEST(BvhErrorTest, UnknownChannelName) {
  ExpectParseError(WithLine(9, "CHANNELS 3 Zrotation Xrotation Wrotation"), 9,
                   "channel name 3 of 3 (CHANNELS at line 9)");
}

TEST(BvhErrorTest, ChannelCountMismatch) {
  // Fewer names than declared: the next keyword is read as a channel name.
  ExpectParseError(WithLine(9, "CHANNELS 4 Zrotation Xrotation Yrotation"), 10,
                   "expected channel name 4 of 4 (CHANNELS at line 9)");
  // More names than declared.
  ExpectParseError(WithLine(9, "CHANNELS 2 Zrotation Xrotation Yrotation"), 9,
                   "more channel names than CHANNELS declared for 'Spine'");
  ExpectParseError(WithLine(9, "CHANNELS 7 Zrotation Xrotation Yrotation"), 9, "expected 0 to 6");
  ExpectParseError(WithLine(9, "CHANNELS -1"), 9, "expected 0 to 6");
  ExpectParseError(WithLine(9, "CHANNELS three Zrotation"), 9, "expected a channel count");
  ExpectParseError(WithLine(9, "CHANNELS 3 Zrotation Xrotation Zrotation"), 9, "listed twice");
}

TEST(BvhErrorTest, DuplicateJointName) {
  ExpectParseError(WithLine(6, "JOINT Hips"), 6, "duplicate segment name 'Hips'");
}

TEST(BvhErrorTest, BadEndSite) {
  ExpectParseError(WithLine(10, "End Sight"), 10, "expected Site after End");
  ExpectParseError(WithLine(13, "    OFFSET 1 1 1"), 13,
                   "expected '}' closing End Site (opened at line 10)");
}

TEST(BvhErrorTest, UnexpectedEndOfFileInHierarchy) {
  ExpectParseError(FirstLines(13), 13,
                   "unexpected end of file, expected JOINT, End Site or '}' "
                   "closing 'Spine' (opened at line 6)");
  ExpectParseError(FirstLines(15), 15, "unexpected end of file, expected ROOT or MOTION");
  ExpectParseError(FirstLines(16), 16, "unexpected end of file, expected 'Frames:'");
  ExpectParseError(FirstLines(17), 17, "unexpected end of file, expected Frame");
  ExpectParseError(FirstLines(11), 11, "unexpected end of file, expected OFFSET");
  ExpectParseError(FirstLines(3), 3, "unexpected end of file, expected OFFSET");
}

TEST(BvhErrorTest, UnclosedBlockBeforeMotion) {
  std::vector<std::string> lines = kBaseLines;
  lines.erase(lines.begin() + 14);  // the root's closing brace
  ExpectParseError(Join(lines), 15,
                   "expected JOINT, End Site or '}' closing 'Hips' (opened at "
                   "line 2), got 'MOTION'");
}

TEST(BvhErrorTest, BadFramesHeader) {
  ExpectParseError(WithLine(17, "Frames: -2"), 17, "negative");
  ExpectParseError(WithLine(17, "Frames: two"), 17, "expected a whole frame count");
  ExpectParseError(WithLine(17, "Frames: 2.5"), 17, "expected a whole frame count");
  ExpectParseError(WithLine(17, "Frame: 2"), 17, "expected 'Frames:' after MOTION");
}

TEST(BvhErrorTest, BadFrameTime) {
  ExpectParseError(WithLine(18, "Frame Time: 0"), 18, "not a positive time");
  ExpectParseError(WithLine(18, "Frame Time: -0.01"), 18, "not a positive time");
  // Underflows to a subnormal or zero: rejected one way or the other.
  ExpectParseError(WithLine(18, "Frame Time: 1e-320"), 18, "'1e-320'");
  ExpectParseError(WithLine(18, "Frame Time: fast"), 18, "expected the frame time in seconds");
  ExpectParseError(WithLine(18, "Frame Time: inf"), 18, "expected the frame time in seconds");
  ExpectParseError(WithLine(18, "Frame Rate: 0.04"), 18, "expected 'Frame Time:'");
  ExpectParseError(WithLine(18, "Frame Time: 0.04 1 2"), 18,
                   "expected the end of the Frame Time: line, got '1'");
}

TEST(BvhErrorTest, WrongValueCountInRow) {
  ExpectParseError(WithLine(19, "1 2 3 4 5 6 7 8"), 19,
                   "expected 9 values in frame 0 (one per channel), got 8");
  ExpectParseError(WithLine(20, "1 2 3 4 5 6 7 8 9 10"), 20,
                   "expected 9 values in frame 1 (one per channel), got 10");
}

TEST(BvhErrorTest, NonNumericValueInRow) {
  ExpectParseError(WithLine(20, "1 2 x 4 5 6 7 8 9"), 20,
                   "expected a number as value 3 of frame 1, got 'x'");
  ExpectParseError(WithLine(19, "1 2 3 4 5 6 7 8 nan"), 19, "got 'nan'");
  ExpectParseError(WithLine(19, std::string("1 2 3 4 5 6 7 8 \x01")), 19, "got '\\x01'");
}

TEST(BvhErrorTest, TruncatedRows) {
  ExpectParseError(WithLine(17, "Frames: 3"), 17,
                   "truncated file: Frames: 3 declared here, but only 2 frame "
                   "rows follow");
  // A huge header number must neither reserve memory nor crash.
  ExpectParseError(WithLine(17, "Frames: 999999999999"), 17, "truncated file");
  ExpectParseError(WithLine(17, "Frames: 99999999999999999999999"), 17,
                   "expected a whole frame count");
}

TEST(BvhErrorTest, MoreRowsThanDeclared) {
  ExpectParseError(WithLine(17, "Frames: 1"), 20, "more frame rows than Frames: 1");
  // Blank lines after the last row are not rows.
  ParseOk(Join(kBaseLines) + "\n  \n\r\n");
}

TEST(BvhErrorTest, FramesWithoutChannels) {
  const std::string text =
      "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\n}\nMOTION\nFrames: 5\n"
      "Frame Time: 0.01\n\n\n\n\n\n";
  ExpectParseError(text, 7, "declares no channels");
}

// ---- Strict ends and bounded memory (issue 15) ----

bool HasWarning(const LoadedMotion& loaded, const std::string& what) {
  for (const std::string& warning : loaded.warnings) {
    if (warning.find(what) != std::string::npos) return true;
  }
  return false;
}

constexpr const char* kCutWarning =
    "the file ends without a newline inside the motion data; its last value "
    "may be cut";

TEST(BvhErrorTest, FileEndingInsideTheLastNumberWarnsWithFileAndLine) {
  std::string text = Join(kBaseLines);
  text.pop_back();  // "... 2 1" without its newline: the 1 may be cut
  const LoadedMotion cut = ParseOk(text);
  EXPECT_EQ(cut.motion.num_frames(), 2);
  EXPECT_TRUE(HasWarning(cut, "test.bvh:20: " + std::string(kCutWarning) + " (read as '1')"))
      << ::testing::PrintToString(cut.warnings);
  // The cut of "-16.7771" that reads as a shorter number.
  const std::string whole_last = WithLine(20, "9 8 7 6 5 4 3 2 -16.7771");
  const LoadedMotion shorter = ParseOk(whole_last.substr(0, whole_last.size() - 3));
  EXPECT_TRUE(
      HasWarning(shorter, "test.bvh:20: " + std::string(kCutWarning) + " (read as '-16.77')"))
      << ::testing::PrintToString(shorter.warnings);
  // Whole files, with a final newline (LF, CRLF or CR) or a final blank, are
  // not warned about.
  for (const std::string& whole :
       {Join(kBaseLines), ReplaceAll(Join(kBaseLines), "\n", "\r\n"),
        ReplaceAll(Join(kBaseLines), "\n", "\r"), text + " ", text + "\n\n  "}) {
    EXPECT_FALSE(HasWarning(ParseOk(whole), "without a newline")) << whole;
  }
}

TEST(BvhErrorTest, NumberCutSoThatItNoLongerParsesIsAnError) {
  for (const char* cut : {"1.5e", "1.5e-", "-", "+", ".", "1e+"}) {
    std::string text = WithLine(20, std::string("9 8 7 6 5 4 3 2 ") + cut);
    text.pop_back();
    ExpectParseError(text, 20, "expected a number as value 9 of frame 1");
  }
}

TEST(BvhErrorTest, DeclaredFramesTheFileCannotHoldAreRefusedAtTheHeader) {
  // 9 values per row take at least 18 bytes; the base file is 311 bytes.
  ExpectParseError(WithLine(17, "Frames: 100000000"), 17, "-byte file can hold at most ");
  ExpectParseError(WithLine(17, "Frames: 100000000"), 17, "frame rows of 9 values");
  // Just over what the bytes can hold: refused at the header, before any
  // row is read or anything is sized from the count.
  ExpectParseError(WithLine(17, "Frames: 18"), 17, "can hold at most 17 frame rows");
}

// A root with one channel over a chain of `joints` joints without channels
// and an End Site, and `rows` frame rows of one value: the file of issue 15
// (0.4 MB) that made a 400 MB motion.
std::string TinyRowsUnderLargeHierarchy(int joints, int rows) {
  std::string text = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Xposition\n";
  for (int j = 0; j < joints; ++j) {
    text += "JOINT J" + std::to_string(j) + "\n{\nOFFSET 0 1 0\nCHANNELS 0\n";
  }
  text += "End Site\n{\nOFFSET 0 1 0\n}\n";
  for (int j = 0; j <= joints; ++j) text += "}\n";
  text += "MOTION\nFrames: " + std::to_string(rows) + "\nFrame Time: 0.01\n";
  for (int r = 0; r < rows; ++r) text += "0\n";
  return text;
}

TEST(BvhErrorTest, MotionSizeIsBoundedByTheFileSize) {
  for (int rows : {10, 1000, 20000, 200000}) {
    const std::string text = TinyRowsUnderLargeHierarchy(30, rows);
    const Result<LoadedMotion> loaded = ParseBvh(text, "rows.bvh");
    if (loaded.ok()) {
      // Samples stored: one RigidTransform each.
      const long long samples =
          static_cast<long long>(loaded->motion.num_frames()) * loaded->motion.num_segments();
      EXPECT_LE(samples, 65536 + static_cast<long long>(text.size()) / 2)
          << rows << " rows, " << text.size() << " bytes";
    } else {
      EXPECT_EQ(loaded.status().code(), ErrorCode::kParseError);
      EXPECT_THAT(loaded.status().message(),
                  StartsWith("rows.bvh:" + std::to_string(LineOfFrames(text)) + ": "));
      EXPECT_THAT(loaded.status().message(), HasSubstr("more motion than this"));
    }
  }
  // The small cases read; the large one is the pathological file.
  EXPECT_TRUE(ParseBvh(TinyRowsUnderLargeHierarchy(30, 1000), "rows.bvh").ok());
  const std::string big = TinyRowsUnderLargeHierarchy(30, 200000);
  EXPECT_GT(big.size(), 400000u);
  ExpectParseError(big, LineOfFrames(big),
                   "Frames: 200000 of 32 segments each (1 channel per row)");
}

// Every prefix of a valid file either parses or fails with a located parse
// error; none may crash or read out of bounds (run under ASan to see).
TEST(BvhErrorTest, EveryTruncationFailsCleanly) {
  for (const std::string& full :
       {Join(kBaseLines), std::string(kChain), ReplaceAll(kChain, "\n", "\r\n")}) {
    int ok = 0;
    for (std::size_t size = 0; size <= full.size(); ++size) {
      const Result<LoadedMotion> loaded =
          ParseBvh(std::string_view(full).substr(0, size), "cut.bvh");
      if (loaded.ok()) {
        ++ok;
        // A prefix cut inside a number that still parses is never silent.
        const char last = size == 0 ? '\n' : full[size - 1];
        if (last != '\n' && last != '\r' && last != ' ') {
          EXPECT_TRUE(HasWarning(*loaded, "cut.bvh:")) << "cut at " << size;
        }
        EXPECT_GE(loaded->motion.num_frames(), 0);
        if (loaded->motion.num_frames() > 0) {
          (void)ComputeWorldFromSegment(loaded->motion, FrameIndex(0));
        }
      } else {
        EXPECT_EQ(loaded.status().code(), ErrorCode::kParseError);
        EXPECT_THAT(loaded.status().message(), StartsWith("cut.bvh"));
      }
    }
    // Only cuts inside or after the last row's final number can succeed.
    EXPECT_GE(ok, 1);
    EXPECT_LT(ok, 40);
  }
}

}  // namespace
}  // namespace mocap
