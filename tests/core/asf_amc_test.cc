#include "mocap/core/asf_amc.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "mocap/core/euler.h"
#include "mocap/core/kinematics.h"
#include "mocap/testing/shared_data.h"

namespace mocap {
namespace {

using ::testing::HasSubstr;

constexpr double kInch = 0.0254;  // metres; `:units length 1`
constexpr double kTol = 1e-9;

// Root plus a two-bone chain. "lower" has a rotated axis frame (C = Rz(90)),
// so its local x axis is the world y axis in the base pose.
constexpr char kChainAsf[] = R"(# test skeleton
:version 1.10
:name test
:units
  mass 1.0
  length 1
  angle deg
:documentation
  free text that is ignored, even begin and end
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    id 1
    name upper
    direction 0 1 0
    length 2
    axis 0 0 0 XYZ
    dof rx ry rz
    limits (-180.0 180.0)
           (-180.0 180.0)
           (-180.0 180.0)
  end
  begin
    id 2
    name lower
    direction 1 0 0
    length 3
    axis 0 0 90 XYZ
    dof rx
    limits (-10.0 170.0)
  end
:hierarchy
  begin
    root upper
    upper lower
  end
)";

// One frame of kChainAsf: root translation (in), root angles, upper angles,
// lower rx (degrees).
std::string ChainAmc(const std::string& root, const std::string& upper, const std::string& lower) {
  return ":FULLY-SPECIFIED\n:DEGREES\n1\nroot " + root + "\nupper " + upper + "\nlower " + lower +
         "\n";
}

LoadedMotion ParseOk(const std::string& asf, const std::string& amc) {
  Result<LoadedMotion> loaded = ParseAsfAmc(asf, "t.asf", amc, "t.amc");
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  if (!loaded.ok()) return {};
  return std::move(loaded).value();
}

// World position of a segment's origin at a frame.
Eigen::Vector3d JointInWorld(const Motion& motion, int frame, const std::string& name) {
  const auto index = motion.skeleton().Find(name);
  EXPECT_TRUE(index.has_value()) << name;
  if (!index) return Eigen::Vector3d::Constant(NAN);
  const auto world = ComputeWorldFromSegment(motion, FrameIndex(frame));
  EXPECT_TRUE(world[index->value()].has_value()) << name;
  if (!world[index->value()]) return Eigen::Vector3d::Constant(NAN);
  return world[index->value()]->translation_m();
}

void ExpectNear(const Eigen::Vector3d& actual, const Eigen::Vector3d& expected, double tol = kTol) {
  EXPECT_LT((actual - expected).norm(), tol)
      << "actual " << actual.transpose() << ", expected " << expected.transpose();
}

// Replaces the first occurrence of `from` (which must exist).
std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

TEST(AsfAmcTest, SkeletonSegmentsParentsFirstWithEndSite) {
  const LoadedMotion loaded = ParseOk(kChainAsf, "");
  const Skeleton& skeleton = loaded.motion.skeleton();
  ASSERT_EQ(skeleton.size(), 4);
  EXPECT_EQ(skeleton.segments()[0].name, "root");
  EXPECT_EQ(skeleton.segments()[1].name, "upper");
  EXPECT_EQ(skeleton.segments()[2].name, "lower");
  EXPECT_EQ(skeleton.segments()[3].name, "lower_end");
  EXPECT_FALSE(skeleton.segments()[0].parent.valid());
  EXPECT_EQ(skeleton.segments()[1].parent, SegmentIndex(0));
  EXPECT_EQ(skeleton.segments()[2].parent, SegmentIndex(1));
  EXPECT_EQ(skeleton.segments()[3].parent, SegmentIndex(2));
  EXPECT_TRUE(skeleton.segments()[3].end_site);
  EXPECT_FALSE(skeleton.segments()[2].end_site);
  EXPECT_NEAR(skeleton.segments()[1].bone_length_m, 2 * kInch, kTol);
  EXPECT_NEAR(skeleton.segments()[2].bone_length_m, 3 * kInch, kTol);
  EXPECT_EQ(loaded.format, MotionFormat::kAsfAmc);
  EXPECT_EQ(loaded.motion.up_axis(), Axis::kY);
  EXPECT_EQ(loaded.angle_unit, "degrees");
  EXPECT_EQ(loaded.motion.num_frames(), 0);
}

TEST(AsfAmcTest, BasePoseJointPositions) {
  // Zero values: the base pose.
  const LoadedMotion loaded = ParseOk(kChainAsf, ChainAmc("0 0 0 0 0 0", "0 0 0", "0"));
  const Motion& m = loaded.motion;
  ASSERT_EQ(m.num_frames(), 1);
  ExpectNear(JointInWorld(m, 0, "root"), {0, 0, 0});
  ExpectNear(JointInWorld(m, 0, "upper"), {0, 0, 0});
  ExpectNear(JointInWorld(m, 0, "lower"), {0, 2 * kInch, 0});
  ExpectNear(JointInWorld(m, 0, "lower_end"), {3 * kInch, 2 * kInch, 0});
  // The segment frame of "lower" is its axis frame: world orientation Rz(90).
  const auto world = ComputeWorldFromSegment(m, FrameIndex(0));
  const Eigen::Quaterniond rz90(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()));
  EXPECT_LT(world[2]->rotation().angularDistance(rz90), kTol);
  // The frame equals the skeleton's base pose.
  for (int s = 0; s < m.num_segments(); ++s) {
    const RigidTransform& base = m.skeleton().segments()[s].parent_from_segment_base;
    const RigidTransform& local = m.parent_from_segment(FrameIndex(0), SegmentIndex(s));
    EXPECT_LT(RotationDistanceRad(base, local), kTol);
    EXPECT_LT((base.translation_m() - local.translation_m()).norm(), kTol);
  }
}

TEST(AsfAmcTest, DofRotatesAboutTheBoneAxisFrame) {
  // lower rx = 90: about lower's local x axis, which is world y (C = Rz(90)).
  // Ry(90) takes the bone direction world x to world -z. Applying M in world
  // coordinates (no C M C^-1) would leave the tip at (3, 2, 0) in.
  const LoadedMotion loaded = ParseOk(kChainAsf, ChainAmc("0 0 0 0 0 0", "0 0 0", "90"));
  ExpectNear(JointInWorld(loaded.motion, 0, "lower"), {0, 2 * kInch, 0});
  ExpectNear(JointInWorld(loaded.motion, 0, "lower_end"), {0, 2 * kInch, -3 * kInch});
}

TEST(AsfAmcTest, BoneRotationOrderXyzAppliesXFirst) {
  // upper rx = 90, ry = 90 with order XYZ: R = Ry(90) * Rx(90); the bone
  // direction y goes to z (Rx) and then to x (Ry). Reversed (Rx * Ry) it
  // would go to z.
  const LoadedMotion loaded = ParseOk(kChainAsf, ChainAmc("0 0 0 0 0 0", "90 90 0", "0"));
  ExpectNear(JointInWorld(loaded.motion, 0, "lower"), {2 * kInch, 0, 0});
  // lower's direction x: Rx(90) keeps it, Ry(90) sends it to -z.
  ExpectNear(JointInWorld(loaded.motion, 0, "lower_end"), {2 * kInch, 0, -3 * kInch});
  // Agrees with mocap's product-order naming: application XYZ = kZYX.
  const auto world = ComputeWorldFromSegment(loaded.motion, FrameIndex(0));
  const Eigen::Quaterniond expected =
      RotationFromEuler(EulerOrder::kZYX, Eigen::Vector3d(0, kPi / 2, kPi / 2));
  EXPECT_LT(world[1]->rotation().angularDistance(expected), kTol);
}

TEST(AsfAmcTest, BoneAxisOrderStringSetsTheMotionOrder) {
  // The same values with axis order ZYX: R = Rx(90) * Ry(90); y -> y -> z.
  const std::string asf = Replace(kChainAsf, "axis 0 0 0 XYZ", "axis 0 0 0 ZYX");
  const LoadedMotion loaded = ParseOk(asf, ChainAmc("0 0 0 0 0 0", "90 90 0", "0"));
  ExpectNear(JointInWorld(loaded.motion, 0, "lower"), {0, 0, 2 * kInch});
}

TEST(AsfAmcTest, RootTranslationAndRotation) {
  // Root at (1, 2, 3) in, rotated rz = 90: upper's tip (0, 2, 0) -> (-2, 0, 0).
  const LoadedMotion loaded = ParseOk(kChainAsf, ChainAmc("1 2 3 0 0 90", "0 0 0", "0"));
  ExpectNear(JointInWorld(loaded.motion, 0, "root"), {1 * kInch, 2 * kInch, 3 * kInch});
  ExpectNear(JointInWorld(loaded.motion, 0, "lower"), {-1 * kInch, 2 * kInch, 3 * kInch});
}

TEST(AsfAmcTest, RootOrderSetsValueOrderAndRotationOrder) {
  // Order RX RY RZ: R = Rz Ry Rx; rx = ry = 90 takes y to x.
  const LoadedMotion xyz = ParseOk(kChainAsf, ChainAmc("0 0 0 90 90 0", "0 0 0", "0"));
  ExpectNear(JointInWorld(xyz.motion, 0, "lower"), {2 * kInch, 0, 0});
  // Order RZ RY RX (values rz ry rx): R = Rx Ry Rz; y -> y -> z.
  const std::string asf = Replace(kChainAsf, "order TX TY TZ RX RY RZ", "order TX TY TZ RZ RY RX");
  const LoadedMotion zyx = ParseOk(asf, ChainAmc("0 0 0 0 90 90", "0 0 0", "0"));
  ExpectNear(JointInWorld(zyx.motion, 0, "lower"), {0, 0, 2 * kInch});
}

TEST(AsfAmcTest, RootOrientationIsConjugatedLikeABoneAxis) {
  // orientation 0 0 90: root's x axis is world y. Root rx = 90 then spins
  // about world y, which leaves upper (along y) where it is; without the
  // C M C^-1 structure it would tip to +z.
  const std::string asf = Replace(kChainAsf, "orientation 0 0 0", "orientation 0 0 90");
  const LoadedMotion base = ParseOk(asf, ChainAmc("0 0 0 0 0 0", "0 0 0", "0"));
  ExpectNear(JointInWorld(base.motion, 0, "lower"), {0, 2 * kInch, 0});
  const LoadedMotion moved = ParseOk(asf, ChainAmc("0 0 0 90 0 0", "0 0 0", "0"));
  ExpectNear(JointInWorld(moved.motion, 0, "lower"), {0, 2 * kInch, 0});
  ExpectNear(JointInWorld(moved.motion, 0, "lower_end"), {0, 2 * kInch, -3 * kInch});
}

TEST(AsfAmcTest, RootPositionUsedWithoutTranslationChannels) {
  std::string asf = Replace(kChainAsf, "order TX TY TZ RX RY RZ", "order RX RY RZ");
  asf = Replace(asf, "position 0 0 0", "position 1 2 3");
  const LoadedMotion loaded = ParseOk(asf, ChainAmc("0 0 0", "0 0 0", "0"));
  ExpectNear(JointInWorld(loaded.motion, 0, "root"), {1 * kInch, 2 * kInch, 3 * kInch});
  ExpectNear(loaded.motion.skeleton().segments()[0].parent_from_segment_base.translation_m(),
             {1 * kInch, 2 * kInch, 3 * kInch});
}

TEST(AsfAmcTest, TranslationDofMovesAlongTheBoneAxisFrame) {
  // tx ty of "lower" are in its axis frame Rz(90): tx = 1 moves the joint by
  // world (0, 1, 0) in, ty = 1 by world (-1, 0, 0) in.
  const std::string asf = Replace(kChainAsf, "dof rx\n", "dof rx tx ty\n");
  const LoadedMotion loaded = ParseOk(asf, ChainAmc("0 0 0 0 0 0", "0 0 0", "0 1 0"));
  ExpectNear(JointInWorld(loaded.motion, 0, "lower"), {0, 3 * kInch, 0});
  const LoadedMotion ty = ParseOk(asf, ChainAmc("0 0 0 0 0 0", "0 0 0", "0 0 1"));
  ExpectNear(JointInWorld(ty.motion, 0, "lower"), {-kInch, 2 * kInch, 0});
}

TEST(AsfAmcTest, LengthDofAcceptedAndIgnoredWithWarning) {
  const std::string asf = Replace(kChainAsf, "dof rx\n", "dof rx l\n");
  const LoadedMotion loaded = ParseOk(asf, ChainAmc("0 0 0 0 0 0", "0 0 0", "0 5"));
  ExpectNear(JointInWorld(loaded.motion, 0, "lower_end"), {3 * kInch, 2 * kInch, 0});
  EXPECT_TRUE(std::any_of(loaded.warnings.begin(), loaded.warnings.end(),
                          [](const std::string& w) { return w.find("'l'") != std::string::npos; }));
}

bool HasWarning(const LoadedMotion& loaded, const std::string& what) {
  return std::any_of(loaded.warnings.begin(), loaded.warnings.end(),
                     [&](const std::string& w) { return w.find(what) != std::string::npos; });
}

// Bones that no frame lists are not missing from any frame: they stay at the
// base pose without a warning. (Frames that lack a bone other frames list:
// the MissingBones tests below.)
TEST(AsfAmcTest, BonesNoFrameListsStayAtBasePose) {
  const std::string amc = "1\nroot 0 0 0 0 0 0\n2\nroot 0 0 0 0 0 0\n";
  const LoadedMotion loaded = ParseOk(kChainAsf, amc);
  ASSERT_EQ(loaded.motion.num_frames(), 2);
  ExpectNear(JointInWorld(loaded.motion, 1, "lower_end"), {3 * kInch, 2 * kInch, 0});
  EXPECT_FALSE(HasWarning(loaded, "lacks")) << ::testing::PrintToString(loaded.warnings);
  // No root line in any frame leaves the root at its ASF position.
  const LoadedMotion no_root = ParseOk(kChainAsf, "1\nupper 0 0 0\n2\nupper 0 0 0\n");
  ASSERT_EQ(no_root.motion.num_frames(), 2);
  ExpectNear(JointInWorld(no_root.motion, 0, "lower"), {0, 2 * kInch, 0});
}

TEST(AsfAmcTest, FrameRateWarningAndUnits) {
  const LoadedMotion loaded = ParseOk(kChainAsf, ChainAmc("0 0 0 0 0 0", "0 0 0", "0"));
  EXPECT_DOUBLE_EQ(loaded.motion.frame_rate_hz(), 120.0);
  EXPECT_THAT(loaded.warnings,
              ::testing::Contains(::testing::HasSubstr("AMC files carry no frame rate; "
                                                       "assuming 120 Hz")));
  EXPECT_EQ(loaded.length_unit, "in/1 (ASF :units length 1)");

  auto at_60 = ParseAsfAmc(kChainAsf, "chain.asf", ChainAmc("0 0 0 0 0 0", "0 0 0", "0"),
                           "chain.amc", AsfAmcReadOptions{60.0});
  ASSERT_TRUE(at_60.ok()) << at_60.status();
  EXPECT_DOUBLE_EQ(at_60->motion.frame_rate_hz(), 60.0);
  EXPECT_THAT(at_60->warnings,
              ::testing::Not(::testing::Contains(::testing::HasSubstr("frame rate"))));
  auto bad_rate = ParseAsfAmc(kChainAsf, "chain.asf", "", "chain.amc", AsfAmcReadOptions{-1.0});
  EXPECT_EQ(bad_rate.status().code(), ErrorCode::kInvalidArgument);
}

TEST(AsfAmcTest, LengthScaleFromUnits) {
  const std::string asf = Replace(kChainAsf, "length 1\n", "length 0.45\n");
  const LoadedMotion loaded = ParseOk(asf, ChainAmc("1 0 0 0 0 0", "0 0 0", "0"));
  const double unit = 0.0254 / 0.45;
  EXPECT_NEAR(unit, 0.056444, 1e-6);  // CMU's published factor
  ExpectNear(JointInWorld(loaded.motion, 0, "root"), {unit, 0, 0});
  ExpectNear(JointInWorld(loaded.motion, 0, "lower_end"), {unit + 3 * unit, 2 * unit, 0});
  EXPECT_NEAR(loaded.motion.skeleton().segments()[2].bone_length_m, 3 * unit, kTol);
  EXPECT_EQ(loaded.length_unit, "in/0.45 (ASF :units length 0.45)");
}

TEST(AsfAmcTest, NoLengthUnitMeansInches) {
  const std::string asf = Replace(kChainAsf, "  length 1\n", "");
  const LoadedMotion loaded = ParseOk(asf, "");
  EXPECT_NEAR(loaded.motion.skeleton().segments()[2].bone_length_m, 3 * kInch, kTol);
  EXPECT_EQ(loaded.length_unit, "in (ASF :units has no length)");
}

TEST(AsfAmcTest, RadiansInAsfAndAmc) {
  std::string asf = Replace(kChainAsf, "angle deg", "angle rad");
  asf = Replace(asf, "axis 0 0 90 XYZ", "axis 0 0 1.5707963267948966 XYZ");
  // Without an AMC keyword the ASF unit applies to the AMC values.
  const std::string amc = "1\nroot 0 0 0 0 0 0\nupper 0 0 0\nlower 1.5707963267948966\n";
  const LoadedMotion loaded = ParseOk(asf, amc);
  EXPECT_EQ(loaded.angle_unit, "radians");
  ExpectNear(JointInWorld(loaded.motion, 0, "lower_end"), {0, 2 * kInch, -3 * kInch});
  // The AMC keyword wins for AMC values; the ASF axis stays in radians.
  const LoadedMotion degrees =
      ParseOk(asf, ":DEGREES\n1\nroot 0 0 0 0 0 0\nupper 0 0 0\nlower 90\n");
  EXPECT_EQ(degrees.angle_unit, "degrees");
  ExpectNear(JointInWorld(degrees.motion, 0, "lower_end"), {0, 2 * kInch, -3 * kInch});
  const LoadedMotion radians =
      ParseOk(kChainAsf, ":RADIANS\n1\nroot 0 0 0 0 0 0\nupper 0 0 0\nlower 1.5707963267948966\n");
  EXPECT_EQ(radians.angle_unit, "radians");
  ExpectNear(JointInWorld(radians.motion, 0, "lower_end"), {0, 2 * kInch, -3 * kInch});
}

TEST(AsfAmcTest, CrlfAndLatin1CommentsParse) {
  const std::string amc =
      "# Gr\xfc\xdf"
      "e\n:FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 10 20 30\n"
      "upper 40 50 60\nlower 70\n2\nroot 0 0 0 0 0 0\n";
  const std::string asf = std::string(
                              "# Gr\xfc\xdf"
                              "e aus M\xfcnchen\n") +
                          kChainAsf;
  auto crlf = [](const std::string& text) {
    std::string out;
    for (char c : text) {
      if (c == '\n') out += '\r';
      out += c;
    }
    return out;
  };
  const LoadedMotion lf = ParseOk(asf, amc);
  const LoadedMotion dos = ParseOk(crlf(asf), crlf(amc));
  ASSERT_EQ(lf.motion.num_frames(), 2);
  ASSERT_EQ(dos.motion.num_frames(), 2);
  ASSERT_EQ(lf.motion.num_segments(), dos.motion.num_segments());
  for (int f = 0; f < 2; ++f) {
    for (const char* name : {"root", "upper", "lower", "lower_end"}) {
      ExpectNear(JointInWorld(dos.motion, f, name), JointInWorld(lf.motion, f, name), 1e-12);
    }
  }
}

TEST(AsfAmcTest, FrameNumberGapWarns) {
  const LoadedMotion loaded = ParseOk(kChainAsf, "1\nlower 0\n3\nlower 0\n");
  EXPECT_EQ(loaded.motion.num_frames(), 2);
  EXPECT_TRUE(std::any_of(loaded.warnings.begin(), loaded.warnings.end(), [](const std::string& w) {
    return w.find("skip") != std::string::npos;
  }));
}

// --- Error paths -----------------------------------------------------------

void ExpectParseError(const std::string& asf, const std::string& amc, const std::string& where,
                      const std::string& word) {
  const Result<LoadedMotion> loaded =
      ParseAsfAmc(asf, "file.asf", amc, amc.empty() ? "" : "file.amc");
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), ErrorCode::kParseError) << loaded.status();
  EXPECT_THAT(loaded.status().message(), HasSubstr(where));
  EXPECT_THAT(loaded.status().message(), HasSubstr(word));
}

// 1-based line of the first line containing `needle` in `text`.
int LineOf(const std::string& text, const std::string& needle) {
  const std::size_t pos = text.find(needle);
  EXPECT_NE(pos, std::string::npos) << needle;
  return 1 +
         static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

std::string At(const std::string& file, int line) {
  return file + ":" + std::to_string(line) + ":";
}

// --- Missing bones, strict ends and bounded memory (issue 15) --------------

// Three frames of kChainAsf; frame 2 turns upper and lower.
constexpr char kThreeFrames[] =
    "1\nroot 0 0 0 0 0 0\nupper 0 0 0\nlower 0\n"     // lines 1-4
    "2\nroot 1 0 0 0 0 0\nupper 90 0 0\nlower 45\n"   // lines 5-8
    "3\nroot 2 0 0 0 0 0\nupper 0 0 30\nlower 10\n";  // lines 9-12

// A segment's local transform at a frame.
RigidTransform Local(const Motion& motion, int frame, const std::string& name) {
  const auto index = motion.skeleton().Find(name);
  EXPECT_TRUE(index.has_value()) << name;
  return motion.parent_from_segment(FrameIndex(frame), index.value_or(SegmentIndex(0)));
}

void ExpectSameLocal(const Motion& motion, int frame, int other, const std::string& name) {
  const RigidTransform a = Local(motion, frame, name);
  const RigidTransform b = Local(motion, other, name);
  EXPECT_LT(a.rotation().angularDistance(b.rotation()), 1e-12)
      << name << " in frames " << frame << " and " << other;
  ExpectNear(a.translation_m(), b.translation_m(), 1e-12);
}

TEST(AsfAmcMissingBonesTest, BonesMissingFromAFrameKeepTheirPreviousValuesWithAWarning) {
  const std::string amc = Replace(kThreeFrames, "upper 0 0 30\nlower 10\n", "");
  const LoadedMotion loaded = ParseOk(kChainAsf, amc +
                                                     "4\nroot 0 0 0 0 0 0\nupper 0 0 0\n"
                                                     "lower 0\n");
  ASSERT_EQ(loaded.motion.num_frames(), 4);
  EXPECT_TRUE(HasWarning(loaded,
                         "t.amc:9: frame 3 lacks 2 of the 3 bones that other frames list "
                         "('upper', 'lower'); a missing bone keeps its value from the "
                         "frame before"))
      << ::testing::PrintToString(loaded.warnings);
  // Frame 3 (index 2) holds frame 2's upper and lower, not the base pose.
  ExpectSameLocal(loaded.motion, 2, 1, "upper");
  ExpectSameLocal(loaded.motion, 2, 1, "lower");
  EXPECT_GT(
      Local(loaded.motion, 2, "upper").rotation().angularDistance(Eigen::Quaterniond::Identity()),
      1.0);
}

TEST(AsfAmcMissingBonesTest, FramesWithNoBoneLinesAreCountedAndHoldTheFrameBefore) {
  // Frames 2 and 3 have no bone lines; frame 4 lacks lower.
  const std::string amc =
      "1\nroot 0 0 0 0 0 0\nupper 90 0 0\nlower 45\n2\n3\n4\nroot 1 0 0 0 0 0\nupper 0 0 0\n"
      "5\nroot 2 0 0 0 0 0\nupper 0 0 0\nlower 0\n";
  const LoadedMotion loaded = ParseOk(kChainAsf, amc);
  ASSERT_EQ(loaded.motion.num_frames(), 5);
  EXPECT_TRUE(HasWarning(loaded,
                         "t.amc:5: frame 2 lacks 3 of the 3 bones that other frames list "
                         "('root', 'upper', 'lower'); 3 frames lack bones, 2 frames have "
                         "no bone lines at all"))
      << ::testing::PrintToString(loaded.warnings);
  for (int f : {1, 2}) {
    for (const char* name : {"root", "upper", "lower"}) ExpectSameLocal(loaded.motion, f, 0, name);
  }
  ExpectSameLocal(loaded.motion, 3, 0, "lower");
}

TEST(AsfAmcMissingBonesTest, BeforeItsFirstListingABoneTakesItsFirstListedValue) {
  const std::string amc = Replace(kThreeFrames, "upper 0 0 0\nlower 0\n", "");
  const LoadedMotion loaded = ParseOk(kChainAsf, amc);
  EXPECT_TRUE(HasWarning(loaded, "t.amc:1: frame 1 lacks 2 of the 3 bones"))
      << ::testing::PrintToString(loaded.warnings);
  ExpectSameLocal(loaded.motion, 0, 1, "upper");
  ExpectSameLocal(loaded.motion, 0, 1, "lower");
}

TEST(AsfAmcMissingBonesTest, FileCutInsideTheLastFrameWarnsNamingTheLine) {
  // Cut after frame 3's root line.
  const std::string amc = Replace(kThreeFrames, "upper 0 0 30\nlower 10\n", "");
  const LoadedMotion loaded = ParseOk(kChainAsf, amc);
  ASSERT_EQ(loaded.motion.num_frames(), 3);
  EXPECT_TRUE(HasWarning(loaded,
                         "t.amc:9: the file ends inside frame 3 (the file may be cut): it "
                         "lists 1 of the 3 bones that other frames list; 2 missing "
                         "('upper', 'lower') keep their values from frame 2"))
      << ::testing::PrintToString(loaded.warnings);
  EXPECT_FALSE(HasWarning(loaded, "lacks"));  // reported once, as the cut
  ExpectSameLocal(loaded.motion, 2, 1, "upper");
  ExpectSameLocal(loaded.motion, 2, 1, "lower");
}

TEST(AsfAmcMissingBonesTest, LastFrameWithNoBoneLinesIsLeftOutWithAWarning) {
  const LoadedMotion loaded = ParseOk(kChainAsf, std::string(kThreeFrames) + "4\n");
  EXPECT_EQ(loaded.motion.num_frames(), 3);
  EXPECT_TRUE(HasWarning(loaded,
                         "t.amc:13: the file ends after frame number 4 with no bone "
                         "lines (the file may be cut); that frame is left out"))
      << ::testing::PrintToString(loaded.warnings);
  // Without its newline (the frame number itself may be cut) the same.
  const LoadedMotion no_newline = ParseOk(kChainAsf, std::string(kThreeFrames) + "4");
  EXPECT_EQ(no_newline.motion.num_frames(), 3);
}

TEST(AsfAmcMissingBonesTest, FrameNumbersWithoutAnyBoneLineAreAnError) {
  ExpectParseError(kChainAsf, "1\n2\n3\n", At("file.amc", 1), "3 frame numbers but no bone lines");
  ExpectParseError(kChainAsf, ":FULLY-SPECIFIED\n:DEGREES\n1\n", At("file.amc", 3),
                   "1 frame number but no bone lines");
}

// kChainAsf with its chain continued by `extra` bones b0, b1, ... after
// lower, each with dof rx: 3 + extra bones and one end site.
std::string LongChainAsf(int extra) {
  std::string bones;
  std::string hierarchy;
  std::string parent = "lower";
  for (int i = 0; i < extra; ++i) {
    const std::string name = "b" + std::to_string(i);
    bones += "  begin\n    name " + name +
             "\n    direction 1 0 0\n    length 1\n    axis 0 0 0 XYZ\n    dof rx\n  end\n";
    hierarchy += "    " + parent + " " + name + "\n";
    parent = name;
  }
  std::string asf = Replace(kChainAsf, ":hierarchy", bones + ":hierarchy");
  return Replace(asf, "    upper lower\n", "    upper lower\n" + hierarchy);
}

TEST(AsfAmcMissingBonesTest, ManyMissingBonesAreCountedAndTheFirstFewNamed) {
  const std::string asf = LongChainAsf(5);
  std::string full = "upper 0 0 0\nlower 0\n";
  for (int i = 0; i < 5; ++i) full += "b" + std::to_string(i) + " 1\n";
  const LoadedMotion loaded = ParseOk(asf, "1\n" + full + "2\nb4 2\n3\n" + full);
  EXPECT_TRUE(HasWarning(loaded,
                         "t.amc:9: frame 2 lacks 6 of the 7 bones that other frames list "
                         "('upper', 'lower', 'b0' and 3 more)"))
      << ::testing::PrintToString(loaded.warnings);
}

TEST(AsfAmcStrictEndTest, FileEndingInsideTheLastNumberWarnsWithFileAndLine) {
  std::string amc = ChainAmc("0 0 0 0 0 0", "0 0 0", "-16.7771");
  amc.resize(amc.size() - 3);  // "lower -16.77": still a number
  const LoadedMotion loaded = ParseOk(kChainAsf, amc);
  EXPECT_TRUE(HasWarning(loaded,
                         "t.amc:6: the file ends without a newline inside the motion "
                         "data; its last value may be cut (read as '-16.77')"))
      << ::testing::PrintToString(loaded.warnings);
  // A final newline (LF or CRLF), blank or comment: the value was written
  // whole.
  for (const std::string& whole :
       {amc + "\n", amc + "\r\n", amc + " ", amc + " # end", amc + "\n\n"}) {
    EXPECT_FALSE(HasWarning(ParseOk(kChainAsf, whole), "without a newline")) << whole;
  }
}

TEST(AsfAmcStrictEndTest, NumberCutSoThatItNoLongerParsesIsAnError) {
  for (const char* cut : {"1.5e", "1.5e-", "-", "."}) {
    std::string amc = ChainAmc("0 0 0 0 0 0", "0 0 0", cut);
    amc.pop_back();
    ExpectParseError(kChainAsf, amc, At("file.amc", 6), "bad number '" + std::string(cut) + "'");
  }
}

// `frames` frame numbers, each followed by `bone_lines` (which may be empty).
std::string AmcOf(int frames, const std::string& bone_lines) {
  std::string amc = ":FULLY-SPECIFIED\n:DEGREES\n";
  for (int f = 1; f <= frames; ++f) amc += std::to_string(f) + "\n" + bone_lines;
  return amc;
}

// The pathological files of issue 15: frame numbers only (1.3 MB made a
// 600 MB motion against CMU's 38 segments), or one frame of data followed by
// frame numbers only. The reader refuses them with file:line, or keeps the
// motion in proportion to its input; full frames of the same skeleton read.
TEST(AsfAmcMemoryTest, MotionSizeIsBoundedByTheInputSize) {
  const std::string asf = LongChainAsf(34);  // 37 bones and one end site: CMU's 38 segments
  std::string full = "root 0 0 0 0 0 0\nupper 0 0 0\nlower 0\n";
  for (int i = 0; i < 34; ++i) full += "b" + std::to_string(i) + " 0\n";
  const std::string frame_numbers = AmcOf(200000, "");
  EXPECT_GT(frame_numbers.size(), 1200000u);
  const std::string one_frame_then_numbers = "1\n" + full + AmcOf(200000, "").substr(28);
  for (const std::string& amc : {frame_numbers, one_frame_then_numbers, AmcOf(3000, full)}) {
    const Result<LoadedMotion> loaded = ParseAsfAmc(asf, "t.asf", amc, "t.amc");
    if (loaded.ok()) {
      const long long samples =
          static_cast<long long>(loaded->motion.num_frames()) * loaded->motion.num_segments();
      EXPECT_LE(samples, 65536 + static_cast<long long>(asf.size() + amc.size()) / 2);
    } else {
      EXPECT_EQ(loaded.status().code(), ErrorCode::kParseError);
      EXPECT_THAT(loaded.status().message(), ::testing::StartsWith("t.amc:"));
      EXPECT_THAT(loaded.status().message(), HasSubstr("too many frames for 38 segments"));
    }
  }
  // Full frames read, the pathological ones do not.
  const Result<LoadedMotion> real = ParseAsfAmc(asf, "t.asf", AmcOf(3000, full), "t.amc");
  ASSERT_TRUE(real.ok()) << real.status();
  EXPECT_EQ(real->motion.num_frames(), 3000);
  const Result<LoadedMotion> numbers = ParseAsfAmc(asf, "t.asf", frame_numbers, "t.amc");
  ASSERT_FALSE(numbers.ok());
  EXPECT_THAT(numbers.status().message(), HasSubstr("of the frames so far have no bone lines"));
  EXPECT_FALSE(ParseAsfAmc(asf, "t.asf", one_frame_then_numbers, "t.amc").ok());
}

TEST(AsfAmcErrorTest, UnknownBoneInHierarchy) {
  const std::string asf = Replace(kChainAsf, "upper lower", "upper lowr");
  ExpectParseError(asf, "", At("file.asf", LineOf(asf, "upper lowr")), "unknown bone 'lowr'");
}

TEST(AsfAmcErrorTest, HierarchyCycle) {
  const std::string asf = Replace(kChainAsf, "root upper\n", "lower upper\n");
  ExpectParseError(asf, "", At("file.asf", LineOf(asf, "lower upper")), "cycle");
}

TEST(AsfAmcErrorTest, BoneNotReachedFromRoot) {
  const std::string asf = Replace(kChainAsf, "    upper lower\n", "");
  ExpectParseError(asf, "", At("file.asf", LineOf(asf, "id 2") - 1),
                   "'lower' is not reached from root");
}

TEST(AsfAmcErrorTest, ChildListedTwice) {
  const std::string asf = Replace(kChainAsf, "upper lower\n", "upper lower\n    root lower\n");
  ExpectParseError(asf, "", At("file.asf", LineOf(asf, "root lower")), "listed as a child twice");
}

TEST(AsfAmcErrorTest, BadNumber) {
  const std::string asf = Replace(kChainAsf, "length 3", "length 3x");
  ExpectParseError(asf, "", At("file.asf", LineOf(asf, "length 3x")), "bad number '3x'");
}

TEST(AsfAmcErrorTest, MissingBonedata) {
  const std::string asf = kChainAsf;
  const std::string cut = asf.substr(0, asf.find(":bonedata"));
  ExpectParseError(cut, "", At("file.asf", LineOf(asf, ":bonedata") - 1), "expected :bonedata");
}

TEST(AsfAmcErrorTest, MissingRoot) {
  const std::string asf = kChainAsf;
  const std::size_t begin = asf.find(":root");
  const std::size_t end = asf.find(":bonedata");
  const std::string cut = asf.substr(0, begin) + asf.substr(end);
  const int last_line = static_cast<int>(std::count(cut.begin(), cut.end(), '\n'));
  ExpectParseError(cut, "", At("file.asf", last_line), "expected :root");
}

TEST(AsfAmcErrorTest, MissingBoneEnd) {
  const std::string asf = Replace(kChainAsf, "    limits (-10.0 170.0)\n  end\n", "");
  ExpectParseError(asf, "", At("file.asf", LineOf(asf, ":hierarchy")), "expected 'end'");
}

TEST(AsfAmcErrorTest, BadAxisOrder) {
  const std::string asf = Replace(kChainAsf, "axis 0 0 90 XYZ", "axis 0 0 90 XYQ");
  ExpectParseError(asf, "", At("file.asf", LineOf(asf, "XYQ")), "bad axis order 'XYQ'");
  const std::string twice = Replace(kChainAsf, "axis 0 0 90 XYZ", "axis 0 0 90 XYX");
  ExpectParseError(twice, "", At("file.asf", LineOf(twice, "XYX")), "permutation of XYZ");
}

TEST(AsfAmcErrorTest, BadDofName) {
  const std::string asf = Replace(kChainAsf, "dof rx\n", "dof rw\n");
  ExpectParseError(asf, "", At("file.asf", LineOf(asf, "dof rw")), "bad dof 'rw'");
}

TEST(AsfAmcErrorTest, ZeroDirection) {
  const std::string asf = Replace(kChainAsf, "direction 1 0 0", "direction 0 0 0");
  ExpectParseError(asf, "", At("file.asf", LineOf(asf, "direction 0 0 0")),
                   "expected a non-zero direction");
}

TEST(AsfAmcErrorTest, LengthOverflowingInMetres) {
  std::string asf = Replace(kChainAsf, "  length 1\n", "  length 1e-300\n");
  asf = Replace(asf, "length 3\n", "length 1e300\n");
  ExpectParseError(asf, "", At("file.asf", LineOf(asf, "id 2") - 1), "expected a finite size");
}

TEST(AsfAmcErrorTest, WrongDofValueCountInAmc) {
  const std::string amc = ChainAmc("0 0 0 0 0 0", "0 0", "0");
  ExpectParseError(kChainAsf, amc, At("file.amc", LineOf(amc, "upper")),
                   "'upper' expects 3 values, got 2");
}

TEST(AsfAmcErrorTest, UnknownBoneInAmc) {
  const std::string amc = ChainAmc("0 0 0 0 0 0", "0 0 0", "0") + "elbow 1\n";
  ExpectParseError(kChainAsf, amc, At("file.amc", LineOf(amc, "elbow")), "unknown bone 'elbow'");
}

TEST(AsfAmcErrorTest, BadNumberInAmc) {
  const std::string amc = ChainAmc("0 0 0 0 0 0", "0 nan 0", "0");
  ExpectParseError(kChainAsf, amc, At("file.amc", LineOf(amc, "upper")), "bad number 'nan'");
}

TEST(AsfAmcErrorTest, FrameNumberGoesBackwards) {
  const std::string amc = "1\nlower 0\n2\nlower 0\n2\nlower 0\n";
  ExpectParseError(kChainAsf, amc, At("file.amc", 5), "expected increasing frame numbers");
  const std::string back = "5\n4\n";
  ExpectParseError(kChainAsf, back, At("file.amc", 2), "expected increasing frame numbers");
}

TEST(AsfAmcErrorTest, DataBeforeFirstFrame) {
  const std::string amc = ":FULLY-SPECIFIED\nroot 0 0 0 0 0 0\n1\n";
  ExpectParseError(kChainAsf, amc, At("file.amc", 2), "before the first frame number");
}

TEST(AsfAmcErrorTest, BoneTwiceInAFrame) {
  const std::string amc = "1\nlower 0\nlower 1\n";
  ExpectParseError(kChainAsf, amc, At("file.amc", 3), "listed twice");
}

TEST(AsfAmcErrorTest, EndSiteNameTaken) {
  // A leaf "lower" wants "lower_end"; a bone already has that name.
  std::string asf = Replace(kChainAsf, ":hierarchy",
                            "  begin\n    name lower_end\n    direction 1 0 0\n"
                            "    length 1\n    axis 0 0 0 XYZ\n  end\n"
                            ":hierarchy");
  asf = Replace(asf, "root upper\n", "root upper lower_end\n");
  const Result<LoadedMotion> loaded = ParseAsfAmc(asf, "file.asf", "", "");
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), ErrorCode::kParseError);
  EXPECT_THAT(loaded.status().message(), HasSubstr("lower_end"));
}

TEST(AsfAmcErrorTest, MissingFilesAreNotFound) {
  const Result<LoadedMotion> loaded = ReadAsfAmc("/nonexistent/x.asf", "/nonexistent/x.amc");
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), ErrorCode::kNotFound);
}

TEST(AsfAmcErrorTest, TruncationSweepNeverCrashes) {
  const std::string asf = kChainAsf;
  const std::string amc =
      ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 10 20 30\nupper 40 50 60\n"
      "lower 70\n2\nroot 1.5 2 3 10 20 30\nupper 40 50 60\nlower 70\n";
  int ok_count = 0;
  for (std::size_t n = 0; n <= asf.size(); ++n) {
    const Result<LoadedMotion> loaded = ParseAsfAmc(asf.substr(0, n), "t.asf", amc, "t.amc");
    if (loaded.ok()) {
      ++ok_count;
      if (loaded->motion.num_frames() > 0) {
        (void)ComputeWorldFromSegment(loaded->motion, FrameIndex(0));
      }
    } else {
      EXPECT_EQ(loaded.status().code(), ErrorCode::kParseError);
    }
  }
  EXPECT_GT(ok_count, 0);  // at least the whole file
  for (std::size_t n = 0; n <= amc.size(); ++n) {
    const Result<LoadedMotion> loaded = ParseAsfAmc(asf, "t.asf", amc.substr(0, n), "t.amc");
    if (loaded.ok()) {
      for (int f = 0; f < loaded->motion.num_frames(); ++f) {
        (void)ComputeWorldFromSegment(loaded->motion, FrameIndex(f));
      }
    } else {
      EXPECT_EQ(loaded.status().code(), ErrorCode::kParseError);
    }
  }
}

// --- Real CMU files ----------------------------------------------------------

int CountEndSites(const Skeleton& skeleton) {
  return static_cast<int>(std::count_if(skeleton.segments().begin(), skeleton.segments().end(),
                                        [](const Segment& s) { return s.end_site; }));
}

TEST(AsfAmcCmuTest, SkeletonOnly) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  const Result<LoadedMotion> loaded = ReadAsf(asf);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Skeleton& skeleton = loaded->motion.skeleton();
  EXPECT_EQ(loaded->motion.num_frames(), 0);
  // root + 30 ASF bones (ids 1..30; the AMC lists 29 of them, as lhipjoint
  // and rhipjoint have no dofs), plus one end site per leaf bone (ltoes,
  // rtoes, head, lfingers, lthumb, rfingers, rthumb).
  EXPECT_EQ(skeleton.size() - CountEndSites(skeleton), 31);
  EXPECT_EQ(CountEndSites(skeleton), 7);
  EXPECT_TRUE(skeleton.Find("head_end").has_value());
  const auto lfemur = skeleton.Find("lfemur");
  const auto rfemur = skeleton.Find("rfemur");
  ASSERT_TRUE(lfemur && rfemur);
  const double unit = 0.0254 / 0.45;
  EXPECT_NEAR(skeleton.segment(*lfemur).bone_length_m, 7.61162 * unit, 1e-9);
  EXPECT_NEAR(skeleton.segment(*lfemur).bone_length_m, skeleton.segment(*rfemur).bone_length_m,
              0.02);
  EXPECT_EQ(loaded->length_unit, "in/0.45 (ASF :units length 0.45)");
}

TEST(AsfAmcCmuTest, Trial13_29) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(amc, "cmu_calisthenics/13_29.amc");
  const Result<LoadedMotion> loaded = ReadAsfAmc(asf, amc);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Motion& motion = loaded->motion;
  EXPECT_EQ(motion.num_frames(), 4592);
  EXPECT_EQ(motion.num_segments(), 38);
  EXPECT_EQ(loaded->angle_unit, "degrees");
  const double unit = 0.0254 / 0.45;
  // Frame 1's root line: "root -0.00352056 15.8971 2.29534 ...".
  ExpectNear(JointInWorld(motion, 0, "root"), Eigen::Vector3d(-0.00352056, 15.8971, 2.29534) * unit,
             1e-9);

  // Height: head tip above the lowest toe tip. In the base pose (all dofs
  // zero) the subject stands straight. Frame 0 starts crouched (knees at 73
  // and 75 degrees in the file), so it is lower; over the trial the
  // tallest pose is a standing one.
  auto height = [&](const Motion& m, int frame) {
    const double head = JointInWorld(m, frame, "head_end").y();
    return head - std::min(JointInWorld(m, frame, "ltoes_end").y(),
                           JointInWorld(m, frame, "rtoes_end").y());
  };
  const Motion base_pose(motion.skeleton(), 1, 120.0);
  EXPECT_GT(height(base_pose, 0), 1.5);
  EXPECT_LT(height(base_pose, 0), 2.0);
  EXPECT_GT(height(motion, 0), 1.3);
  EXPECT_LT(height(motion, 0), height(base_pose, 0));
  double tallest = 0.0;
  for (int f = 0; f < motion.num_frames(); f += 10) {
    tallest = std::max(tallest, height(motion, f));
  }
  EXPECT_GT(tallest, 1.5);
  EXPECT_LT(tallest, 2.0);

  // Rigid skeleton: every segment origin is its parent's length away from
  // the parent's origin (children of root sit at the root origin).
  const Skeleton& skeleton = motion.skeleton();
  for (int frame : {0, 1, 100, 2000, 4591}) {
    const auto world = ComputeWorldFromSegment(motion, FrameIndex(frame));
    for (int s = 0; s < skeleton.size(); ++s) {
      const SegmentIndex parent = skeleton.segments()[s].parent;
      if (!parent.valid()) continue;
      const double distance =
          (world[s]->translation_m() - world[parent.value()]->translation_m()).norm();
      EXPECT_NEAR(distance, skeleton.segment(parent).bone_length_m, 1e-9)
          << skeleton.segments()[s].name << " at frame " << frame;
    }
  }
}

TEST(AsfAmcCmuTest, Trial13_30) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  MOCAP_SHARED_DATA_OR_SKIP(amc, "cmu_calisthenics/13_30.amc");
  const Result<LoadedMotion> loaded = ReadAsfAmc(asf, amc);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->motion.num_frames(), 2465);
  const Result<JointTrajectories> joints =
      ComputeJointTrajectories(loaded->motion, TrajectoryFrame::kWorld);
  ASSERT_TRUE(joints.ok()) << joints.status();
  EXPECT_TRUE(joints->positions_m.allFinite());
  // The body stays within a few metres of the origin.
  EXPECT_LT(joints->positions_m.cwiseAbs().maxCoeff(), 10.0);
}

}  // namespace
}  // namespace mocap
