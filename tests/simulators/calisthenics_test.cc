#include "mocap/simulators/calisthenics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "mocap/core/body_parts.h"
#include "mocap/core/kinematics.h"
#include "mocap/simulators/performer.h"

namespace mocap::simulators {
namespace {

using ::testing::HasSubstr;

constexpr std::array<Exercise, 6> kAllExercises = {Exercise::kArmSwing, Exercise::kArmCircle,
                                                   Exercise::kSideBend, Exercise::kTrunkTwist,
                                                   Exercise::kSquat,    Exercise::kJumpingJack};

// World joint positions of every frame, computed once per routine.
class Joints {
 public:
  explicit Joints(const Motion& motion) : skeleton_(motion.skeleton()) {
    for (int f = 0; f < motion.num_frames(); ++f) {
      const auto world = ComputeWorldFromSegment(motion, FrameIndex(f));
      std::vector<Eigen::Vector3d> row;
      for (const auto& w : world) row.push_back(w->translation_m());
      frames_.push_back(std::move(row));
    }
  }
  const Eigen::Vector3d& At(int frame, const std::string& name) const {
    return frames_[frame][skeleton_.Find(name)->value()];
  }
  int num_frames() const { return static_cast<int>(frames_.size()); }
  int num_joints() const { return skeleton_.size(); }
  const Eigen::Vector3d& At(int frame, int joint) const { return frames_[frame][joint]; }

 private:
  Skeleton skeleton_;
  std::vector<std::vector<Eigen::Vector3d>> frames_;
};

class RoutineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    routine_ = new Routine(std::move(MakeCalisthenicsRoutine(RoutineOptions{})).value());
    joints_ = new Joints(routine_->motion);
  }
  static void TearDownTestSuite() {
    delete routine_;
    delete joints_;
  }
  // The label of the (single) block of `exercise` in the default routine.
  static const analysis::LabelInterval& Block(Exercise exercise) {
    for (const auto& label : routine_->labels) {
      if (label.name == ExerciseName(exercise)) return label;
    }
    ADD_FAILURE() << "no block " << ExerciseName(exercise);
    return routine_->labels.front();
  }
  static const analysis::LabelInterval& BlockOf(const analysis::LabelInterval& rep) {
    const std::string exercise = rep.name.substr(0, rep.name.find('#'));
    for (const auto& label : routine_->labels) {
      if (label.name == exercise) return label;
    }
    ADD_FAILURE() << "no block for " << rep.name;
    return routine_->labels.front();
  }
  static Routine* routine_;
  static Joints* joints_;
};
Routine* RoutineTest::routine_ = nullptr;
Joints* RoutineTest::joints_ = nullptr;

TEST_F(RoutineTest, IsOnTheDefaultSkeletonZUpAtTheRequestedRate) {
  const Motion& motion = routine_->motion;
  EXPECT_EQ(motion.up_axis(), Axis::kZ);
  EXPECT_EQ(motion.frame_rate_hz(), 120.0);
  const Skeleton expected = MakeDefaultSkeleton(1.75);
  ASSERT_EQ(motion.num_segments(), expected.size());
  for (int s = 0; s < expected.size(); ++s) {
    EXPECT_EQ(motion.skeleton().segment(SegmentIndex(s)).name,
              expected.segment(SegmentIndex(s)).name);
  }
  EXPECT_TRUE(DetectBodyPartMap(motion.skeleton()).has_value());
  // Starts and ends standing in the base pose.
  const Motion base(expected, 1, 120.0);
  const Joints standing(base);
  for (int j = 0; j < standing.num_joints(); ++j) {
    EXPECT_LT((joints_->At(0, j) - standing.At(0, j)).norm(), 1e-9);
    EXPECT_LT((joints_->At(joints_->num_frames() - 1, j) - standing.At(0, j)).norm(), 1e-9);
  }
  // Length: the repetitions at their base periods plus blends and rests.
  double expected_s = 7 * RoutineOptions{}.rest_s + 6 * 2 * 0.3;
  for (const ExerciseBlock& block : RoutineOptions{}.blocks) {
    expected_s += block.repetitions * ExerciseBasePeriodS(block.exercise);
  }
  EXPECT_NEAR(motion.num_frames() / 120.0, expected_s, 0.15 * expected_s);
}

TEST_F(RoutineTest, LabelsCoverEachBlocksRepetitionsExactlyAndInOrder) {
  const RoutineOptions options;
  ASSERT_EQ(routine_->labels.size(), options.blocks.size());
  std::size_t rep = 0;
  int previous_end = 0;
  for (std::size_t b = 0; b < options.blocks.size(); ++b) {
    const analysis::LabelInterval& label = routine_->labels[b];
    EXPECT_EQ(label.name, ExerciseName(options.blocks[b].exercise));
    // Rests (and blends) between blocks are unlabelled.
    EXPECT_GE(label.frames.begin - previous_end, static_cast<int>(options.rest_s * 120.0)) << b;
    int expected_begin = label.frames.begin;
    for (int k = 1; k <= options.blocks[b].repetitions; ++k, ++rep) {
      ASSERT_LT(rep, routine_->repetitions.size());
      const analysis::LabelInterval& r = routine_->repetitions[rep];
      EXPECT_EQ(r.name, label.name + "#" + std::to_string(k));
      EXPECT_EQ(r.frames.begin, expected_begin) << r.name;  // reps tile the block
      EXPECT_GT(r.frames.size(), 0);
      expected_begin = r.frames.end;
    }
    EXPECT_EQ(label.frames.end, expected_begin) << label.name;
    previous_end = label.frames.end;
  }
  EXPECT_EQ(rep, routine_->repetitions.size());
  EXPECT_GE(routine_->motion.num_frames() - previous_end, static_cast<int>(options.rest_s * 120.0));
}

TEST_F(RoutineTest, RepetitionDurationsVaryWithinTheConfiguredRange) {
  const RoutineOptions options;
  std::size_t rep = 0;
  for (const ExerciseBlock& block : options.blocks) {
    const double base_s = ExerciseBasePeriodS(block.exercise);
    double shortest = std::numeric_limits<double>::infinity(), longest = 0.0;
    for (int k = 0; k < block.repetitions; ++k, ++rep) {
      const double duration_s = routine_->repetitions[rep].frames.size() / 120.0;
      EXPECT_GE(duration_s, base_s * (1.0 - options.speed_variation) - 1.0 / 120.0);
      EXPECT_LE(duration_s, base_s * (1.0 + options.speed_variation) + 1.0 / 120.0);
      shortest = std::min(shortest, duration_s);
      longest = std::max(longest, duration_s);
    }
    EXPECT_GT(longest - shortest, 0.02 * base_s) << ExerciseName(block.exercise);
  }

  // Without variation every repetition lasts the base period.
  RoutineOptions steady;
  steady.speed_variation = 0.0;
  steady.amplitude_variation = 0.0;
  steady.frame_rate_hz = 50.0;
  const Result<Routine> routine = MakeCalisthenicsRoutine(steady);
  ASSERT_TRUE(routine.ok()) << routine.status();
  rep = 0;
  for (const ExerciseBlock& block : steady.blocks) {
    for (int k = 0; k < block.repetitions; ++k, ++rep) {
      EXPECT_NEAR(routine->repetitions[rep].frames.size() / 50.0,
                  ExerciseBasePeriodS(block.exercise), 0.5 / 50.0);
    }
  }
}

TEST_F(RoutineTest, RepetitionsStartAtTheNeutralPoseAtRest) {
  for (const analysis::LabelInterval& rep : routine_->repetitions) {
    const int f = rep.frames.begin;
    const analysis::LabelInterval& block = BlockOf(rep);
    for (int j = 0; j < joints_->num_joints(); ++j) {
      // The same pose at every repetition start of a block...
      EXPECT_LT((joints_->At(f, j) - joints_->At(block.frames.begin, j)).norm(), 1e-9) << rep.name;
      // ...passed through with (nearly) zero velocity: slow compared with the
      // joint's mean speed over the repetition (a profile that started at
      // full speed would be faster than the mean here).
      double path_m = 0.0;
      for (int g = rep.frames.begin + 1; g < rep.frames.end; ++g) {
        path_m += (joints_->At(g, j) - joints_->At(g - 1, j)).norm();
      }
      const double mean_m_per_frame = path_m / (rep.frames.size() - 1);
      if (mean_m_per_frame < 0.001) continue;  // a joint that hardly moves
      const double boundary_m_per_frame =
          0.5 * (joints_->At(f + 1, j) - joints_->At(f - 1, j)).norm();
      EXPECT_LT(boundary_m_per_frame, 0.15 * mean_m_per_frame)
          << rep.name << " " << routine_->motion.skeleton().segment(SegmentIndex(j)).name;
    }
  }
}

TEST_F(RoutineTest, MovesContinuously) {
  // No joint jumps. Speeds and accelerations stay human: the fastest (a
  // hand tip swinging overhead) under 12 m/s and 250 m/s^2. A jump of 2 cm
  // between frames or a 2 m/s kink in velocity would break the second bound.
  const double rate = routine_->motion.frame_rate_hz();
  double fastest = 0.0, hardest = 0.0;
  for (int f = 1; f + 1 < joints_->num_frames(); ++f) {
    for (int j = 0; j < joints_->num_joints(); ++j) {
      const Eigen::Vector3d& before = joints_->At(f - 1, j);
      const Eigen::Vector3d& now = joints_->At(f, j);
      const Eigen::Vector3d& after = joints_->At(f + 1, j);
      fastest = std::max(fastest, (now - before).norm() * rate);
      hardest = std::max(hardest, (after - 2.0 * now + before).norm() * rate * rate);
    }
  }
  EXPECT_LT(fastest, 12.0);
  EXPECT_GT(fastest, 2.0);  // and it does move
  EXPECT_LT(hardest, 250.0);
}

TEST_F(RoutineTest, FeetStayPlantedDuringSquats) {
  const analysis::LabelInterval& squat = Block(Exercise::kSquat);
  const double root_base_z = joints_->At(0, "Hips").z();
  double lowest_root_z = root_base_z;
  for (int f = squat.frames.begin; f < squat.frames.end; ++f) {
    for (const char* joint : {"LeftAnkle", "RightAnkle", "LeftToe", "RightToe"}) {
      const Eigen::Vector3d& p = joints_->At(f, joint);
      EXPECT_LT((p - joints_->At(0, joint)).norm(), 0.02) << joint << " frame " << f;
    }
    // The balls of the feet stay on the floor.
    EXPECT_LT(joints_->At(f, "LeftToe").z(), 0.03);
    EXPECT_LT(joints_->At(f, "RightToe").z(), 0.03);
    lowest_root_z = std::min(lowest_root_z, joints_->At(f, "Hips").z());
  }
  // A real squat: the hips drop by a good part of the thigh.
  EXPECT_GT(root_base_z - lowest_root_z, 0.15);
}

TEST_F(RoutineTest, JumpingJacksLeaveTheFloorWithFeetApart) {
  const analysis::LabelInterval& jacks = Block(Exercise::kJumpingJack);
  const double root_base_z = joints_->At(0, "Hips").z();
  const double feet_base_m = (joints_->At(0, "LeftAnkle") - joints_->At(0, "RightAnkle")).norm();
  double highest_root_z = 0.0, widest_m = 0.0, highest_wrist_z = 0.0;
  for (int f = jacks.frames.begin; f < jacks.frames.end; ++f) {
    highest_root_z = std::max(highest_root_z, joints_->At(f, "Hips").z());
    widest_m =
        std::max(widest_m, (joints_->At(f, "LeftAnkle") - joints_->At(f, "RightAnkle")).norm());
    highest_wrist_z = std::max(highest_wrist_z, joints_->At(f, "LeftWrist").z());
  }
  EXPECT_GT(highest_root_z - root_base_z, 0.04);
  EXPECT_LT(highest_root_z - root_base_z, 0.10);
  EXPECT_GT(widest_m - feet_base_m, 0.1);
  EXPECT_GT(highest_wrist_z, joints_->At(0, "Head_end").z());  // arms overhead
}

// The left wrist's path through one repetition, averaged over a block's
// repetitions, sampled at fixed phases.
std::vector<Eigen::Vector3d> MeanWristPath(const Routine& routine, const Joints& joints,
                                           Exercise exercise) {
  constexpr int kSamples = 40;
  std::vector<Eigen::Vector3d> path(kSamples, Eigen::Vector3d::Zero());
  int reps = 0;
  for (const analysis::LabelInterval& rep : routine.repetitions) {
    if (rep.name.rfind(std::string(ExerciseName(exercise)) + "#", 0) != 0) continue;
    for (int i = 0; i < kSamples; ++i) {
      const int f = rep.frames.begin + i * rep.frames.size() / kSamples;
      path[i] += joints.At(f, "LeftWrist") - joints.At(f, "Hips");
    }
    ++reps;
  }
  for (auto& p : path) p /= std::max(reps, 1);
  return path;
}

TEST_F(RoutineTest, EachExerciseMovesTheWristItsOwnWay) {
  std::map<Exercise, std::vector<Eigen::Vector3d>> paths;
  for (Exercise e : kAllExercises) paths[e] = MeanWristPath(*routine_, *joints_, e);
  for (Exercise a : kAllExercises) {
    for (Exercise b : kAllExercises) {
      if (a >= b) continue;
      double sum = 0.0;
      for (std::size_t i = 0; i < paths[a].size(); ++i) sum += (paths[a][i] - paths[b][i]).norm();
      EXPECT_GT(sum / static_cast<double>(paths[a].size()), 0.08)
          << ExerciseName(a) << " vs " << ExerciseName(b);
    }
  }
  // And the wrist does move in each (relative to the root).
  for (Exercise e : kAllExercises) {
    double extent = 0.0;
    for (const auto& p : paths[e]) extent = std::max(extent, (p - paths[e].front()).norm());
    EXPECT_GT(extent, 0.2) << ExerciseName(e);
  }
}

TEST(CalisthenicsTest, IsDeterministicForASeed) {
  RoutineOptions options;
  options.blocks = {{Exercise::kSideBend, 3}, {Exercise::kJumpingJack, 3}};
  options.frame_rate_hz = 30.0;
  const Result<Routine> a = MakeCalisthenicsRoutine(options);
  const Result<Routine> b = MakeCalisthenicsRoutine(options);
  options.seed = 2;
  const Result<Routine> c = MakeCalisthenicsRoutine(options);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  ASSERT_EQ(a->motion.num_frames(), b->motion.num_frames());
  for (int f = 0; f < a->motion.num_frames(); ++f) {
    for (int s = 0; s < a->motion.num_segments(); ++s) {
      const RigidTransform& ta = a->motion.parent_from_segment(FrameIndex(f), SegmentIndex(s));
      const RigidTransform& tb = b->motion.parent_from_segment(FrameIndex(f), SegmentIndex(s));
      ASSERT_EQ(ta.translation_m(), tb.translation_m());
      ASSERT_EQ(ta.rotation().coeffs(), tb.rotation().coeffs());
    }
  }
  ASSERT_EQ(a->repetitions.size(), c->repetitions.size());
  bool durations_differ = false;
  for (std::size_t r = 0; r < a->repetitions.size(); ++r) {
    EXPECT_EQ(a->repetitions[r].frames, b->repetitions[r].frames);
    durations_differ =
        durations_differ || a->repetitions[r].frames.size() != c->repetitions[r].frames.size();
  }
  EXPECT_TRUE(durations_differ);
}

TEST(CalisthenicsTest, AmplitudeVariationChangesHowFarEachRepetitionGoes) {
  RoutineOptions options;
  options.blocks = {{Exercise::kTrunkTwist, 5}};
  options.speed_variation = 0.0;
  options.amplitude_variation = 0.3;
  const Result<Routine> routine = MakeCalisthenicsRoutine(options);
  ASSERT_TRUE(routine.ok()) << routine.status();
  const Joints joints(routine->motion);
  double least = std::numeric_limits<double>::infinity(), most = 0.0;
  for (const analysis::LabelInterval& rep : routine->repetitions) {
    double reach = 0.0;  // furthest forward the left wrist goes
    for (int f = rep.frames.begin; f < rep.frames.end; ++f) {
      reach = std::max(reach, std::abs(joints.At(f, "LeftWrist").x()));
    }
    least = std::min(least, reach);
    most = std::max(most, reach);
  }
  EXPECT_GT(most - least, 0.03);
}

TEST(CalisthenicsTest, PerformerHeightIsTheOption) {
  RoutineOptions options;
  options.blocks = {{Exercise::kArmSwing, 1}};
  options.height_m = 1.6;
  const Result<Routine> routine = MakeCalisthenicsRoutine(options);
  ASSERT_TRUE(routine.ok()) << routine.status();
  const Joints joints(routine->motion);
  EXPECT_NEAR(joints.At(0, "Head_end").z(), 1.6, 0.02 * 1.6);
}

TEST(CalisthenicsTest, InvalidOptionsNameTheField) {
  const auto message = [](RoutineOptions options) {
    const Status status = ValidateRoutineOptions(options);
    EXPECT_FALSE(status.ok());
    EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument);
    EXPECT_FALSE(MakeCalisthenicsRoutine(options).ok());
    return status.message();
  };
  EXPECT_TRUE(ValidateRoutineOptions(RoutineOptions{}).ok());
  RoutineOptions o;
  o.blocks.clear();
  EXPECT_THAT(message(o), HasSubstr("blocks"));
  o = {};
  o.blocks[2].repetitions = 0;
  EXPECT_THAT(message(o), HasSubstr("blocks[2].repetitions"));
  o = {};
  o.blocks[0].exercise = static_cast<Exercise>(42);
  EXPECT_THAT(message(o), HasSubstr("blocks[0].exercise"));
  for (double rate : {0.0, -5.0, 2000.5, std::nan("")}) {
    o = {};
    o.frame_rate_hz = rate;
    EXPECT_THAT(message(o), HasSubstr("frame_rate_hz"));
  }
  for (double v : {-0.1, 0.5, 0.7}) {
    o = {};
    o.speed_variation = v;
    EXPECT_THAT(message(o), HasSubstr("speed_variation"));
    o = {};
    o.amplitude_variation = v;
    EXPECT_THAT(message(o), HasSubstr("amplitude_variation"));
  }
  o = {};
  o.rest_s = -1.0;
  EXPECT_THAT(message(o), HasSubstr("rest_s"));
  for (double h : {0.9, 2.4}) {
    o = {};
    o.height_m = h;
    EXPECT_THAT(message(o), HasSubstr("height_m"));
  }
  // The edges that are allowed.
  o = {};
  o.frame_rate_hz = 2000.0;
  o.height_m = 2.3;
  o.rest_s = 0.0;
  o.blocks = {{Exercise::kSquat, 1}};
  EXPECT_TRUE(ValidateRoutineOptions(o).ok());
  const Result<Routine> fast = MakeCalisthenicsRoutine(o);
  ASSERT_TRUE(fast.ok()) << fast.status();
  EXPECT_EQ(fast->labels.size(), 1u);
}

TEST(CalisthenicsTest, ExerciseNames) {
  EXPECT_EQ(ExerciseName(Exercise::kArmSwing), "arm_swing");
  EXPECT_EQ(ExerciseName(Exercise::kArmCircle), "arm_circle");
  EXPECT_EQ(ExerciseName(Exercise::kSideBend), "side_bend");
  EXPECT_EQ(ExerciseName(Exercise::kTrunkTwist), "trunk_twist");
  EXPECT_EQ(ExerciseName(Exercise::kSquat), "squat");
  EXPECT_EQ(ExerciseName(Exercise::kJumpingJack), "jumping_jack");
}

}  // namespace
}  // namespace mocap::simulators

#include "mocap/core/analysis/motion_library.h"

namespace mocap::simulators {
namespace {

// The routine's skeleton (CMU BVH names) renamed to `rename`'s spelling,
// the same samples: a motion from another tool.
Motion Renamed(const Motion& motion, const std::map<std::string, std::string>& rename,
               const std::string& prefix) {
  Skeleton skeleton;
  for (int s = 0; s < motion.skeleton().size(); ++s) {
    Segment segment = motion.skeleton().segment(SegmentIndex(s));
    const auto it = rename.find(segment.name);
    segment.name = prefix + (it != rename.end() ? it->second : segment.name);
    EXPECT_TRUE(skeleton.AddSegment(segment).ok());
  }
  Motion out(skeleton, motion.num_frames(), motion.frame_rate_hz());
  out.set_up_axis(motion.up_axis());
  for (int f = 0; f < motion.num_frames(); ++f) {
    for (int s = 0; s < motion.skeleton().size(); ++s) {
      out.set_parent_from_segment(FrameIndex(f), SegmentIndex(s),
                                  motion.parent_from_segment(FrameIndex(f), SegmentIndex(s)));
      out.set_present(FrameIndex(f), SegmentIndex(s),
                      motion.present(FrameIndex(f), SegmentIndex(s)));
    }
  }
  return out;
}

// The same performance under Mixamo's and a humanoid's names gives the
// analysis core the same body-part trajectories as under CMU's.
TEST(CalisthenicsRoutine, OtherSkeletonNamingsGiveTheSameTrajectories) {
  RoutineOptions options;
  options.blocks = {{Exercise::kSquat, 1}};
  const Motion cmu = std::move(MakeCalisthenicsRoutine(options)).value().motion;
  const std::map<std::string, std::string> mixamo = {{"Chest2", "Spine2"},
                                                     {"LeftShoulder", "LeftArm"},
                                                     {"LeftElbow", "LeftForeArm"},
                                                     {"LeftWrist", "LeftHand"},
                                                     {"LeftHip", "LeftUpLeg"},
                                                     {"LeftKnee", "LeftLeg"},
                                                     {"LeftAnkle", "LeftFoot"},
                                                     {"LeftToe", "LeftToeBase"},
                                                     {"RightShoulder", "RightArm"},
                                                     {"RightElbow", "RightForeArm"},
                                                     {"RightWrist", "RightHand"},
                                                     {"RightHip", "RightUpLeg"},
                                                     {"RightKnee", "RightLeg"},
                                                     {"RightAnkle", "RightFoot"},
                                                     {"RightToe", "RightToeBase"},
                                                     {"Chest", "Spine"},
                                                     {"Chest3", "Spine3"},
                                                     {"LeftCollar", "LeftShoulder"},
                                                     {"RightCollar", "RightShoulder"}};
  const std::map<std::string, std::string> humanoid = {{"Chest2", "Chest"},
                                                       {"Chest", "Spine"},
                                                       {"LeftShoulder", "UpperArm_L"},
                                                       {"LeftElbow", "LowerArm_L"},
                                                       {"LeftWrist", "Hand_L"},
                                                       {"LeftHip", "UpperLeg_L"},
                                                       {"LeftKnee", "LowerLeg_L"},
                                                       {"LeftAnkle", "Foot_L"},
                                                       {"LeftToe", "Toes_L"},
                                                       {"RightShoulder", "UpperArm_R"},
                                                       {"RightElbow", "LowerArm_R"},
                                                       {"RightWrist", "Hand_R"},
                                                       {"RightHip", "UpperLeg_R"},
                                                       {"RightKnee", "LowerLeg_R"},
                                                       {"RightAnkle", "Foot_R"},
                                                       {"RightToe", "Toes_R"}};
  auto reference = analysis::ExtractTrajectories(cmu, "cmu", "cmu");
  ASSERT_TRUE(reference.ok()) << reference.status();
  for (const auto& [motion, convention] :
       {std::pair{Renamed(cmu, mixamo, "mixamorig:"), SkeletonConvention::kMixamo},
        std::pair{Renamed(cmu, humanoid, ""), SkeletonConvention::kHumanoid}}) {
    const auto map = DetectBodyPartMap(motion.skeleton());
    ASSERT_TRUE(map.has_value()) << ExplainNoBodyPartMap(motion.skeleton());
    EXPECT_EQ(map->convention, convention) << DescribeBodyPartMap(motion.skeleton(), *map);
    auto other = analysis::ExtractTrajectories(motion, "other", "other");
    ASSERT_TRUE(other.ok()) << other.status();
    for (BodyPart part : kPaperBodyParts) {
      const auto& a = reference->parts[static_cast<std::size_t>(part)];
      const auto& b = other->parts[static_cast<std::size_t>(part)];
      ASSERT_EQ(a.rows(), b.rows()) << BodyPartName(part);
      ASSERT_GT(a.rows(), 0) << BodyPartName(part);
      EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9) << BodyPartName(part);
    }
  }
}

}  // namespace
}  // namespace mocap::simulators
