#include "mocap/core/body_parts.h"

namespace mocap {
namespace {

constexpr std::array<std::string_view, kNumBodyParts> kPartNames = {
    "pelvis",      "chest",     "head",       "left_shoulder", "left_elbow",     "left_wrist",
    "left_hip",    "left_knee", "left_ankle", "left_foot",     "right_shoulder", "right_elbow",
    "right_wrist", "right_hip", "right_knee", "right_ankle",   "right_foot"};

// Segment names in BodyPart order. In CMU ASF a bone's segment starts at its
// proximal joint: the elbow is the origin of the radius, the knee of the
// tibia, the ankle of the foot, the ball of the foot of the toes.
constexpr std::array<std::string_view, kNumBodyParts> kCmuAsf = {
    "root",  "thorax",   "head",    "lhumerus", "lradius", "lwrist", "lfemur", "ltibia", "lfoot",
    "ltoes", "rhumerus", "rradius", "rwrist",   "rfemur",  "rtibia", "rfoot",  "rtoes"};
// CMU's BVH conversions name segments after their proximal joint.
constexpr std::array<std::string_view, kNumBodyParts> kCmuBvh = {
    "Hips",       "Chest2",   "Head",      "LeftShoulder", "LeftElbow",     "LeftWrist",
    "LeftHip",    "LeftKnee", "LeftAnkle", "LeftToe",      "RightShoulder", "RightElbow",
    "RightWrist", "RightHip", "RightKnee", "RightAnkle",   "RightToe"};

}  // namespace

std::string_view BodyPartName(BodyPart part) { return kPartNames[static_cast<int>(part)]; }

std::optional<BodyPart> ParseBodyPart(std::string_view name) {
  for (int i = 0; i < kNumBodyParts; ++i) {
    if (kPartNames[i] == name) return static_cast<BodyPart>(i);
  }
  return std::nullopt;
}

std::string BodyPartNames() {
  std::string names;
  for (int i = 0; i < kNumBodyParts; ++i) {
    if (i > 0) names += ", ";
    names += kPartNames[i];
  }
  return names;
}

Result<std::vector<BodyPart>> ParseBodyPartList(std::string_view list) {
  std::vector<BodyPart> parts;
  if (list.empty()) return parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = list.find(',', start);
    const std::string_view name = list.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    const std::optional<BodyPart> part = ParseBodyPart(name);
    if (!part) {
      return InvalidArgumentError("unknown body part '" + std::string(name) +
                                  "' (valid: " + BodyPartNames() + ")");
    }
    parts.push_back(*part);
    if (comma == std::string_view::npos) return parts;
    start = comma + 1;
  }
}

std::string_view SkeletonConventionName(SkeletonConvention convention) {
  switch (convention) {
    case SkeletonConvention::kCmuAsf:
      return "cmu_asf";
    case SkeletonConvention::kCmuBvh:
      return "cmu_bvh";
  }
  return "?";
}

std::optional<BodyPartMap> DetectBodyPartMap(const Skeleton& skeleton) {
  const std::pair<SkeletonConvention, const std::array<std::string_view, kNumBodyParts>*>
      conventions[] = {{SkeletonConvention::kCmuAsf, &kCmuAsf},
                       {SkeletonConvention::kCmuBvh, &kCmuBvh}};
  for (const auto& [convention, names] : conventions) {
    BodyPartMap map{convention, {}};
    for (int i = 0; i < kNumBodyParts; ++i) {
      if (auto index = skeleton.Find((*names)[i])) map.segment[i] = *index;
    }
    bool complete = true;
    for (BodyPart part : kPaperBodyParts) {
      complete = complete && map.Segment(part).valid();
    }
    if (complete) return map;
  }
  return std::nullopt;
}

Result<SegmentIndex> FindBodyPartSegment(const Skeleton& skeleton, std::string_view name) {
  if (const std::optional<BodyPart> part = ParseBodyPart(name)) {
    const std::optional<BodyPartMap> map = DetectBodyPartMap(skeleton);
    if (!map) {
      // A skeleton of another convention may still name a segment so.
      if (auto index = skeleton.Find(name)) return *index;
      return NotFoundError("body part '" + std::string(name) +
                           "' needs a skeleton with known segment names (CMU ASF or CMU BVH); "
                           "this one has none: give a segment name instead");
    }
    if (!map->Segment(*part).valid()) {
      return NotFoundError("the skeleton (" + std::string(SkeletonConventionName(map->convention)) +
                           ") has no segment for body part '" + std::string(name) + "'");
    }
    return map->Segment(*part);
  }
  if (auto index = skeleton.Find(name)) return *index;
  return NotFoundError("'" + std::string(name) +
                       "' is neither a body part nor a segment of the skeleton; "
                       "body parts: " +
                       BodyPartNames());
}

}  // namespace mocap
