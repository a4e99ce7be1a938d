#include "mocap/core/body_parts.h"

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

namespace mocap {
namespace {

std::vector<BodyPart> AllParts() {
  std::vector<BodyPart> parts;
  for (int i = 0; i < kNumBodyParts; ++i) parts.push_back(static_cast<BodyPart>(i));
  return parts;
}

// Builds a skeleton from (name, parent name) pairs; "" = root.
Skeleton BuildSkeleton(const std::vector<std::pair<std::string, std::string>>& bones) {
  Skeleton skeleton;
  for (const auto& [name, parent] : bones) {
    Segment s;
    s.name = name;
    if (!parent.empty()) {
      const auto p = skeleton.Find(parent);
      if (!p) ADD_FAILURE() << "parent " << parent << " not defined";
      if (p) s.parent = *p;
    }
    auto added = skeleton.AddSegment(s);
    if (!added.ok()) ADD_FAILURE() << added.status();
  }
  return skeleton;
}

// The CMU ASF hierarchy (as in the CMU database's .asf files).
std::vector<std::pair<std::string, std::string>> CmuAsfBones() {
  return {{"root", ""},
          {"lhipjoint", "root"},
          {"lfemur", "lhipjoint"},
          {"ltibia", "lfemur"},
          {"lfoot", "ltibia"},
          {"ltoes", "lfoot"},
          {"rhipjoint", "root"},
          {"rfemur", "rhipjoint"},
          {"rtibia", "rfemur"},
          {"rfoot", "rtibia"},
          {"rtoes", "rfoot"},
          {"lowerback", "root"},
          {"upperback", "lowerback"},
          {"thorax", "upperback"},
          {"lowerneck", "thorax"},
          {"upperneck", "lowerneck"},
          {"head", "upperneck"},
          {"lclavicle", "thorax"},
          {"lhumerus", "lclavicle"},
          {"lradius", "lhumerus"},
          {"lwrist", "lradius"},
          {"lhand", "lwrist"},
          {"lfingers", "lhand"},
          {"lthumb", "lhand"},
          {"rclavicle", "thorax"},
          {"rhumerus", "rclavicle"},
          {"rradius", "rhumerus"},
          {"rwrist", "rradius"},
          {"rhand", "rwrist"},
          {"rfingers", "rhand"},
          {"rthumb", "rhand"}};
}

// The hierarchy of CMU's BVH conversions (cgspeed / Bruce Hahne).
std::vector<std::pair<std::string, std::string>> CmuBvhBones() {
  return {{"Hips", ""},
          {"LHipJoint", "Hips"},
          {"LeftHip", "LHipJoint"},
          {"LeftKnee", "LeftHip"},
          {"LeftAnkle", "LeftKnee"},
          {"LeftToe", "LeftAnkle"},
          {"RHipJoint", "Hips"},
          {"RightHip", "RHipJoint"},
          {"RightKnee", "RightHip"},
          {"RightAnkle", "RightKnee"},
          {"RightToe", "RightAnkle"},
          {"LowerBack", "Hips"},
          {"Spine", "LowerBack"},
          {"Chest2", "Spine"},
          {"Neck", "Chest2"},
          {"Head", "Neck"},
          {"LeftCollar", "Chest2"},
          {"LeftShoulder", "LeftCollar"},
          {"LeftElbow", "LeftShoulder"},
          {"LeftWrist", "LeftElbow"},
          {"RightCollar", "Chest2"},
          {"RightShoulder", "RightCollar"},
          {"RightElbow", "RightShoulder"},
          {"RightWrist", "RightElbow"}};
}

std::vector<std::pair<std::string, std::string>> Without(
    std::vector<std::pair<std::string, std::string>> bones, const std::string& name) {
  // Drops `name` and re-parents its children to its parent.
  std::string parent;
  for (const auto& [n, p] : bones) {
    if (n == name) parent = p;
  }
  std::vector<std::pair<std::string, std::string>> out;
  for (auto& [n, p] : bones) {
    if (n == name) continue;
    out.emplace_back(n, p == name ? parent : p);
  }
  return out;
}

std::string SegmentName(const Skeleton& skeleton, const BodyPartMap& map, BodyPart part) {
  const SegmentIndex index = map.Segment(part);
  if (!index.valid()) return "<none>";
  return skeleton.segment(index).name;
}

TEST(BodyPartTest, NamesRoundTripAndAreDistinct) {
  std::set<std::string> names;
  for (BodyPart part : AllParts()) {
    const std::string name(BodyPartName(part));
    EXPECT_FALSE(name.empty());
    EXPECT_EQ(ParseBodyPart(name), part) << name;
    names.insert(name);
  }
  EXPECT_EQ(names.size(), static_cast<std::size_t>(kNumBodyParts));
  EXPECT_EQ(BodyPartName(BodyPart::kLeftWrist), "left_wrist");
  EXPECT_EQ(BodyPartName(BodyPart::kRightFoot), "right_foot");
  EXPECT_EQ(BodyPartName(BodyPart::kPelvis), "pelvis");
}

TEST(BodyPartTest, ParseRejectsUnknownNames) {
  for (const char* name : {"", "left wrist", "Left_Wrist", "left_wrist ", "wrist", "lwrist"}) {
    EXPECT_EQ(ParseBodyPart(name), std::nullopt) << "'" << name << "'";
  }
}

TEST(BodyPartTest, PaperPartsAreEightDistinctParts) {
  const std::set<BodyPart> parts(kPaperBodyParts.begin(), kPaperBodyParts.end());
  EXPECT_EQ(parts.size(), 8u);
  for (BodyPart part :
       {BodyPart::kLeftWrist, BodyPart::kRightWrist, BodyPart::kLeftElbow, BodyPart::kRightElbow,
        BodyPart::kLeftKnee, BodyPart::kRightKnee, BodyPart::kLeftFoot, BodyPart::kRightFoot}) {
    EXPECT_EQ(parts.count(part), 1u) << BodyPartName(part);
  }
}

TEST(BodyPartTest, ConventionNames) {
  EXPECT_EQ(SkeletonConventionName(SkeletonConvention::kCmuAsf), "cmu_asf");
  EXPECT_EQ(SkeletonConventionName(SkeletonConvention::kCmuBvh), "cmu_bvh");
}

TEST(DetectBodyPartMapTest, CmuAsf) {
  const Skeleton skeleton = BuildSkeleton(CmuAsfBones());
  const auto map = DetectBodyPartMap(skeleton);
  ASSERT_TRUE(map.has_value());
  EXPECT_EQ(map->convention, SkeletonConvention::kCmuAsf);
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kLeftWrist), "lwrist");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kRightWrist), "rwrist");
  // A bone's segment starts at its proximal joint.
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kLeftElbow), "lradius");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kLeftKnee), "ltibia");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kRightKnee), "rtibia");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kLeftAnkle), "lfoot");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kRightFoot), "rtoes");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kPelvis), "root");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kChest), "thorax");
  // Every part is present in a full CMU skeleton, each on its own segment.
  std::set<int> segments;
  for (BodyPart part : AllParts()) {
    ASSERT_TRUE(map->Segment(part).valid()) << BodyPartName(part);
    segments.insert(map->Segment(part).value());
  }
  EXPECT_EQ(segments.size(), static_cast<std::size_t>(kNumBodyParts));
}

TEST(DetectBodyPartMapTest, CmuBvh) {
  const Skeleton skeleton = BuildSkeleton(CmuBvhBones());
  const auto map = DetectBodyPartMap(skeleton);
  ASSERT_TRUE(map.has_value());
  EXPECT_EQ(map->convention, SkeletonConvention::kCmuBvh);
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kLeftWrist), "LeftWrist");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kRightElbow), "RightElbow");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kLeftKnee), "LeftKnee");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kLeftFoot), "LeftToe");
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kPelvis), "Hips");
  for (BodyPart part : kPaperBodyParts) {
    const SegmentIndex index = map->Segment(part);
    ASSERT_TRUE(index.valid());
    // The map points at the segment of that name, not just any segment.
    EXPECT_EQ(skeleton.Find(SegmentName(skeleton, *map, part)), index);
  }
}

TEST(DetectBodyPartMapTest, OptionalPartsMayBeAbsent) {
  // Without head and chest the eight paper parts still decide.
  Skeleton skeleton = BuildSkeleton(Without(Without(CmuAsfBones(), "head"), "thorax"));
  const auto map = DetectBodyPartMap(skeleton);
  ASSERT_TRUE(map.has_value());
  EXPECT_EQ(map->convention, SkeletonConvention::kCmuAsf);
  EXPECT_FALSE(map->Segment(BodyPart::kHead).valid());
  EXPECT_FALSE(map->Segment(BodyPart::kChest).valid());
  EXPECT_EQ(SegmentName(skeleton, *map, BodyPart::kLeftWrist), "lwrist");
}

TEST(DetectBodyPartMapTest, UnrelatedSkeletonGivesNullopt) {
  EXPECT_EQ(DetectBodyPartMap(Skeleton()), std::nullopt);
  const Skeleton other = BuildSkeleton({{"pelvis", ""},
                                        {"left_thigh", "pelvis"},
                                        {"left_shin", "left_thigh"},
                                        {"left_hand", "pelvis"},
                                        {"Hips2", "pelvis"}});
  EXPECT_EQ(DetectBodyPartMap(other), std::nullopt);
}

TEST(DetectBodyPartMapTest, MissingOnePaperPartGivesNullopt) {
  const std::vector<std::string> asf_paper = {"lwrist", "rwrist", "lradius", "rradius",
                                              "ltibia", "rtibia", "ltoes",   "rtoes"};
  for (const std::string& name : asf_paper) {
    EXPECT_EQ(DetectBodyPartMap(BuildSkeleton(Without(CmuAsfBones(), name))), std::nullopt)
        << "without " << name;
  }
  const std::vector<std::string> bvh_paper = {"LeftWrist", "RightWrist", "LeftElbow", "RightElbow",
                                              "LeftKnee",  "RightKnee",  "LeftToe",   "RightToe"};
  for (const std::string& name : bvh_paper) {
    EXPECT_EQ(DetectBodyPartMap(BuildSkeleton(Without(CmuBvhBones(), name))), std::nullopt)
        << "without " << name;
  }
}

TEST(DetectBodyPartMapTest, NonPaperPartAloneDoesNotDecide) {
  // Removing a non-paper part (the pelvis "root") keeps the ASF match.
  auto bones = CmuAsfBones();
  bones[0].first = "hips_renamed";
  for (auto& [n, p] : bones) {
    if (p == "root") p = "hips_renamed";
  }
  const Skeleton skeleton = BuildSkeleton(bones);
  const auto map = DetectBodyPartMap(skeleton);
  ASSERT_TRUE(map.has_value());
  EXPECT_EQ(map->convention, SkeletonConvention::kCmuAsf);
  EXPECT_FALSE(map->Segment(BodyPart::kPelvis).valid());
}

TEST(ParseBodyPartListTest, ParsesCommaListsAndNamesTheUnknownPart) {
  EXPECT_TRUE(ParseBodyPartList("")->empty());
  const auto parts = ParseBodyPartList("left_wrist,right_knee");
  ASSERT_TRUE(parts.ok()) << parts.status();
  EXPECT_EQ(*parts, (std::vector<BodyPart>{BodyPart::kLeftWrist, BodyPart::kRightKnee}));
  const auto bad = ParseBodyPartList("left_wrist,nose");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("unknown body part 'nose'"), std::string::npos);
  EXPECT_NE(bad.status().message().find(BodyPartNames()), std::string::npos);
  // No trimming, no empty names.
  EXPECT_FALSE(ParseBodyPartList("left_wrist, right_knee").ok());
  EXPECT_FALSE(ParseBodyPartList("left_wrist,").ok());
}

TEST(BodyPartNamesTest, ListsEveryPartInOrder) {
  const std::string names = BodyPartNames();
  EXPECT_EQ(names.rfind("pelvis, chest, head, ", 0), 0u);
  EXPECT_EQ(names.substr(names.size() - std::string("right_foot").size()), "right_foot");
  for (BodyPart part : AllParts()) {
    EXPECT_NE(names.find(BodyPartName(part)), std::string::npos);
  }
}

TEST(FindBodyPartSegmentTest, PartsGoThroughTheConventionAndNamesThroughTheSkeleton) {
  const Skeleton asf = BuildSkeleton(CmuAsfBones());
  auto wrist = FindBodyPartSegment(asf, "left_wrist");
  ASSERT_TRUE(wrist.ok()) << wrist.status();
  EXPECT_EQ(asf.segment(*wrist).name, "lwrist");
  auto by_name = FindBodyPartSegment(asf, "lradius");
  ASSERT_TRUE(by_name.ok()) << by_name.status();
  EXPECT_EQ(asf.segment(*by_name).name, "lradius");
  const auto unknown = FindBodyPartSegment(asf, "nose");
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.status().code(), ErrorCode::kNotFound);
  EXPECT_NE(unknown.status().message().find("neither a body part nor a segment"),
            std::string::npos);
  // Without a known convention a part name needs a segment of that name.
  const Skeleton other = BuildSkeleton({{"pelvis", ""}, {"left_thigh", "pelvis"}});
  EXPECT_TRUE(FindBodyPartSegment(other, "pelvis").ok());
  const auto no_map = FindBodyPartSegment(other, "left_wrist");
  ASSERT_FALSE(no_map.ok());
  // The message names the closest convention and the parts it lacks.
  EXPECT_NE(no_map.status().message().find("no known body-part naming"), std::string::npos)
      << no_map.status().message();
  EXPECT_NE(no_map.status().message().find("left_wrist"), std::string::npos)
      << no_map.status().message();
}

// A humanoid skeleton's segment names in a convention's spelling, parent
// first: names[i] is the segment starting at the joint of part i.
Skeleton HumanoidSkeleton(const std::vector<std::string>& names) {
  // pelvis, chest, head, then left and right arm and leg, as BodyPart.
  const std::vector<int> parent = {-1, 0, 1, 1, 3, 4, 0, 6, 7, 8, 1, 10, 11, 0, 13, 14, 15};
  std::vector<std::pair<std::string, std::string>> bones;
  for (std::size_t i = 0; i < names.size(); ++i) {
    bones.emplace_back(names[i], parent[i] < 0 ? "" : names[static_cast<std::size_t>(parent[i])]);
  }
  return BuildSkeleton(bones);
}

void ExpectAllParts(const std::vector<std::string>& names, SkeletonConvention convention) {
  const Skeleton skeleton = HumanoidSkeleton(names);
  const auto map = DetectBodyPartMap(skeleton);
  ASSERT_TRUE(map.has_value()) << ExplainNoBodyPartMap(skeleton);
  EXPECT_EQ(map->convention, convention) << SkeletonConventionName(map->convention);
  for (int p = 0; p < kNumBodyParts; ++p) {
    ASSERT_TRUE(map->Segment(static_cast<BodyPart>(p)).valid())
        << BodyPartName(static_cast<BodyPart>(p));
    EXPECT_EQ(skeleton.segment(map->Segment(static_cast<BodyPart>(p))).name,
              names[static_cast<std::size_t>(p)])
        << BodyPartName(static_cast<BodyPart>(p)) << ": " << DescribeBodyPartMap(skeleton, *map);
  }
}

TEST(DetectBodyPartMapTest, Mixamo) {
  ExpectAllParts(
      {"mixamorig:Hips", "mixamorig:Spine2", "mixamorig:Head", "mixamorig:LeftArm",
       "mixamorig:LeftForeArm", "mixamorig:LeftHand", "mixamorig:LeftUpLeg", "mixamorig:LeftLeg",
       "mixamorig:LeftFoot", "mixamorig:LeftToeBase", "mixamorig:RightArm",
       "mixamorig:RightForeArm", "mixamorig:RightHand", "mixamorig:RightUpLeg",
       "mixamorig:RightLeg", "mixamorig:RightFoot", "mixamorig:RightToeBase"},
      SkeletonConvention::kMixamo);
}

TEST(DetectBodyPartMapTest, Unreal) {
  ExpectAllParts({"pelvis", "spine_03", "head", "upperarm_l", "lowerarm_l", "hand_l", "thigh_l",
                  "calf_l", "foot_l", "ball_l", "upperarm_r", "lowerarm_r", "hand_r", "thigh_r",
                  "calf_r", "foot_r", "ball_r"},
                 SkeletonConvention::kUnreal);
}

TEST(DetectBodyPartMapTest, HumanoidSpellings) {
  // Unity's humanoid names, and suffixed ones as the issue quotes them.
  ExpectAllParts(
      {"Hips", "Chest", "Head", "LeftUpperArm", "LeftLowerArm", "LeftHand", "LeftUpperLeg",
       "LeftLowerLeg", "LeftFoot", "LeftToes", "RightUpperArm", "RightLowerArm", "RightHand",
       "RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToes"},
      SkeletonConvention::kHumanoid);
  ExpectAllParts({"Hips", "Chest", "Head", "UpperArm_L", "LowerArm_L", "Hand_L", "UpperLeg_L",
                  "LowerLeg_L", "Foot_L", "Toes_L", "UpperArm_R", "LowerArm_R", "Hand_R",
                  "UpperLeg_R", "LowerLeg_R", "Foot_R", "Toes_R"},
                 SkeletonConvention::kHumanoid);
}

TEST(DetectBodyPartMapTest, ASideIsNeverTakenFromInsideAWord) {
  // "Leg" and "Lowerleg" start with an L but are no left side; without their
  // side letters the legs are not found and the map is refused with why.
  const Skeleton skeleton =
      HumanoidSkeleton({"Hips", "Chest", "Head", "UpperArm_L", "LowerArm_L", "Hand_L", "UpperLeg",
                        "LowerLeg", "Foot", "Toes", "UpperArm_R", "LowerArm_R", "Hand_R",
                        "UpperLegX", "LowerLegX", "FootX", "ToesX"});
  EXPECT_FALSE(DetectBodyPartMap(skeleton).has_value());
  const std::string why = ExplainNoBodyPartMap(skeleton);
  EXPECT_NE(why.find("left_knee"), std::string::npos) << why;
  EXPECT_NE(why.find("humanoid"), std::string::npos) << why;
}

}  // namespace
}  // namespace mocap
