// A built-in procedural exercise routine in the manner of radio calisthenics,
// performed by the default skeleton: each exercise repeated several times
// with per-repetition variation in speed and amplitude, short rests between
// exercises, and exact frame labels, so the project has labelled data of its
// own for the analysis core.
//
// Timeline: rest_s standing (breathing slightly), then per block a 0.3 s
// blend from standing into the exercise's neutral pose, the repetitions, a
// 0.3 s blend back, and rest_s standing. The routine starts and ends exactly
// in the base pose. Each repetition starts and ends at its exercise's
// neutral pose with zero velocity (cosine profiles). Base periods: arm
// swing and arm circle 1.6 s, side bend and trunk twist 2.4 s (left and
// right), squat 2.2 s, jumping jack 1.2 s. Squats keep the feet planted (the
// root height follows from the leg geometry); jumping jacks hop about 6 cm
// (at 1.75 m) with the feet landing apart.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/motion.h"
#include "mocap/core/status.h"

namespace mocap::simulators {

enum class Exercise {
  kArmSwing,     // both arms swing forward-up and back, in phase
  kArmCircle,    // straight arms circling at the sides
  kSideBend,     // trunk bends left then right, arm over the head
  kTrunkTwist,   // arms out to the sides, trunk rotates left then right
  kSquat,        // knees and hips bend, arms rise forward
  kJumpingJack,  // jump feet apart with arms overhead, then back
};
std::string_view ExerciseName(Exercise exercise);  // "arm_swing", ...
// Duration of one repetition before per-repetition variation, seconds.
double ExerciseBasePeriodS(Exercise exercise);

struct ExerciseBlock {
  Exercise exercise;
  int repetitions = 4;
};

struct RoutineOptions {
  std::vector<ExerciseBlock> blocks = {
      {Exercise::kArmSwing, 4},  {Exercise::kArmCircle, 4}, {Exercise::kSideBend, 4},
      {Exercise::kTrunkTwist, 4}, {Exercise::kSquat, 4},    {Exercise::kJumpingJack, 6}};
  double frame_rate_hz = 120.0;  // in (0, 2000]
  double height_m = 1.75;        // performer height, in [1.0, 2.3]
  // Each repetition's duration x (1 +- this), uniform; in [0, 0.5).
  double speed_variation = 0.15;
  // Each repetition's amplitude x (1 +- this), uniform; in [0, 0.5).
  double amplitude_variation = 0.15;
  // Standing still before, between and after exercises (unlabelled), >= 0.
  double rest_s = 1.0;
  std::uint32_t seed = 1;  // std::mt19937 seed; same seed, same routine on every platform
};
// InvalidArgument naming the field ("RoutineOptions.blocks[2].repetitions")
// for values outside the ranges above, unknown exercises, repetitions < 1 or
// no blocks.
Status ValidateRoutineOptions(const RoutineOptions& options);

struct Routine {
  Motion motion;  // on MakeDefaultSkeleton(height_m), Z up
  // One interval per exercise block (covering its repetitions), named by
  // ExerciseName; rests and blends are unlabelled.
  std::vector<analysis::LabelInterval> labels;
  // One interval per repetition, named "<exercise>#<k>" (k from 1).
  std::vector<analysis::LabelInterval> repetitions;
};

// Deterministic for a given seed.
Result<Routine> MakeCalisthenicsRoutine(const RoutineOptions& options = {});

}  // namespace mocap::simulators
