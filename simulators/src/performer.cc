#include "mocap/simulators/performer.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <optional>
#include <utility>

#include "mocap/core/body_parts.h"
#include "mocap/core/euler.h"
#include "mocap/core/kinematics.h"

namespace mocap::simulators {
namespace {

// The adult the capsule radii and marker offsets below are sized for; other
// skeletons scale them by stature / kReferenceStatureM.
constexpr double kReferenceStatureM = 1.75;
// Marker base (the plastic stem and tape) between the skin and the sphere.
constexpr double kMarkerBaseM = 0.003;
// A marker is pushed out along its direction until it clears every capsule;
// this is the step and the furthest it may go.
constexpr double kSurfaceStepM = 0.0005;
constexpr double kMaxSurfaceSearchM = 0.5;

// Capsule radii of a 1.75 m adult of average build (from typical segment
// circumferences; a capsule's round section splits the difference between a
// segment's width and depth).
constexpr double kPelvisRadiusM = 0.100;
constexpr double kPelvisHalfWidthM = 0.060;  // capsule axis half-length, left-right
constexpr double kLowerTrunkRadiusM = 0.110;
constexpr double kUpperTrunkRadiusM = 0.125;
constexpr double kNeckRadiusM = 0.050;
constexpr double kHeadRadiusM = 0.100;
constexpr double kUpperArmRadiusM = 0.048;
constexpr double kForearmRadiusM = 0.038;
constexpr double kHandRadiusM = 0.030;
constexpr double kThighRadiusM = 0.070;
constexpr double kShankRadiusM = 0.048;
constexpr double kFootRadiusM = 0.025;

// Default skeleton proportions as fractions of height (Winter, "Biomechanics
// and Motor Control of Human Movement", segment lengths and landmark heights:
// shoulder 0.818, elbow 0.630, wrist 0.485, hip 0.530, knee 0.285, ankle
// 0.039; upper arm 0.186, forearm 0.146, hand 0.108, foot 0.152).
constexpr double kHipJointHeight = 0.530;
constexpr double kHipJointHalfWidth = 0.052;
constexpr double kPelvisOriginAboveHips = 0.030;  // Hips (root) above the hip joints
constexpr double kThighLength = 0.245;
constexpr double kShankLength = 0.246;
constexpr double kBallForward = 0.075;  // ball of the foot ahead of the ankle
constexpr double kBallHeight = 0.014;
constexpr double kToeTipForward = 0.115;
constexpr double kToeTipHeight = 0.009;
constexpr double kLumbarHeight = 0.645;  // Chest origin
constexpr double kThoraxHeight = 0.730;  // Chest2 origin
constexpr double kNeckHeight = 0.818;    // Neck origin (C7 level)
constexpr double kHeadHeight = 0.905;    // Head origin (skull base)
constexpr double kHeadForward = 0.008;
constexpr double kCollarHalfWidth = 0.015;
constexpr double kCollarHeight = 0.795;
constexpr double kShoulderHalfWidth = 0.100;  // glenohumeral joint centres
constexpr double kShoulderHeight = 0.800;
constexpr double kUpperArmLength = 0.186;
constexpr double kForearmLength = 0.146;
constexpr double kHandLength = 0.108;
// Arms hang slightly away from the body so hands and thighs do not touch.
constexpr double kArmAbductionRad = DegToRad(10.0);

struct Side {
  double sign;         // +1 left, -1 right
  const char* prefix;  // marker prefix "L" / "R"
  const char* name;    // "left" / "right"
};
constexpr std::array<Side, 2> kSides = {{{+1.0, "L", "left"}, {-1.0, "R", "right"}}};

double DistanceToSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                         const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double length_sq = ab.squaredNorm();
  const double t = length_sq > 0.0 ? std::clamp((p - a).dot(ab) / length_sq, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// Local frame of a limb bone in the base pose: the hanging-limb directions
// (forward, lateral) carried along by the smallest rotation from "down" to
// the bone direction, so a raised arm's lateral side points where the
// anatomy has it (T-pose: up) rather than along the bone.
struct BoneFrame {
  Eigen::Vector3d along;
  Eigen::Vector3d forward;
  Eigen::Vector3d lateral;
};
BoneFrame MakeBoneFrame(const Eigen::Vector3d& direction, const Eigen::Vector3d& up,
                        const Eigen::Vector3d& forward, const Eigen::Vector3d& lateral) {
  const Eigen::Quaterniond down_to_bone = Eigen::Quaterniond::FromTwoVectors(-up, direction);
  return {direction.normalized(), down_to_bone * forward, down_to_bone * lateral};
}

// Places markers and capsules from world positions in the base pose and
// stores them in segment frames.
class Dresser {
 public:
  Dresser(std::vector<std::optional<RigidTransform>> world_from_segment, double marker_diameter_m)
      : world_from_segment_(std::move(world_from_segment)), marker_diameter_m_(marker_diameter_m) {}

  Eigen::Vector3d Origin(SegmentIndex segment) const {
    return world_from_segment_[segment.value()]->translation_m();
  }

  void AddCapsule(std::string name, SegmentIndex segment_a, const Eigen::Vector3d& a_in_world,
                  SegmentIndex segment_b, const Eigen::Vector3d& b_in_world, double radius_m) {
    capsules_in_world_.push_back({a_in_world, b_in_world, radius_m});
    capsules_.push_back({std::move(name), segment_a, ToSegment(segment_a, a_in_world), segment_b,
                         ToSegment(segment_b, b_in_world), radius_m});
  }

  // The marker sits on the skin along `direction` from `anchor` (a point
  // inside the body, usually on a capsule axis): the first point that clears
  // every capsule by the marker radius plus its base. So it is never inside
  // a neighbouring capsule either. Capsules must all be added first.
  void AddMarker(std::string name, SegmentIndex segment, const Eigen::Vector3d& anchor_in_world,
                 const Eigen::Vector3d& direction) {
    const Eigen::Vector3d out = direction.normalized();
    const double clearance = 0.5 * marker_diameter_m_ + kMarkerBaseM;
    for (double t = 0.0; t <= kMaxSurfaceSearchM; t += kSurfaceStepM) {
      const Eigen::Vector3d marker_in_world = anchor_in_world + t * out;
      if (ClearanceM(marker_in_world) >= clearance) {
        markers_.push_back(
            {std::move(name), segment, ToSegment(segment, marker_in_world), marker_diameter_m_});
        return;
      }
    }
    if (unplaced_.empty()) unplaced_ = std::move(name);
  }

  // Fails naming the first marker that found no skin within reach (a body
  // far from human proportions).
  Status status() const {
    if (unplaced_.empty()) return Status::Ok();
    return InvalidArgumentError("marker " + unplaced_ + " found no body surface within " +
                                std::to_string(kMaxSurfaceSearchM) +
                                " m; the skeleton's proportions are not human");
  }

  std::vector<MarkerAttachment> TakeMarkers() { return std::move(markers_); }
  std::vector<CapsuleAttachment> TakeCapsules() { return std::move(capsules_); }

 private:
  // Distance from `p` to the nearest capsule surface (negative inside).
  double ClearanceM(const Eigen::Vector3d& p) const {
    double clearance = std::numeric_limits<double>::infinity();
    for (const Capsule& c : capsules_in_world_) {
      clearance =
          std::min(clearance, DistanceToSegment(p, c.a_in_world_m, c.b_in_world_m) - c.radius_m);
    }
    return clearance;
  }

  Eigen::Vector3d ToSegment(SegmentIndex segment, const Eigen::Vector3d& p_in_world) const {
    return world_from_segment_[segment.value()]->Inverse() * p_in_world;
  }

  std::vector<std::optional<RigidTransform>> world_from_segment_;
  double marker_diameter_m_;
  std::vector<Capsule> capsules_in_world_;
  std::vector<MarkerAttachment> markers_;
  std::vector<CapsuleAttachment> capsules_;
  std::string unplaced_;
};

// The descendant of `segment` furthest from its origin (an end site such as
// the head top or a finger tip), or nullopt when none is further than
// `min_distance_m`.
std::optional<Eigen::Vector3d> FurthestDescendant(
    const Skeleton& skeleton, const std::vector<std::optional<RigidTransform>>& world,
    SegmentIndex segment, double min_distance_m) {
  const Eigen::Vector3d origin = world[segment.value()]->translation_m();
  std::optional<Eigen::Vector3d> best;
  double best_distance = min_distance_m;
  std::vector<SegmentIndex> stack = skeleton.Children(segment);
  while (!stack.empty()) {
    const SegmentIndex s = stack.back();
    stack.pop_back();
    const Eigen::Vector3d p = world[s.value()]->translation_m();
    if ((p - origin).norm() > best_distance) {
      best_distance = (p - origin).norm();
      best = p;
    }
    for (SegmentIndex child : skeleton.Children(s)) stack.push_back(child);
  }
  return best;
}

struct LimbSegments {
  SegmentIndex collar, shoulder, elbow, wrist, hip, knee, ankle, foot;
};
using Limbs = std::array<LimbSegments, 2>;  // left, right

// Finds the segments markers ride on; parts the convention's table lacks
// are taken from the hierarchy (an upper arm is the elbow's parent).
Result<Limbs> FindLimbs(const Skeleton& skeleton, const BodyPartMap& map) {
  const auto parent_or = [&](SegmentIndex part, SegmentIndex child) {
    return part.valid() ? part : skeleton.segment(child).parent;
  };
  Limbs limbs;
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    LimbSegments& l = limbs[side];
    l.elbow = map.Segment(left ? BodyPart::kLeftElbow : BodyPart::kRightElbow);
    l.wrist = map.Segment(left ? BodyPart::kLeftWrist : BodyPart::kRightWrist);
    l.knee = map.Segment(left ? BodyPart::kLeftKnee : BodyPart::kRightKnee);
    l.foot = map.Segment(left ? BodyPart::kLeftFoot : BodyPart::kRightFoot);
    l.shoulder =
        parent_or(map.Segment(left ? BodyPart::kLeftShoulder : BodyPart::kRightShoulder), l.elbow);
    l.hip = parent_or(map.Segment(left ? BodyPart::kLeftHip : BodyPart::kRightHip), l.knee);
    l.ankle = parent_or(map.Segment(left ? BodyPart::kLeftAnkle : BodyPart::kRightAnkle), l.foot);
    if (!l.shoulder.valid() || !l.hip.valid() || !l.ankle.valid()) {
      return NotFoundError(std::string("skeleton has no ") + kSides[side].name +
                           " shoulder, hip or ankle segment");
    }
    l.collar = skeleton.segment(l.shoulder).parent;
    if (!l.collar.valid()) {
      return NotFoundError(std::string("the ") + kSides[side].name + " shoulder segment '" +
                           skeleton.segment(l.shoulder).name + "' has no parent");
    }
  }
  return limbs;
}

SegmentIndex RootOf(const Skeleton& skeleton, SegmentIndex segment) {
  while (skeleton.segment(segment).parent.valid()) segment = skeleton.segment(segment).parent;
  return segment;
}

// The body's frame, size and trunk landmarks in the base pose, from which
// capsules and markers are placed.
struct Body {
  SegmentIndex pelvis;
  SegmentIndex chest;
  SegmentIndex lower_chest;  // carries T10: the segment below the chest where there is one
  SegmentIndex head;
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  Eigen::Vector3d left = Eigen::Vector3d::Zero();
  Eigen::Vector3d forward = Eigen::Vector3d::Zero();
  double size = 1.0;   // stature / reference stature
  double girth = 1.0;  // size * girth_scale
  Eigen::Vector3d head_origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d head_centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d neck_base = Eigen::Vector3d::Zero();  // between the shoulders
  Eigen::Vector3d hip_mid = Eigen::Vector3d::Zero();    // between the hips
  Eigen::Vector3d trunk_up = Eigen::Vector3d::Zero();   // hip_mid towards neck_base
  double trunk_length = 0.0;                            // m
  Eigen::Vector3d pelvis_centre = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, 2> hand_dir = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};

  // The point `fraction` of the way up the trunk axis.
  Eigen::Vector3d Trunk(double fraction) const {
    return hip_mid + fraction * trunk_length * trunk_up;
  }
};

Status CheckMarkerSetOptions(const MarkerSetOptions& options) {
  if (!(options.marker_diameter_m > 0.0) || !std::isfinite(options.marker_diameter_m)) {
    return InvalidArgumentError("MarkerSetOptions.marker_diameter_m must be positive");
  }
  if (!(options.girth_scale > 0.0) || !std::isfinite(options.girth_scale)) {
    return InvalidArgumentError("MarkerSetOptions.girth_scale must be positive");
  }
  return Status::Ok();
}

// Pelvis, chest, lower chest and head segments.
Status FindTrunkSegments(const Skeleton& skeleton, const BodyPartMap& map, const Limbs& limbs,
                         Body& b) {
  b.pelvis = map.Segment(BodyPart::kPelvis).valid() ? map.Segment(BodyPart::kPelvis)
                                                    : RootOf(skeleton, limbs[0].hip);
  b.chest = map.Segment(BodyPart::kChest).valid() ? map.Segment(BodyPart::kChest)
                                                  : skeleton.segment(limbs[0].collar).parent;
  b.head = map.Segment(BodyPart::kHead);
  if (!b.chest.valid() || !b.head.valid()) {
    return NotFoundError("skeleton has no chest or head segment");
  }
  // T10 rides on the segment below the chest (the lower back) where there is one.
  const SegmentIndex chest_parent = skeleton.segment(b.chest).parent;
  b.lower_chest = chest_parent.valid() && chest_parent != b.pelvis ? chest_parent : b.chest;
  return Status::Ok();
}

// Body frame, size and landmarks at rest.
Status MeasureBody(const Skeleton& skeleton, Axis up_axis,
                   const std::vector<std::optional<RigidTransform>>& world, const Dresser& dresser,
                   const Limbs& limbs, const MarkerSetOptions& options, Body& b) {
  const auto at = [&](SegmentIndex s) { return dresser.Origin(s); };
  b.up = Eigen::Vector3d::Unit(static_cast<int>(up_axis));
  const Eigen::Vector3d up = b.up;
  const Eigen::Vector3d hips_across = at(limbs[0].hip) - at(limbs[1].hip);
  const Eigen::Vector3d left_raw = hips_across - hips_across.dot(up) * up;
  if (left_raw.norm() < 1e-6) {
    return InvalidArgumentError("the hip joints coincide across the up axis; cannot tell left");
  }
  b.left = left_raw.normalized();
  b.forward = b.left.cross(up);

  // Size: head top above the lowest point (a toe or heel joint).
  b.head_origin = at(b.head);
  const Eigen::Vector3d shoulder_mid = 0.5 * (at(limbs[0].shoulder) + at(limbs[1].shoulder));
  const Eigen::Vector3d head_top =
      FurthestDescendant(skeleton, world, b.head, 0.02)
          .value_or(b.head_origin + up * std::max(0.05, (b.head_origin - shoulder_mid).dot(up)));
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& w : world) lowest = std::min(lowest, w->translation_m().dot(up));
  const double stature_m = head_top.dot(up) - lowest;
  if (!(stature_m > 0.3)) {
    return InvalidArgumentError("skeleton's base pose is not upright along " +
                                std::string(AxisName(up_axis)) + " (head top " +
                                std::to_string(stature_m) + " m above the feet)");
  }
  b.size = stature_m / kReferenceStatureM;
  b.girth = b.size * options.girth_scale;

  // Trunk landmarks: pelvis centre between the hips, neck base between the
  // shoulders, the trunk axis between them.
  b.hip_mid = 0.5 * (at(limbs[0].hip) + at(limbs[1].hip));
  b.neck_base = shoulder_mid;
  b.trunk_length = (b.neck_base - b.hip_mid).norm();
  b.trunk_up = (b.neck_base - b.hip_mid).normalized();
  b.pelvis_centre = b.Trunk(0.1);
  b.head_centre = head_top - up * (kHeadRadiusM * b.girth);
  // Hands point to the finger-tip end site, or on along the forearm.
  for (int side = 0; side < 2; ++side) {
    const LimbSegments& l = limbs[side];
    const Eigen::Vector3d hand_tip =
        FurthestDescendant(skeleton, world, l.wrist, 0.01).value_or(2 * at(l.wrist) - at(l.elbow));
    b.hand_dir[side] = (hand_tip - at(l.wrist)).normalized();
  }
  return Status::Ok();
}

// Capsules first: markers are placed on their surface.
void AddCapsules(const Body& b, const Limbs& limbs, Dresser& dresser) {
  const auto at = [&](SegmentIndex s) { return dresser.Origin(s); };
  dresser.AddCapsule("pelvis", b.pelvis, b.pelvis_centre + b.left * (kPelvisHalfWidthM * b.size),
                     b.pelvis, b.pelvis_centre - b.left * (kPelvisHalfWidthM * b.size),
                     kPelvisRadiusM * b.girth);
  dresser.AddCapsule("lower_trunk", b.pelvis, b.Trunk(0.30), b.lower_chest, b.Trunk(0.50),
                     kLowerTrunkRadiusM * b.girth);
  const Eigen::Vector3d chest_top = b.neck_base - b.trunk_up * (0.09 * b.size);
  dresser.AddCapsule("upper_trunk", b.chest, b.Trunk(0.62), b.chest, chest_top,
                     kUpperTrunkRadiusM * b.girth);
  dresser.AddCapsule("neck", b.chest, b.neck_base, b.head, b.head_origin, kNeckRadiusM * b.girth);
  dresser.AddCapsule("head", b.head, b.head_centre, b.head, b.head_centre, kHeadRadiusM * b.girth);
  for (int side = 0; side < 2; ++side) {
    const LimbSegments& l = limbs[side];
    const std::string name = kSides[side].name;
    dresser.AddCapsule(name + "_upper_arm", l.shoulder, at(l.shoulder), l.shoulder, at(l.elbow),
                       kUpperArmRadiusM * b.girth);
    dresser.AddCapsule(name + "_forearm", l.elbow, at(l.elbow), l.elbow, at(l.wrist),
                       kForearmRadiusM * b.girth);
    dresser.AddCapsule(name + "_hand", l.wrist, at(l.wrist) + b.hand_dir[side] * (0.03 * b.size),
                       l.wrist, at(l.wrist) + b.hand_dir[side] * (0.09 * b.size),
                       kHandRadiusM * b.girth);
    dresser.AddCapsule(name + "_thigh", l.hip, at(l.hip), l.hip, at(l.knee),
                       kThighRadiusM * b.girth);
    dresser.AddCapsule(name + "_shank", l.knee, at(l.knee), l.knee, at(l.ankle),
                       kShankRadiusM * b.girth);
    dresser.AddCapsule(name + "_foot", l.ankle, at(l.ankle), l.ankle, at(l.foot),
                       kFootRadiusM * b.girth);
  }
}

void AddHeadAndTrunkMarkers(const Body& b, Dresser& dresser) {
  // Head: four markers around the head, front ones wider apart.
  dresser.AddMarker("LFHD", b.head, b.head_centre, 0.8 * b.forward + 0.55 * b.left + 0.1 * b.up);
  dresser.AddMarker("RFHD", b.head, b.head_centre, 0.8 * b.forward - 0.55 * b.left + 0.1 * b.up);
  dresser.AddMarker("LBHD", b.head, b.head_centre, -0.8 * b.forward + 0.5 * b.left + 0.1 * b.up);
  dresser.AddMarker("RBHD", b.head, b.head_centre, -0.8 * b.forward - 0.5 * b.left + 0.1 * b.up);
  // Trunk: C7 and clavicle notch at the neck base, sternum and T10 at the
  // xiphoid level, and the right-scapula marker that breaks the symmetry.
  dresser.AddMarker("C7", b.chest, b.neck_base, -b.forward + 0.3 * b.up);
  dresser.AddMarker("T10", b.lower_chest, b.Trunk(0.55), -b.forward);
  dresser.AddMarker("CLAV", b.chest, b.neck_base - b.trunk_up * (0.03 * b.size),
                    b.forward + 0.1 * b.up);
  dresser.AddMarker("STRN", b.chest, b.Trunk(0.62), b.forward);
  dresser.AddMarker("RBAK", b.chest, b.Trunk(0.80), -b.forward - 0.45 * b.left);
  // Pelvis: iliac spines, front ones wider apart than back ones.
  for (const Side& s : kSides) {
    dresser.AddMarker(std::string(s.prefix) + "ASI", b.pelvis,
                      b.pelvis_centre + b.left * (s.sign * 0.06 * b.size),
                      b.forward + 0.25 * s.sign * b.left + 0.1 * b.up);
  }
  for (const Side& s : kSides) {
    dresser.AddMarker(
        std::string(s.prefix) + "PSI", b.pelvis,
        b.pelvis_centre + b.left * (s.sign * 0.035 * b.size) + b.trunk_up * (0.02 * b.size),
        -b.forward + 0.1 * b.up);
  }
}

void AddArmMarkers(const Body& b, const Limbs& limbs, Dresser& dresser) {
  const auto at = [&](SegmentIndex s) { return dresser.Origin(s); };
  // Arms. Upper-arm markers at different heights left and right, as sets
  // are worn so that labelling can tell the sides apart.
  for (int side = 0; side < 2; ++side) {
    const LimbSegments& l = limbs[side];
    const Side& s = kSides[side];
    const std::string p = s.prefix;
    const Eigen::Vector3d lateral = s.sign * b.left;
    const Eigen::Vector3d shoulder = at(l.shoulder), elbow = at(l.elbow), wrist = at(l.wrist);
    const BoneFrame upper_arm = MakeBoneFrame(elbow - shoulder, b.up, b.forward, lateral);
    const BoneFrame forearm = MakeBoneFrame(wrist - elbow, b.up, b.forward, lateral);
    const BoneFrame hand = MakeBoneFrame(b.hand_dir[side], b.up, b.forward, lateral);
    const double upa_fraction = side == 0 ? 0.45 : 0.62;
    dresser.AddMarker(p + "SHO", l.collar, shoulder, b.up + 0.15 * lateral);
    dresser.AddMarker(p + "UPA", l.shoulder, shoulder + upa_fraction * (elbow - shoulder),
                      upper_arm.lateral - 0.35 * upper_arm.forward);
    dresser.AddMarker(p + "ELB", l.shoulder, elbow, upper_arm.lateral);
    dresser.AddMarker(p + "FRM", l.elbow, elbow + 0.5 * (wrist - elbow),
                      forearm.lateral - 0.6 * forearm.forward);
    // Wrist bar: thumb side (A) in front, little-finger side (B) behind, for
    // the hanging arm with the palm towards the thigh.
    dresser.AddMarker(p + "WRA", l.elbow, wrist, forearm.forward);
    dresser.AddMarker(p + "WRB", l.elbow, wrist, -forearm.forward);
    dresser.AddMarker(p + "FIN", l.wrist, wrist + hand.along * (0.075 * b.size), hand.lateral);
  }
}

void AddLegMarkers(const Body& b, const Limbs& limbs, Dresser& dresser) {
  const auto at = [&](SegmentIndex s) { return dresser.Origin(s); };
  // Legs. Thigh and shank markers at different heights left and right.
  for (int side = 0; side < 2; ++side) {
    const LimbSegments& l = limbs[side];
    const Side& s = kSides[side];
    const std::string p = s.prefix;
    const Eigen::Vector3d lateral = s.sign * b.left;
    const Eigen::Vector3d hip = at(l.hip), knee = at(l.knee), ankle = at(l.ankle),
                          ball = at(l.foot);
    const BoneFrame thigh = MakeBoneFrame(knee - hip, b.up, b.forward, lateral);
    const BoneFrame shank = MakeBoneFrame(ankle - knee, b.up, b.forward, lateral);
    Eigen::Vector3d foot_forward = ball - ankle;
    foot_forward -= foot_forward.dot(b.up) * b.up;
    foot_forward = foot_forward.norm() > 1e-6 ? foot_forward.normalized() : b.forward;
    const double thi_fraction = side == 0 ? 0.5 : 0.65;
    const double tib_fraction = side == 0 ? 0.55 : 0.4;
    dresser.AddMarker(p + "THI", l.hip, hip + thi_fraction * (knee - hip),
                      thigh.lateral + 0.2 * thigh.forward);
    dresser.AddMarker(p + "KNE", l.hip, knee, thigh.lateral);
    dresser.AddMarker(p + "TIB", l.knee, knee + tib_fraction * (ankle - knee),
                      shank.lateral + 0.3 * shank.forward);
    dresser.AddMarker(p + "ANK", l.knee, ankle, shank.lateral);
    // Heel a little below the ankle centre, towards the sole.
    const double ankle_above_ball = (ankle - ball).dot(b.up);
    dresser.AddMarker(p + "HEE", l.ankle, ankle - b.up * (0.4 * ankle_above_ball), -foot_forward);
    dresser.AddMarker(p + "TOE", l.ankle, ball, b.up + 0.2 * foot_forward);
  }
}

}  // namespace

Result<Performer> MakePerformer(const Skeleton& skeleton, Axis up_axis,
                                const MarkerSetOptions& options) {
  MOCAP_RETURN_IF_ERROR(CheckMarkerSetOptions(options));
  const std::optional<BodyPartMap> map = DetectBodyPartMap(skeleton);
  if (!map) {
    return NotFoundError(
        "skeleton body parts not recognised (expected CMU ASF or CMU BVH segment names)");
  }
  MOCAP_ASSIGN_OR_RETURN(const Limbs limbs, FindLimbs(skeleton, *map));
  Body body;
  MOCAP_RETURN_IF_ERROR(FindTrunkSegments(skeleton, *map, limbs, body));

  const Motion base(skeleton, 1, 1.0);
  std::vector<std::optional<RigidTransform>> world = ComputeWorldFromSegment(base, FrameIndex(0));
  Dresser dresser(world, options.marker_diameter_m);
  MOCAP_RETURN_IF_ERROR(MeasureBody(skeleton, up_axis, world, dresser, limbs, options, body));
  AddCapsules(body, limbs, dresser);
  AddHeadAndTrunkMarkers(body, dresser);
  AddArmMarkers(body, limbs, dresser);
  AddLegMarkers(body, limbs, dresser);

  MOCAP_RETURN_IF_ERROR(dresser.status());
  Performer performer;
  performer.skeleton = skeleton;
  performer.markers = dresser.TakeMarkers();
  performer.capsules = dresser.TakeCapsules();
  return performer;
}

Skeleton MakeDefaultSkeleton(double height_m) {
  const double h = height_m;
  Skeleton skeleton;
  // Segment frames are aligned with the world in the base pose (as in BVH),
  // so bones lie along different axes; Z is the axis of the trunk and legs.
  skeleton.set_bone_axis(Axis::kZ);
  const auto add = [&](const std::string& name, std::optional<SegmentIndex> parent,
                       const Eigen::Vector3d& offset_in_h, bool end_site = false) {
    Segment segment;
    segment.name = name;
    segment.parent = parent.value_or(SegmentIndex());
    segment.parent_from_segment_base = RigidTransform::FromTranslation(offset_in_h * h);
    segment.end_site = end_site;
    const Result<SegmentIndex> index = skeleton.AddSegment(std::move(segment));
    // Names are fixed here: a clash is a programming error.
    MOCAP_CHECK(index.ok(), "MakeDefaultSkeleton: " + index.status().ToString());
    // The parent's bone runs to this child: record its signed length (negative
    // for bones hanging down the -Z axis).
    if (parent) {
      Segment& p = skeleton.mutable_segment(*parent);
      const double length = offset_in_h.norm() * h;
      if (p.bone_length_m == 0.0) p.bone_length_m = offset_in_h.z() < 0.0 ? -length : length;
    }
    return *index;
  };
  const double sin_abd = std::sin(kArmAbductionRad), cos_abd = std::cos(kArmAbductionRad);
  const SegmentIndex hips =
      add("Hips", std::nullopt, {0.0, 0.0, kHipJointHeight + kPelvisOriginAboveHips});
  const double pelvis_height = kHipJointHeight + kPelvisOriginAboveHips;
  const SegmentIndex lumbar = add("Chest", hips, {0.0, 0.0, kLumbarHeight - pelvis_height});
  const SegmentIndex thorax = add("Chest2", lumbar, {0.0, 0.0, kThoraxHeight - kLumbarHeight});
  const SegmentIndex neck = add("Neck", thorax, {0.0, 0.0, kNeckHeight - kThoraxHeight});
  const SegmentIndex head = add("Head", neck, {kHeadForward, 0.0, kHeadHeight - kNeckHeight});
  add("Head_end", head, {0.0, 0.0, 1.0 - kHeadHeight}, true);
  for (const Side& s : kSides) {
    const std::string side = s.sign > 0 ? "Left" : "Right";
    const SegmentIndex collar = add(
        side + "Collar", thorax, {0.0, s.sign * kCollarHalfWidth, kCollarHeight - kThoraxHeight});
    const SegmentIndex shoulder = add(
        side + "Shoulder", collar,
        {0.0, s.sign * (kShoulderHalfWidth - kCollarHalfWidth), kShoulderHeight - kCollarHeight});
    const SegmentIndex elbow =
        add(side + "Elbow", shoulder,
            {0.0, s.sign * kUpperArmLength * sin_abd, -kUpperArmLength * cos_abd});
    const SegmentIndex wrist = add(
        side + "Wrist", elbow, {0.0, s.sign * kForearmLength * sin_abd, -kForearmLength * cos_abd});
    add(side + "Wrist_end", wrist, {0.0, s.sign * kHandLength * sin_abd, -kHandLength * cos_abd},
        true);
  }
  for (const Side& s : kSides) {
    const std::string side = s.sign > 0 ? "Left" : "Right";
    const SegmentIndex hip =
        add(side + "Hip", hips, {0.0, s.sign * kHipJointHalfWidth, -kPelvisOriginAboveHips});
    const SegmentIndex knee = add(side + "Knee", hip, {0.0, 0.0, -kThighLength});
    const SegmentIndex ankle = add(side + "Ankle", knee, {0.0, 0.0, -kShankLength});
    const double ankle_height = kHipJointHeight - kThighLength - kShankLength;
    const SegmentIndex toe =
        add(side + "Toe", ankle, {kBallForward, 0.0, kBallHeight - ankle_height});
    add(side + "Toe_end", toe, {kToeTipForward - kBallForward, 0.0, kToeTipHeight - kBallHeight},
        true);
  }
  return skeleton;
}

Result<SceneTrack> MakePerformerTrack(const Performer& performer, const Motion& motion,
                                      const RigidTransform& world_from_motion) {
  const Skeleton& expected = performer.skeleton;
  const Skeleton& actual = motion.skeleton();
  if (actual.size() != expected.size()) {
    return InvalidArgumentError("motion skeleton has " + std::to_string(actual.size()) +
                                " segments but the performer's has " +
                                std::to_string(expected.size()));
  }
  for (int s = 0; s < actual.size(); ++s) {
    const Segment& a = actual.segment(SegmentIndex(s));
    const Segment& e = expected.segment(SegmentIndex(s));
    if (a.name != e.name || a.parent != e.parent) {
      return InvalidArgumentError("motion skeleton segment " + std::to_string(s) + " is '" +
                                  a.name + "' but the performer's is '" + e.name + "'");
    }
  }
  if (motion.num_frames() < 1) return InvalidArgumentError("motion has no frames");

  SceneTrack track;
  track.kind = "performer";
  for (const MarkerAttachment& m : performer.markers) {
    track.marker_names.push_back(m.name);
    track.marker_diameter_m.push_back(m.diameter_m);
  }
  track.sample_rate_hz = motion.frame_rate_hz();
  track.num_samples = motion.num_frames();
  track.num_capsules = static_cast<int>(performer.capsules.size());
  track.marker_in_world_m.reserve(performer.markers.size() *
                                  static_cast<std::size_t>(motion.num_frames()));
  track.capsules.reserve(performer.capsules.size() * static_cast<std::size_t>(motion.num_frames()));
  const Eigen::Vector3d missing =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  for (int f = 0; f < motion.num_frames(); ++f) {
    const auto motion_from_segment = ComputeWorldFromSegment(motion, FrameIndex(f));
    const auto in_world = [&](SegmentIndex segment, const Eigen::Vector3d& p_in_segment) {
      const auto& t = motion_from_segment[segment.value()];
      return t ? Eigen::Vector3d(world_from_motion * (*t * p_in_segment)) : missing;
    };
    for (const MarkerAttachment& m : performer.markers) {
      track.marker_in_world_m.push_back(in_world(m.segment, m.offset_in_segment_m));
    }
    for (const CapsuleAttachment& c : performer.capsules) {
      track.capsules.push_back({in_world(c.segment_a, c.a_in_segment_m),
                                in_world(c.segment_b, c.b_in_segment_m), c.radius_m});
    }
  }
  MOCAP_RETURN_IF_ERROR(ValidateSceneTrack(track));
  return track;
}

RigidTransform CentreMotionInVolume(const Motion& motion) {
  // Right-handed rotations taking the file's up axis to +Z: Y up is +90
  // degrees about X (Y -> Z, Z -> -Y); X up is -90 degrees about Y.
  Eigen::Quaterniond upright_from_file_rotation = Eigen::Quaterniond::Identity();
  switch (motion.up_axis()) {
    case Axis::kX:
      upright_from_file_rotation = Eigen::AngleAxisd(-0.5 * kPi, Eigen::Vector3d::UnitY());
      break;
    case Axis::kY:
      upright_from_file_rotation = Eigen::AngleAxisd(0.5 * kPi, Eigen::Vector3d::UnitX());
      break;
    case Axis::kZ:
      break;
  }
  const RigidTransform upright_from_file = RigidTransform::FromRotation(upright_from_file_rotation);
  if (motion.num_segments() == 0) return upright_from_file;
  const SegmentIndex root = motion.skeleton().Roots().front();
  Eigen::Vector3d root_sum_in_file = Eigen::Vector3d::Zero();
  int count = 0;
  for (int f = 0; f < motion.num_frames(); ++f) {
    if (!motion.present(FrameIndex(f), root)) continue;
    root_sum_in_file += motion.parent_from_segment(FrameIndex(f), root).translation_m();
    ++count;
  }
  if (count == 0) return upright_from_file;
  const Eigen::Vector3d root_mean_in_upright = upright_from_file * (root_sum_in_file / count);
  // Horizontal shift only: the file's floor stays the world floor.
  const RigidTransform world_from_upright = RigidTransform::FromTranslation(
      Eigen::Vector3d(-root_mean_in_upright.x(), -root_mean_in_upright.y(), 0.0));
  return world_from_upright * upright_from_file;
}

}  // namespace mocap::simulators
