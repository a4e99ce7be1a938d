// The body parts the analysis core works on, and which skeleton segment
// carries each part's joint for the skeletons we read. The paper's tables use
// eight parts (left/right wrist, elbow, knee, foot); the others are for
// display and later stages.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/ids.h"
#include "mocap/core/skeleton.h"
#include "mocap/core/status.h"

namespace mocap {

enum class BodyPart {
  kPelvis,
  kChest,
  kHead,
  kLeftShoulder,
  kLeftElbow,
  kLeftWrist,
  kLeftHip,
  kLeftKnee,
  kLeftAnkle,
  kLeftFoot,
  kRightShoulder,
  kRightElbow,
  kRightWrist,
  kRightHip,
  kRightKnee,
  kRightAnkle,
  kRightFoot,
};
inline constexpr int kNumBodyParts = 17;

// The eight parts of the paper's tables.
inline constexpr std::array<BodyPart, 8> kPaperBodyParts = {
    BodyPart::kLeftWrist, BodyPart::kRightWrist, BodyPart::kLeftElbow, BodyPart::kRightElbow,
    BodyPart::kLeftKnee,  BodyPart::kRightKnee,  BodyPart::kLeftFoot,  BodyPart::kRightFoot};

std::string_view BodyPartName(BodyPart part);  // "left_wrist", ...
std::optional<BodyPart> ParseBodyPart(std::string_view name);
// Every part's name in BodyPart order, ", " between them (for messages).
std::string BodyPartNames();
// Comma-separated part names ("left_wrist,right_knee"; no spaces); "" is
// the empty list. InvalidArgument naming the unknown part and the valid ones.
Result<std::vector<BodyPart>> ParseBodyPartList(std::string_view list);

// Skeleton naming conventions with a known part table. The CMU names match
// exactly; the others after normalisation: case, '_', '-', '.' and spaces
// ignored, a namespace prefix ("mixamorig:") dropped, and the side written
// as a prefix or suffix ("Left", "L": LeftUpperArm, UpperArm_L, upperarm_l).
enum class SkeletonConvention {
  kCmuAsf,    // CMU ASF/AMC (lhumerus, lradius, ...), also their HTR conversions
  kCmuBvh,    // CMU BVH conversions (LeftShoulder, LeftElbow, ...); our solved HTR
  kMixamo,    // Mixamo (mixamorig:LeftArm, LeftForeArm, LeftUpLeg, LeftLeg, ...)
  kUnreal,    // Unreal Engine mannequin (upperarm_l, lowerarm_l, thigh_l, calf_l, ...)
  kHumanoid,  // Unity humanoid and the like (Hips, LeftUpperArm, UpperArm_L, LowerLeg_R, ...)
};
std::string_view SkeletonConventionName(SkeletonConvention convention);

// Segment whose origin is the part's joint centre, per part.
struct BodyPartMap {
  SkeletonConvention convention;
  std::array<SegmentIndex, kNumBodyParts> segment;  // invalid if absent
  SegmentIndex Segment(BodyPart part) const { return segment[static_cast<int>(part)]; }
};

// Picks the convention whose names match the skeleton (all eight paper parts
// must be present), in the order above. nullopt if none matches.
std::optional<BodyPartMap> DetectBodyPartMap(const Skeleton& skeleton);

// Why no convention matched: for the convention that came closest, the paper
// parts it found no segment for, and the names it looked for.
std::string ExplainNoBodyPartMap(const Skeleton& skeleton);

// "left_wrist=LeftHand, ..." for the parts a map found: what was matched.
std::string DescribeBodyPartMap(const Skeleton& skeleton, const BodyPartMap& map);

// The segment carrying `name`: a body part through the skeleton's naming
// convention, else a segment of that name. NotFound saying which.
Result<SegmentIndex> FindBodyPartSegment(const Skeleton& skeleton, std::string_view name);

}  // namespace mocap
