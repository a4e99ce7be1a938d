#include "mocap/simulators/calisthenics.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>

#include <Eigen/Geometry>

#include "mocap/core/euler.h"
#include "mocap/simulators/performer.h"

namespace mocap::simulators {
namespace {

// Blend between the standing pose and an exercise's neutral pose at the
// start and end of each block.
constexpr double kBlendS = 0.3;
// One breath in a rest lasts about this long.
constexpr double kBreathS = 4.0;
// Highest arm abduction an exercise asks for, on top of the base pose's
// 10 degrees, so large amplitude draws do not take the arm over the head and
// down the other side.
constexpr double kMaxArmAbductionRad = DegToRad(165.0);

// Base period of one repetition, seconds.
double BasePeriodS(Exercise exercise) {
  switch (exercise) {
    case Exercise::kArmSwing:
      return 1.6;
    case Exercise::kArmCircle:
      return 1.6;
    case Exercise::kSideBend:
      return 2.4;  // left and right
    case Exercise::kTrunkTwist:
      return 2.4;  // left and right
    case Exercise::kSquat:
      return 2.2;
    case Exercise::kJumpingJack:
      return 1.2;
  }
  return 2.0;
}

bool IsKnownExercise(Exercise exercise) {
  return static_cast<int>(exercise) >= static_cast<int>(Exercise::kArmSwing) &&
         static_cast<int>(exercise) <= static_cast<int>(Exercise::kJumpingJack);
}

// A pose as joint angles relative to the base pose (all zero = standing).
// Segment frames are world-aligned in the base pose (X forward, Y left, Z
// up), so each angle is a rotation about one of those axes.
enum Dof : int {
  kRootForward,  // root translation from its base position, world, metres
  kRootLeft,
  kRootUp,
  kPelvisLeanForward,  // radians, as are all below
  kLumbarLeanLeft,
  kLumbarLeanForward,
  kLumbarTurnLeft,
  kThoraxLeanLeft,
  kThoraxLeanForward,
  kThoraxTurnLeft,
  kNeckLeanLeft,
  kNeckLeanForward,
  kNeckTurnLeft,
  kLimbDofsBegin,
};
// Per side; mirrored so that the same value means the same movement on
// either side.
enum LimbDof : int {
  kShoulderFlex,       // arm forward and up
  kShoulderAbduction,  // arm sideways and up, away from the body
  kElbowFlex,
  kHipFlex,       // thigh forward
  kHipAbduction,  // thigh sideways, away from the other leg
  kKneeFlex,
  kAnkleToesUp,     // foot relative to the shank (dorsiflexion)
  kAnkleInversion,  // sole towards the midline
  kNumLimbDofs,
};
constexpr int kNumDofs = kLimbDofsBegin + 2 * kNumLimbDofs;
constexpr int kLeft = 0;
constexpr int kRight = 1;

struct Pose {
  std::array<double, kNumDofs> dof{};
  double& operator[](Dof d) { return dof[d]; }
  double operator[](Dof d) const { return dof[d]; }
  double& limb(int side, LimbDof d) { return dof[kLimbDofsBegin + side * kNumLimbDofs + d]; }
  double limb(int side, LimbDof d) const { return dof[kLimbDofsBegin + side * kNumLimbDofs + d]; }
};

Pose Scaled(const Pose& pose, double w) {
  Pose out;
  for (int i = 0; i < kNumDofs; ++i) out.dof[i] = w * pose.dof[i];
  return out;
}

// 0 -> 1 -> 0 over u in [0, 1], with zero slope at both ends.
double Bump(double u) { return 0.5 * (1.0 - std::cos(2.0 * kPi * u)); }
// 0 -> 1 over u in [0, 1], with zero slope at both ends.
double Ease(double u) { return 0.5 * (1.0 - std::cos(kPi * std::clamp(u, 0.0, 1.0))); }

// Each spine joint's DOFs are laid out lean left, lean forward, turn left;
// these are offsets from its lean-left DOF.
constexpr int kLeanLeft = 0;
constexpr int kLeanForward = 1;
constexpr int kTurnLeft = 2;

// Splits a trunk movement (one of the offsets above) over the lower back,
// the chest and the neck.
void SetSpine(Pose& pose, int move, double angle_rad) {
  pose[static_cast<Dof>(kLumbarLeanLeft + move)] += 0.45 * angle_rad;
  pose[static_cast<Dof>(kThoraxLeanLeft + move)] += 0.35 * angle_rad;
  pose[static_cast<Dof>(kNeckLeanLeft + move)] += 0.20 * angle_rad;
}

// The default skeleton's segments and leg geometry.
struct Rig {
  SegmentIndex hips, chest, chest2, neck;
  std::array<SegmentIndex, 2> shoulder, elbow, hip, knee, ankle;
  double thigh_m = 0.0;
  double shank_m = 0.0;
  double hip_below_root_m = 0.0;
  double height_m = 0.0;
};

Rig MakeRig(const Skeleton& skeleton, double height_m) {
  const auto find = [&](const std::string& name) { return *skeleton.Find(name); };
  Rig rig;
  rig.hips = find("Hips");
  rig.chest = find("Chest");
  rig.chest2 = find("Chest2");
  rig.neck = find("Neck");
  for (int side : {kLeft, kRight}) {
    const std::string prefix = side == kLeft ? "Left" : "Right";
    rig.shoulder[side] = find(prefix + "Shoulder");
    rig.elbow[side] = find(prefix + "Elbow");
    rig.hip[side] = find(prefix + "Hip");
    rig.knee[side] = find(prefix + "Knee");
    rig.ankle[side] = find(prefix + "Ankle");
  }
  const auto offset = [&](SegmentIndex s) {
    return skeleton.segment(s).parent_from_segment_base.translation_m();
  };
  rig.thigh_m = offset(rig.knee[kLeft]).norm();
  rig.shank_m = offset(rig.ankle[kLeft]).norm();
  rig.hip_below_root_m = -offset(rig.hip[kLeft]).z();
  rig.height_m = height_m;
  return rig;
}

// Squat of knee flexion `knee_rad` with the feet flat and where they stand:
// the shank tilts forward over the ankle, the thigh back to the hip, the
// pelvis leans a little, and the root follows from the leg lengths.
void SetSquat(Pose& pose, const Rig& rig, double knee_rad) {
  const double shank_tilt = 0.42 * knee_rad;
  const double thigh_tilt = knee_rad - shank_tilt;
  const double pelvis_lean = 0.35 * thigh_tilt;
  const double h = rig.hip_below_root_m;
  pose[kRootForward] += rig.shank_m * std::sin(shank_tilt) - rig.thigh_m * std::sin(thigh_tilt) +
                        h * std::sin(pelvis_lean);
  pose[kRootUp] += rig.shank_m * (std::cos(shank_tilt) - 1.0) +
                   rig.thigh_m * (std::cos(thigh_tilt) - 1.0) + h * (std::cos(pelvis_lean) - 1.0);
  pose[kPelvisLeanForward] += pelvis_lean;
  SetSpine(pose, kLeanForward, -0.3 * pelvis_lean);  // keeps the chest more upright
  for (int side : {kLeft, kRight}) {
    pose.limb(side, kHipFlex) += thigh_tilt + pelvis_lean;
    pose.limb(side, kKneeFlex) += knee_rad;
    pose.limb(side, kAnkleToesUp) += shank_tilt;
  }
}

// The pose at phase p in [0, 1) of one repetition of amplitude `amp`
// (1 = nominal). p = 0 and p -> 1 give the exercise's neutral pose, reached
// with zero velocity.
Pose ExercisePose(Exercise exercise, double p, double amp, const Rig& rig) {
  Pose pose;
  const bool first_half = p < 0.5;
  const double half = first_half ? Bump(2.0 * p) : Bump(2.0 * p - 1.0);
  const auto arm_abduction = [](double rad) { return std::min(rad, kMaxArmAbductionRad); };
  switch (exercise) {
    case Exercise::kArmSwing: {
      // Forward and up to above the head, back down, then behind the body.
      const double flex = first_half ? DegToRad(140.0) * amp * half : -DegToRad(45.0) * amp * half;
      for (int side : {kLeft, kRight}) {
        pose.limb(side, kShoulderFlex) = flex;
        pose.limb(side, kElbowFlex) = DegToRad(10.0) * Bump(p);
      }
      break;
    }
    case Exercise::kArmCircle: {
      // Up at the sides passing in front, down passing behind.
      const double lift = Bump(p);
      for (int side : {kLeft, kRight}) {
        pose.limb(side, kShoulderAbduction) = arm_abduction(DegToRad(150.0) * amp * lift);
        pose.limb(side, kShoulderFlex) = DegToRad(70.0) * amp * std::sin(2.0 * kPi * p) * lift;
      }
      break;
    }
    case Exercise::kSideBend: {
      // Bend left with the right arm over the head, then the mirror image.
      const double lean = DegToRad(35.0) * amp * half;
      SetSpine(pose, kLeanLeft, first_half ? lean : -lean);
      const int raised = first_half ? kRight : kLeft;
      pose.limb(raised, kShoulderAbduction) = arm_abduction(DegToRad(150.0) * amp * half);
      pose.limb(raised, kElbowFlex) = DegToRad(15.0) * half;
      break;
    }
    case Exercise::kTrunkTwist: {
      // Arms out to the sides (the neutral pose); the trunk turns left then
      // right, the arms swinging across the body with it.
      const double turn = DegToRad(45.0) * amp * half;
      SetSpine(pose, kTurnLeft, first_half ? turn : -turn);
      const int leading = first_half ? kLeft : kRight;
      for (int side : {kLeft, kRight}) {
        pose.limb(side, kShoulderAbduction) = DegToRad(80.0);
        pose.limb(side, kShoulderFlex) =
            (side == leading ? -DegToRad(30.0) : DegToRad(45.0)) * amp * half;
        pose.limb(side, kElbowFlex) = DegToRad(20.0) * half;
      }
      break;
    }
    case Exercise::kSquat: {
      const double depth = Bump(p);
      SetSquat(pose, rig, DegToRad(90.0) * amp * depth);
      for (int side : {kLeft, kRight}) {
        pose.limb(side, kShoulderFlex) = DegToRad(85.0) * std::min(amp, 1.2) * depth;
      }
      break;
    }
    case Exercise::kJumpingJack: {
      // Out: feet apart, arms overhead; back in. One hop each way.
      const double spread = Bump(p);
      const double leg_abduction = DegToRad(10.0) * amp * spread;
      const double jump_m = 0.06 * (rig.height_m / 1.75) * amp;
      const double hop = std::sin(2.0 * kPi * p);
      // Abducted legs are shorter vertically; the root drops so that the feet
      // land on the floor.
      pose[kRootUp] =
          -(rig.thigh_m + rig.shank_m) * (1.0 - std::cos(leg_abduction)) + jump_m * hop * hop;
      for (int side : {kLeft, kRight}) {
        pose.limb(side, kShoulderAbduction) = arm_abduction(DegToRad(150.0) * amp * spread);
        pose.limb(side, kHipAbduction) = leg_abduction;
        pose.limb(side, kAnkleInversion) = leg_abduction;  // soles stay level
      }
      break;
    }
  }
  return pose;
}

// Standing, breathing: the chest rises and falls slightly. Exactly the base
// pose at the first and last frame of a rest of `frames` frames.
Pose RestPose(int frame, int frames, double frame_rate_hz) {
  Pose pose;
  if (frames < 2) return pose;
  const double rest_s = frames / frame_rate_hz;
  const int breaths = std::max(1, static_cast<int>(std::lround(rest_s / kBreathS)));
  pose[kThoraxLeanForward] =
      -DegToRad(1.5) * Bump(static_cast<double>(frame) * breaths / (frames - 1));
  return pose;
}

Eigen::Quaterniond Rx(double rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitX()));
}
Eigen::Quaterniond Ry(double rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitY()));
}
Eigen::Quaterniond Rz(double rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitZ()));
}

void SetFrame(const Pose& pose, const Rig& rig, FrameIndex frame, Motion& motion) {
  const Skeleton& skeleton = motion.skeleton();
  const auto set = [&](SegmentIndex s, const Eigen::Quaterniond& rotation,
                       const Eigen::Vector3d& extra_translation_m = Eigen::Vector3d::Zero()) {
    const Eigen::Vector3d& base = skeleton.segment(s).parent_from_segment_base.translation_m();
    motion.set_parent_from_segment(frame, s, RigidTransform(rotation, base + extra_translation_m));
  };
  // Positive lean left tilts the segment's top towards +Y: a negative turn
  // about the forward axis X.
  const auto spine = [&](SegmentIndex s, Dof lean_left) {
    const Dof lean_forward = static_cast<Dof>(lean_left + kLeanForward);
    const Dof turn_left = static_cast<Dof>(lean_left + kTurnLeft);
    set(s, Rz(pose[turn_left]) * Ry(pose[lean_forward]) * Rx(-pose[lean_left]));
  };
  set(rig.hips, Ry(pose[kPelvisLeanForward]),
      Eigen::Vector3d(pose[kRootForward], pose[kRootLeft], pose[kRootUp]));
  spine(rig.chest, kLumbarLeanLeft);
  spine(rig.chest2, kThoraxLeanLeft);
  spine(rig.neck, kNeckLeanLeft);
  for (int side : {kLeft, kRight}) {
    // Sideways movements mirror: +Y is away from the body on the left only.
    const double away = side == kLeft ? 1.0 : -1.0;
    // Flexion brings a hanging limb forward (+X): a negative turn about Y.
    set(rig.shoulder[side],
        Rx(away * pose.limb(side, kShoulderAbduction)) * Ry(-pose.limb(side, kShoulderFlex)));
    set(rig.elbow[side], Ry(-pose.limb(side, kElbowFlex)));
    set(rig.hip[side], Rx(away * pose.limb(side, kHipAbduction)) * Ry(-pose.limb(side, kHipFlex)));
    set(rig.knee[side], Ry(pose.limb(side, kKneeFlex)));
    set(rig.ankle[side],
        Rx(-away * pose.limb(side, kAnkleInversion)) * Ry(-pose.limb(side, kAnkleToesUp)));
  }
}

// A stretch of the routine, in frames.
struct Piece {
  enum class Kind { kRest, kBlendIn, kRepetition, kBlendOut };
  Kind kind;
  Exercise exercise = Exercise::kArmSwing;
  double amplitude = 1.0;
  int begin = 0;
  int frames = 0;
};

int FramesFor(double seconds, double frame_rate_hz) {
  return static_cast<int>(std::lround(seconds * frame_rate_hz));
}

}  // namespace

double ExerciseBasePeriodS(Exercise exercise) { return BasePeriodS(exercise); }

std::string_view ExerciseName(Exercise exercise) {
  switch (exercise) {
    case Exercise::kArmSwing:
      return "arm_swing";
    case Exercise::kArmCircle:
      return "arm_circle";
    case Exercise::kSideBend:
      return "side_bend";
    case Exercise::kTrunkTwist:
      return "trunk_twist";
    case Exercise::kSquat:
      return "squat";
    case Exercise::kJumpingJack:
      return "jumping_jack";
  }
  return "unknown";
}

Status ValidateRoutineOptions(const RoutineOptions& options) {
  if (options.blocks.empty()) {
    return InvalidArgumentError("RoutineOptions.blocks must hold at least one exercise block");
  }
  for (std::size_t i = 0; i < options.blocks.size(); ++i) {
    const ExerciseBlock& block = options.blocks[i];
    const std::string field = "RoutineOptions.blocks[" + std::to_string(i) + "]";
    if (!IsKnownExercise(block.exercise)) {
      return InvalidArgumentError(field + ".exercise is not a known exercise");
    }
    if (block.repetitions < 1) {
      return InvalidArgumentError(field + ".repetitions must be >= 1 (got " +
                                  std::to_string(block.repetitions) + ")");
    }
  }
  if (!(options.frame_rate_hz > 0.0 && options.frame_rate_hz <= 2000.0)) {
    return InvalidArgumentError("RoutineOptions.frame_rate_hz must be in (0, 2000] (got " +
                                std::to_string(options.frame_rate_hz) + ")");
  }
  if (!(options.height_m >= 1.0 && options.height_m <= 2.3)) {
    return InvalidArgumentError("RoutineOptions.height_m must be in [1.0, 2.3] m (got " +
                                std::to_string(options.height_m) + ")");
  }
  if (!(options.speed_variation >= 0.0 && options.speed_variation < 0.5)) {
    return InvalidArgumentError("RoutineOptions.speed_variation must be in [0, 0.5) (got " +
                                std::to_string(options.speed_variation) + ")");
  }
  if (!(options.amplitude_variation >= 0.0 && options.amplitude_variation < 0.5)) {
    return InvalidArgumentError("RoutineOptions.amplitude_variation must be in [0, 0.5) (got " +
                                std::to_string(options.amplitude_variation) + ")");
  }
  if (!(options.rest_s >= 0.0 && std::isfinite(options.rest_s))) {
    return InvalidArgumentError("RoutineOptions.rest_s must be >= 0 s (got " +
                                std::to_string(options.rest_s) + ")");
  }
  return Status::Ok();
}

Result<Routine> MakeCalisthenicsRoutine(const RoutineOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateRoutineOptions(options));
  const double rate = options.frame_rate_hz;

  // Lay out the routine: rest, then per block blend in, repetitions, blend
  // out, rest. Durations are whole frames so repetitions tile exactly.
  std::mt19937 random(options.seed);
  // Uniform in [-1, 1) from the raw 32-bit output, the same on every
  // standard library (std::uniform_real_distribution is not).
  const auto uniform = [&random] {
    return 2.0 * (static_cast<double>(random()) / 4294967296.0) - 1.0;
  };
  Routine routine;
  std::vector<Piece> pieces;
  int frame = 0;
  const auto add = [&](Piece piece) {
    piece.begin = frame;
    frame += piece.frames;
    if (piece.frames > 0) pieces.push_back(piece);
    return piece;
  };
  const int rest_frames = FramesFor(options.rest_s, rate);
  const int blend_frames = FramesFor(kBlendS, rate);
  add({Piece::Kind::kRest, Exercise::kArmSwing, 1.0, 0, rest_frames});
  for (const ExerciseBlock& block : options.blocks) {
    const std::string name(ExerciseName(block.exercise));
    add({Piece::Kind::kBlendIn, block.exercise, 1.0, 0, blend_frames});
    const int block_begin = frame;
    for (int k = 0; k < block.repetitions; ++k) {
      const double duration_s =
          BasePeriodS(block.exercise) * (1.0 + options.speed_variation * uniform());
      const double amplitude = 1.0 + options.amplitude_variation * uniform();
      const Piece rep = add({Piece::Kind::kRepetition, block.exercise, amplitude, 0,
                             std::max(1, FramesFor(duration_s, rate))});
      routine.repetitions.push_back(
          {{rep.begin, rep.begin + rep.frames}, name + "#" + std::to_string(k + 1)});
    }
    routine.labels.push_back({{block_begin, frame}, name});
    add({Piece::Kind::kBlendOut, block.exercise, 1.0, 0, blend_frames});
    add({Piece::Kind::kRest, block.exercise, 1.0, 0, rest_frames});
  }

  const Skeleton skeleton = MakeDefaultSkeleton(options.height_m);
  const Rig rig = MakeRig(skeleton, options.height_m);
  routine.motion = Motion(skeleton, frame, rate);
  routine.motion.set_up_axis(Axis::kZ);
  for (const Piece& piece : pieces) {
    for (int i = 0; i < piece.frames; ++i) {
      const double u = static_cast<double>(i) / piece.frames;
      Pose pose;
      switch (piece.kind) {
        case Piece::Kind::kRest:
          pose = RestPose(i, piece.frames, rate);
          break;
        case Piece::Kind::kBlendIn:
          pose = Scaled(ExercisePose(piece.exercise, 0.0, 1.0, rig), Ease(u));
          break;
        case Piece::Kind::kRepetition:
          pose = ExercisePose(piece.exercise, u, piece.amplitude, rig);
          break;
        case Piece::Kind::kBlendOut:
          pose = Scaled(ExercisePose(piece.exercise, 0.0, 1.0, rig),
                        1.0 - Ease(static_cast<double>(i + 1) / piece.frames));
          break;
      }
      SetFrame(pose, rig, FrameIndex(piece.begin + i), routine.motion);
    }
  }
  return routine;
}

}  // namespace mocap::simulators
