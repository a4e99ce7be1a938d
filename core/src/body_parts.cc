#include "mocap/core/body_parts.h"

#include <cctype>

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

// The other conventions: per part, the normalised names (lower case, no
// separators) a segment starting at that joint goes by, '|' between
// alternatives; sided parts without their side. In these conventions a
// segment is named after the bone that starts at the joint: the upper arm
// at the shoulder, the forearm at the elbow, the hand at the wrist.
struct NamedParts {
  SkeletonConvention convention;
  std::array<std::string_view, kNumBodyParts> names;
};
constexpr NamedParts kMixamo = {
    SkeletonConvention::kMixamo,
    {"hips", "spine2|spine1", "head", "arm", "forearm", "hand", "upleg", "leg", "foot", "toebase",
     "arm", "forearm", "hand", "upleg", "leg", "foot", "toebase"}};
constexpr NamedParts kUnreal = {
    SkeletonConvention::kUnreal,
    {"pelvis", "spine03|spine02", "head", "upperarm", "lowerarm", "hand", "thigh", "calf", "foot",
     "ball", "upperarm", "lowerarm", "hand", "thigh", "calf", "foot", "ball"}};
constexpr NamedParts kHumanoid = {
    SkeletonConvention::kHumanoid,
    {"hips|pelvis", "upperchest|chest|spine2|spine", "head", "upperarm", "lowerarm|forearm", "hand",
     "upperleg|thigh", "lowerleg|calf|shin", "foot", "toes|toe|toebase|ball", "upperarm",
     "lowerarm|forearm", "hand", "upperleg|thigh", "lowerleg|calf|shin", "foot",
     "toes|toe|toebase|ball"}};

bool IsLeft(int part) {
  return part >= static_cast<int>(BodyPart::kLeftShoulder) &&
         part <= static_cast<int>(BodyPart::kLeftFoot);
}
bool IsRight(int part) { return part >= static_cast<int>(BodyPart::kRightShoulder); }

// Lower case, without separators or a namespace prefix ("mixamorig:").
std::string Normalised(std::string_view name) {
  const std::size_t colon = name.rfind(':');
  if (colon != std::string_view::npos) name.remove_prefix(colon + 1);
  std::string out;
  for (char c : name) {
    if (c == '_' || c == '-' || c == '.' || c == ' ') continue;
    out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return out;
}

// A normalised segment name as (side, base): "leftupperarm" and "upperarml"
// are ('l', "upperarm"); a name without a side is (0, name). The one-letter
// forms need the separator the original had ("UpperArm_L", "L_UpperArm").
std::pair<char, std::string> SideAndBase(std::string_view original) {
  std::string_view name = original;
  const std::size_t colon = name.rfind(':');
  if (colon != std::string_view::npos) name.remove_prefix(colon + 1);
  const std::string n = Normalised(name);
  for (const auto& [side, word] : {std::pair{'l', "left"}, std::pair{'r', "right"}}) {
    const std::string w = word;
    if (n.size() > w.size() && n.compare(0, w.size(), w) == 0) return {side, n.substr(w.size())};
    if (n.size() > w.size() && n.compare(n.size() - w.size(), w.size(), w) == 0) {
      return {side, n.substr(0, n.size() - w.size())};
    }
  }
  const auto separator = [](char c) { return c == '_' || c == '-' || c == '.' || c == ' '; };
  if (name.size() > 2 && separator(name[name.size() - 2])) {
    const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(name.back())));
    if (c == 'l' || c == 'r') return {c, n.substr(0, n.size() - 1)};
  }
  if (name.size() > 2 && separator(name[1])) {
    const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(name[0])));
    if (c == 'l' || c == 'r') return {c, n.substr(1)};
  }
  return {0, n};
}

bool Among(std::string_view alternatives, const std::string& base) {
  std::size_t start = 0;
  while (start <= alternatives.size()) {
    const std::size_t bar = alternatives.find('|', start);
    const std::string_view one = alternatives.substr(
        start, bar == std::string_view::npos ? std::string_view::npos : bar - start);
    if (one == base) return true;
    if (bar == std::string_view::npos) return false;
    start = bar + 1;
  }
  return false;
}

// Per part, the first segment (in skeleton order) whose side and base name
// match; for the chest, the first alternative any segment has.
BodyPartMap MatchNamed(const Skeleton& skeleton, const NamedParts& table) {
  BodyPartMap map{table.convention, {}};
  std::vector<std::pair<char, std::string>> named;
  for (int s = 0; s < skeleton.size(); ++s) {
    named.push_back(SideAndBase(skeleton.segment(SegmentIndex(s)).name));
  }
  for (int p = 0; p < kNumBodyParts; ++p) {
    const char side = IsLeft(p) ? 'l' : IsRight(p) ? 'r' : 0;
    std::string_view alternatives = table.names[static_cast<std::size_t>(p)];
    // Alternatives in preference order: the first that some segment has.
    std::size_t start = 0;
    while (!map.segment[static_cast<std::size_t>(p)].valid() && start <= alternatives.size()) {
      const std::size_t bar = alternatives.find('|', start);
      const std::string_view one = alternatives.substr(
          start, bar == std::string_view::npos ? std::string_view::npos : bar - start);
      for (std::size_t s = 0; s < named.size(); ++s) {
        if (named[s].first == side && Among(one, named[s].second)) {
          map.segment[static_cast<std::size_t>(p)] = SegmentIndex(static_cast<int>(s));
          break;
        }
      }
      if (bar == std::string_view::npos) break;
      start = bar + 1;
    }
  }
  return map;
}

BodyPartMap MatchExact(const Skeleton& skeleton, SkeletonConvention convention,
                       const std::array<std::string_view, kNumBodyParts>& names) {
  BodyPartMap map{convention, {}};
  for (int i = 0; i < kNumBodyParts; ++i) {
    if (auto index = skeleton.Find(names[static_cast<std::size_t>(i)])) map.segment[i] = *index;
  }
  return map;
}

std::vector<BodyPartMap> Candidates(const Skeleton& skeleton) {
  return {MatchExact(skeleton, SkeletonConvention::kCmuAsf, kCmuAsf),
          MatchExact(skeleton, SkeletonConvention::kCmuBvh, kCmuBvh), MatchNamed(skeleton, kMixamo),
          MatchNamed(skeleton, kUnreal), MatchNamed(skeleton, kHumanoid)};
}

int PaperPartsFound(const BodyPartMap& map) {
  int found = 0;
  for (BodyPart part : kPaperBodyParts) found += map.Segment(part).valid() ? 1 : 0;
  return found;
}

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
    case SkeletonConvention::kMixamo:
      return "mixamo";
    case SkeletonConvention::kUnreal:
      return "unreal";
    case SkeletonConvention::kHumanoid:
      return "humanoid";
  }
  return "?";
}

std::optional<BodyPartMap> DetectBodyPartMap(const Skeleton& skeleton) {
  for (const BodyPartMap& map : Candidates(skeleton)) {
    if (PaperPartsFound(map) == static_cast<int>(kPaperBodyParts.size())) return map;
  }
  return std::nullopt;
}

std::string ExplainNoBodyPartMap(const Skeleton& skeleton) {
  const std::vector<BodyPartMap> candidates = Candidates(skeleton);
  const BodyPartMap* best = &candidates.front();
  // The most paper parts, then the most parts of any kind.
  const auto score = [](const BodyPartMap& map) {
    int all = 0;
    for (const SegmentIndex& index : map.segment) all += index.valid() ? 1 : 0;
    return 100 * PaperPartsFound(map) + all;
  };
  for (const BodyPartMap& map : candidates) {
    if (score(map) > score(*best)) best = &map;
  }
  std::string missing;
  for (BodyPart part : kPaperBodyParts) {
    if (best->Segment(part).valid()) continue;
    if (!missing.empty()) missing += ", ";
    missing += BodyPartName(part);
  }
  return "no known body-part naming (CMU ASF, CMU BVH, Mixamo, Unreal, humanoid): the closest, " +
         std::string(SkeletonConventionName(best->convention)) + ", has no segment for " + missing +
         " (docs/analysis.md#skeletons)";
}

std::string DescribeBodyPartMap(const Skeleton& skeleton, const BodyPartMap& map) {
  std::string out;
  for (int p = 0; p < kNumBodyParts; ++p) {
    const SegmentIndex index = map.segment[static_cast<std::size_t>(p)];
    if (!index.valid()) continue;
    if (!out.empty()) out += ", ";
    out += std::string(BodyPartName(static_cast<BodyPart>(p))) + "=" + skeleton.segment(index).name;
  }
  return out;
}

Result<SegmentIndex> FindBodyPartSegment(const Skeleton& skeleton, std::string_view name) {
  if (const std::optional<BodyPart> part = ParseBodyPart(name)) {
    const std::optional<BodyPartMap> map = DetectBodyPartMap(skeleton);
    if (!map) {
      // A skeleton of another convention may still name a segment so.
      if (auto index = skeleton.Find(name)) return *index;
      return NotFoundError("body part '" + std::string(name) + "': " +
                           ExplainNoBodyPartMap(skeleton) + "; give a segment name instead");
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
