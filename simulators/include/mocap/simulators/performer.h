// The virtual performer: a skeleton wearing a marker set, with its body
// approximated by capsules that hide markers from cameras. The default
// marker set (39 markers, placed like common full-body sets: head, trunk,
// pelvis, arms, legs; asymmetric so left and right can be told apart) is
// attached automatically to any skeleton whose body parts the core knows
// (CMU ASF, CMU BVH, and the built-in performer, which uses CMU BVH names).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "mocap/core/ids.h"
#include "mocap/core/motion.h"
#include "mocap/core/rigid_transform.h"
#include "mocap/core/skeleton.h"
#include "mocap/core/status.h"
#include "mocap/simulators/scene.h"

namespace mocap::simulators {

struct MarkerAttachment {
  std::string name;                       // e.g. "LASI"
  SegmentIndex segment;                   // the segment it rides on
  Eigen::Vector3d offset_in_segment_m;    // marker centre in that segment's frame
  double diameter_m = 0.014;
};

struct CapsuleAttachment {
  std::string name;          // e.g. "left_thigh"
  SegmentIndex segment_a;    // end a rides on this segment
  Eigen::Vector3d a_in_segment_m;
  SegmentIndex segment_b;    // end b rides on this one (often the same)
  Eigen::Vector3d b_in_segment_m;
  double radius_m = 0.0;
};

struct Performer {
  Skeleton skeleton;
  std::vector<MarkerAttachment> markers;
  std::vector<CapsuleAttachment> capsules;
};

struct MarkerSetOptions {
  double marker_diameter_m = 0.014;  // 14 mm, the common full-body size
  // Body build used for capsule radii, as a scale on an adult of 1.75 m.
  // Radii also scale with the skeleton's stature (head top above the lowest
  // joint in the base pose) / 1.75 m.
  double girth_scale = 1.0;
};

// Attaches the default marker set and body capsules to `skeleton`, placed
// from the joint centres of its base pose (up = `up_axis`, left = from the
// right hip to the left hip, forward = left x up). Works for any base pose
// with the body upright (arms hanging, as the default skeleton and CMU BVH,
// or a T-pose, as CMU ASF): limb markers are placed in each bone's own
// anatomical directions.
//
// 17 capsules: pelvis, lower and upper trunk, neck, head (a sphere), and per
// side upper arm, forearm, hand, thigh, shank, foot. Each marker starts from
// a point on a bone or the trunk axis and moves out along its direction
// until it clears every capsule by its radius plus a 3 mm base, so it sits
// on the skin and lies outside every capsule in the base pose. Segments:
// head markers on the head; C7, CLAV, STRN, RBAK on the chest; T10 on the
// segment below the chest; ASI/PSI on the pelvis; SHO on the collar (the
// shoulder segment's parent); UPA, ELB on the upper arm (the segment whose
// origin is the shoulder); FRM, WRA (thumb side), WRB on the forearm; FIN on
// the hand (wrist segment); THI, KNE on the thigh; TIB, ANK on the shank;
// HEE, TOE on the foot (the ankle segment). LUPA/RUPA, LTHI/RTHI and
// LTIB/RTIB sit at different heights and RBAK is on the right only, so the
// two sides can be told apart.
//
// Fails (NotFound) when the skeleton's body parts are not recognised, and
// (InvalidArgument) for bad options or a base pose that is not upright
// along `up_axis`.
Result<Performer> MakePerformer(const Skeleton& skeleton, Axis up_axis,
                                const MarkerSetOptions& options = {});

// The built-in performer's skeleton: an adult of `height_m` (> 0), CMU BVH
// segment names, metres, Z up, facing +X (left = +Y), standing on the floor
// at the origin. Proportions are Winter's segment-length fractions of height.
// Base pose: standing straight, feet hip-width apart and parallel, arms
// hanging at the sides 10 degrees away from the body with straight elbows
// and the palms towards the thighs; the head top (end site "Head_end") at
// `height_m`. Segments: Hips (root), Chest, Chest2, Neck, Head; Left/Right
// Collar, Shoulder, Elbow, Wrist; Left/Right Hip, Knee, Ankle, Toe (the ball
// of the foot); end sites Head_end, *Wrist_end (finger tips), *Toe_end. All
// segment frames are world-aligned in the base pose (as in BVH), so joint
// rotations are about the body's forward (X), left (Y) and up (Z) axes.
// bone_axis() is Z; bone_length_m is the distance to the first child,
// negative for bones that hang down.
Skeleton MakeDefaultSkeleton(double height_m = 1.75);

// Samples the performer moving as `motion` does (its skeleton must be the
// performer's: same segment names and parents) into a scene of kind
// "performer": markers and capsules in the world frame, which is
// `world_from_motion` times the motion's lab frame (use it to turn a Y-up
// file upright into a Z-up rig and place it in the volume). One sample per
// motion frame at the motion's frame rate; markers and capsule ends on
// missing segments are NaN.
Result<SceneTrack> MakePerformerTrack(const Performer& performer, const Motion& motion,
                                      const RigidTransform& world_from_motion);

// world_from_motion that stands a motion recorded with `motion.up_axis()`
// upright in the Z-up world (a rotation taking its up axis to +Z) and shifts
// it horizontally so that the root's mean floor position over the take is
// at the world origin. Heights are kept: the file's floor (up = 0) becomes
// the world floor.
RigidTransform CentreMotionInVolume(const Motion& motion);

}  // namespace mocap::simulators
