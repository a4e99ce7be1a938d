#include "mocap/simulators/performer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "mocap/core/asf_amc.h"
#include "mocap/core/body_parts.h"
#include "mocap/core/kinematics.h"
#include "mocap/core/motion_file.h"
#include "mocap/simulators/calisthenics.h"
#include "mocap/testing/shared_data.h"

namespace mocap::simulators {
namespace {

using ::testing::HasSubstr;

const std::vector<std::string> kExpectedMarkers = {
    "LFHD", "RFHD", "LBHD", "RBHD", "C7",   "T10",  "CLAV", "STRN", "RBAK", "LASI",
    "RASI", "LPSI", "RPSI", "LSHO", "LUPA", "LELB", "LFRM", "LWRA", "LWRB", "LFIN",
    "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN", "LTHI", "LKNE", "LTIB",
    "LANK", "LHEE", "LTOE", "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE"};

double DistanceToSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                         const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t =
      ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

Eigen::Vector3d JointAt(const Motion& motion, int frame, const std::string& name) {
  return ComputeWorldFromSegment(motion, FrameIndex(frame))[motion.skeleton().Find(name)->value()]
      ->translation_m();
}

int MarkerIndex(const Performer& performer, const std::string& name) {
  for (std::size_t m = 0; m < performer.markers.size(); ++m) {
    if (performer.markers[m].name == name) return static_cast<int>(m);
  }
  ADD_FAILURE() << "no marker " << name;
  return 0;
}

// The performer standing in its base pose, in the skeleton's own lab frame.
SceneTrack BaseTrack(const Performer& performer) {
  const Motion base(performer.skeleton, 1, 100.0);
  Result<SceneTrack> track = MakePerformerTrack(performer, base, RigidTransform::Identity());
  EXPECT_TRUE(track.ok()) << track.status();
  return std::move(track).value();
}

// The invariants every dressed skeleton must meet in its base pose.
void ExpectWellDressed(const Performer& performer, Axis up_axis) {
  ASSERT_EQ(performer.markers.size(), kExpectedMarkers.size());
  std::set<std::string> names;
  for (const MarkerAttachment& m : performer.markers) names.insert(m.name);
  EXPECT_EQ(names, std::set<std::string>(kExpectedMarkers.begin(), kExpectedMarkers.end()));
  EXPECT_GE(performer.capsules.size(), 15u);

  const SceneTrack track = BaseTrack(performer);
  const int n = track.num_markers();
  for (int m = 0; m < n; ++m) {
    const Eigen::Vector3d p = track.MarkerAt(0, m);
    const double marker_radius = 0.5 * track.marker_diameter_m[m];
    double nearest_surface = std::numeric_limits<double>::infinity();
    for (int c = 0; c < track.num_capsules; ++c) {
      const Capsule& capsule = track.capsules[c];
      ASSERT_GT(capsule.radius_m, 0.0);
      const double d = DistanceToSegment(p, capsule.a_in_world_m, capsule.b_in_world_m);
      EXPECT_GT(d, capsule.radius_m + 0.5 * marker_radius)
          << track.marker_names[m] << " inside " << performer.capsules[c].name;
      nearest_surface = std::min(nearest_surface, d - capsule.radius_m);
    }
    // On the skin, not floating away from the body.
    EXPECT_LT(nearest_surface, marker_radius + 0.015) << track.marker_names[m];
    for (int other = m + 1; other < n; ++other) {
      EXPECT_GT((p - track.MarkerAt(0, other)).norm(), 0.03)
          << track.marker_names[m] << " and " << track.marker_names[other];
    }
  }

  // Sides: L markers to the left of the hips' midline, R to the right.
  const BodyPartMap map = *DetectBodyPartMap(performer.skeleton);
  const Motion base(performer.skeleton, 1, 100.0);
  const auto world = ComputeWorldFromSegment(base, FrameIndex(0));
  const auto origin = [&](BodyPart part) {
    return world[map.Segment(part).value()]->translation_m();
  };
  const Eigen::Vector3d up = Eigen::Vector3d::Unit(static_cast<int>(up_axis));
  Eigen::Vector3d left = origin(BodyPart::kLeftKnee) - origin(BodyPart::kRightKnee);
  left = (left - left.dot(up) * up).normalized();
  const Eigen::Vector3d mid = 0.5 * (origin(BodyPart::kLeftKnee) + origin(BodyPart::kRightKnee));
  for (int m = 0; m < n; ++m) {
    const std::string& name = track.marker_names[m];
    const double lateral = (track.MarkerAt(0, m) - mid).dot(left);
    if (name.size() != 4) continue;  // C7, T10, CLAV, STRN, RBAK are not paired
    if (name[0] == 'L') {
      EXPECT_GT(lateral, 0.01) << name;
    } else if (name[0] == 'R') {
      EXPECT_LT(lateral, -0.01) << name;
    }
  }

  // Asymmetric: upper-arm, thigh and shank markers sit at different heights
  // on the two sides.
  const auto distance = [&](const std::string& a, const std::string& b) {
    return (track.MarkerAt(0, MarkerIndex(performer, a)) -
            track.MarkerAt(0, MarkerIndex(performer, b)))
        .norm();
  };
  EXPECT_GT(std::abs(distance("LUPA", "LELB") - distance("RUPA", "RELB")), 0.02);
  EXPECT_GT(std::abs(distance("LTHI", "LKNE") - distance("RTHI", "RKNE")), 0.02);
  EXPECT_GT(std::abs(distance("LTIB", "LANK") - distance("RTIB", "RANK")), 0.02);

  // Markers ride on the segment of their body part.
  const auto segment_of = [&](const std::string& name) {
    return performer.markers[MarkerIndex(performer, name)].segment;
  };
  EXPECT_EQ(segment_of("LELB"),
            performer.skeleton.segment(map.Segment(BodyPart::kLeftElbow)).parent);
  EXPECT_EQ(segment_of("RWRA"), map.Segment(BodyPart::kRightElbow));
  EXPECT_EQ(segment_of("LFIN"), map.Segment(BodyPart::kLeftWrist));
  EXPECT_EQ(segment_of("RKNE"),
            performer.skeleton.segment(map.Segment(BodyPart::kRightKnee)).parent);
  EXPECT_EQ(segment_of("LANK"), map.Segment(BodyPart::kLeftKnee));
  EXPECT_EQ(segment_of("LHEE"),
            performer.skeleton.segment(map.Segment(BodyPart::kLeftFoot)).parent);
  EXPECT_EQ(segment_of("LFHD"), map.Segment(BodyPart::kHead));
  EXPECT_EQ(segment_of("LASI"), map.Segment(BodyPart::kPelvis));

  // Head markers are the highest, toe and heel markers the lowest.
  const auto height = [&](const std::string& name) {
    return track.MarkerAt(0, MarkerIndex(performer, name)).dot(up);
  };
  EXPECT_GT(height("LFHD"), height("C7"));
  EXPECT_GT(height("C7"), height("LASI"));
  EXPECT_GT(height("LASI"), height("LKNE"));
  EXPECT_GT(height("LKNE"), height("LANK"));
  EXPECT_GT(height("RANK"), height("RHEE"));
  EXPECT_GT(height("RTIB"), height("RTOE"));
}

TEST(DefaultSkeletonTest, IsACmuBvhHumanoidOfTheGivenHeightOnTheFloor) {
  for (double height_m : {1.5, 1.75, 2.0}) {
    SCOPED_TRACE(height_m);
    const Skeleton skeleton = MakeDefaultSkeleton(height_m);
    const std::optional<BodyPartMap> map = DetectBodyPartMap(skeleton);
    ASSERT_TRUE(map.has_value());
    EXPECT_EQ(map->convention, SkeletonConvention::kCmuBvh);
    for (int part = 0; part < kNumBodyParts; ++part) {
      EXPECT_TRUE(map->segment[part].valid()) << BodyPartName(static_cast<BodyPart>(part));
    }
    const Motion base(skeleton, 1, 100.0);
    const auto world = ComputeWorldFromSegment(base, FrameIndex(0));
    double lowest = std::numeric_limits<double>::infinity();
    double highest = -lowest;
    for (const auto& w : world) {
      lowest = std::min(lowest, w->translation_m().z());
      highest = std::max(highest, w->translation_m().z());
    }
    EXPECT_NEAR(highest, height_m, 0.02 * height_m);
    EXPECT_NEAR(JointAt(base, 0, "Head_end").z(), height_m, 0.02 * height_m);
    EXPECT_GE(lowest, 0.0);
    EXPECT_LT(lowest, 0.03);
    // Facing +X with left = +Y; arms hanging at the sides.
    EXPECT_GT(JointAt(base, 0, "LeftToe").x(), JointAt(base, 0, "LeftAnkle").x() + 0.05);
    EXPECT_GT(JointAt(base, 0, "LeftHip").y(), 0.0);
    EXPECT_LT(JointAt(base, 0, "RightShoulder").y(), 0.0);
    EXPECT_LT(JointAt(base, 0, "LeftWrist").z(), JointAt(base, 0, "LeftElbow").z() - 0.1);
    EXPECT_LT(JointAt(base, 0, "LeftElbow").z(), JointAt(base, 0, "LeftShoulder").z() - 0.1);
    EXPECT_NEAR(JointAt(base, 0, "LeftAnkle").z(), JointAt(base, 0, "RightAnkle").z(), 1e-12);
    // Proportions: the legs are about half the height, the arms a third.
    const double leg_m = JointAt(base, 0, "LeftHip").z() - JointAt(base, 0, "LeftAnkle").z();
    EXPECT_NEAR(leg_m / height_m, 0.49, 0.03);
    EXPECT_NEAR(
        (JointAt(base, 0, "LeftWrist") - JointAt(base, 0, "LeftShoulder")).norm() / height_m, 0.33,
        0.03);
    EXPECT_EQ(skeleton.bone_axis(), Axis::kZ);
    EXPECT_LT(skeleton.segment(*skeleton.Find("LeftKnee")).bone_length_m, -0.2 * height_m);
  }
}

TEST(PerformerTest, DressesTheDefaultSkeleton) {
  for (double height_m : {1.5, 1.75, 2.1}) {
    SCOPED_TRACE(height_m);
    const Result<Performer> performer = MakePerformer(MakeDefaultSkeleton(height_m), Axis::kZ);
    ASSERT_TRUE(performer.ok()) << performer.status();
    ExpectWellDressed(*performer, Axis::kZ);
  }
}

TEST(PerformerTest, DressesACmuBvhSkeleton) {
  MOCAP_SHARED_DATA_OR_SKIP(bvh, "cmu_bvh/131_01.bvh");
  const Result<LoadedMotion> loaded = ReadMotionFile(bvh);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Result<Performer> performer =
      MakePerformer(loaded->motion.skeleton(), loaded->motion.up_axis());
  ASSERT_TRUE(performer.ok()) << performer.status();
  ExpectWellDressed(*performer, loaded->motion.up_axis());
}

TEST(PerformerTest, DressesACmuAsfSkeletonInItsTPose) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  const Result<LoadedMotion> loaded = ReadAsf(asf);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Result<Performer> performer =
      MakePerformer(loaded->motion.skeleton(), loaded->motion.up_axis());
  ASSERT_TRUE(performer.ok()) << performer.status();
  ExpectWellDressed(*performer, loaded->motion.up_axis());
}

TEST(PerformerTest, GirthScaleWidensTheBodyAndItsMarkers) {
  const Skeleton skeleton = MakeDefaultSkeleton();
  MarkerSetOptions slim, broad;
  slim.girth_scale = 0.8;
  broad.girth_scale = 1.3;
  broad.marker_diameter_m = 0.019;
  const Result<Performer> a = MakePerformer(skeleton, Axis::kZ, slim);
  const Result<Performer> b = MakePerformer(skeleton, Axis::kZ, broad);
  ASSERT_TRUE(a.ok() && b.ok());
  ExpectWellDressed(*b, Axis::kZ);
  for (std::size_t c = 0; c < a->capsules.size(); ++c) {
    EXPECT_NEAR(b->capsules[c].radius_m / a->capsules[c].radius_m, 1.3 / 0.8, 1e-9);
  }
  const int thi = MarkerIndex(*a, "LTHI");
  EXPECT_GT(b->markers[thi].offset_in_segment_m.y(),
            a->markers[thi].offset_in_segment_m.y() + 0.01);
  EXPECT_EQ(b->markers[thi].diameter_m, 0.019);
}

TEST(PerformerTest, RejectsUnknownSkeletonsAndBadOptions) {
  Skeleton unknown;
  Segment root;
  root.name = "pelvis_bone";
  ASSERT_TRUE(unknown.AddSegment(root).ok());
  const Result<Performer> performer = MakePerformer(unknown, Axis::kZ);
  ASSERT_FALSE(performer.ok());
  EXPECT_THAT(performer.status().message(), HasSubstr("not recognised"));

  MarkerSetOptions options;
  options.marker_diameter_m = 0.0;
  EXPECT_THAT(MakePerformer(MakeDefaultSkeleton(), Axis::kZ, options).status().message(),
              HasSubstr("marker_diameter_m"));
  options = {};
  options.girth_scale = -1.0;
  EXPECT_THAT(MakePerformer(MakeDefaultSkeleton(), Axis::kZ, options).status().message(),
              HasSubstr("girth_scale"));
  // Lying along the wrong up axis.
  EXPECT_FALSE(MakePerformer(MakeDefaultSkeleton(), Axis::kY).ok());
}

class PerformerTrackTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    RoutineOptions options;
    options.blocks = {{Exercise::kArmCircle, 2}, {Exercise::kSquat, 1}, {Exercise::kTrunkTwist, 1}};
    options.frame_rate_hz = 60.0;
    options.rest_s = 0.2;
    routine_ = new Routine(std::move(MakeCalisthenicsRoutine(options)).value());
    performer_ = new Performer(MakePerformer(routine_->motion.skeleton(), Axis::kZ).value());
  }
  static void TearDownTestSuite() {
    delete routine_;
    delete performer_;
  }
  static Routine* routine_;
  static Performer* performer_;
};
Routine* PerformerTrackTest::routine_ = nullptr;
Performer* PerformerTrackTest::performer_ = nullptr;

TEST_F(PerformerTrackTest, MarkersMoveRigidlyWithTheirSegments) {
  const Result<SceneTrack> track =
      MakePerformerTrack(*performer_, routine_->motion, RigidTransform::Identity());
  ASSERT_TRUE(track.ok()) << track.status();
  EXPECT_EQ(track->kind, "performer");
  EXPECT_EQ(track->num_samples, routine_->motion.num_frames());
  EXPECT_EQ(track->sample_rate_hz, 60.0);
  EXPECT_EQ(track->num_markers(), 39);
  EXPECT_EQ(track->num_capsules, static_cast<int>(performer_->capsules.size()));
  EXPECT_EQ(track->marker_diameter_m[0], 0.014);

  const auto range = [&](const std::string& a, const std::string& b) {
    const int ia = MarkerIndex(*performer_, a), ib = MarkerIndex(*performer_, b);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int s = 0; s < track->num_samples; ++s) {
      const double d = (track->MarkerAt(s, ia) - track->MarkerAt(s, ib)).norm();
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    return hi - lo;
  };
  EXPECT_LT(range("LWRA", "LWRB"), 1e-9);  // both on the forearm
  EXPECT_LT(range("LWRA", "LFRM"), 1e-9);
  EXPECT_LT(range("RKNE", "RTHI"), 1e-9);  // thigh
  EXPECT_LT(range("LASI", "RPSI"), 1e-9);  // pelvis
  EXPECT_GT(range("LSHO", "LELB"), 0.05);  // across the shoulder
  EXPECT_GT(range("LTHI", "LTIB"), 0.05);  // across the knee

  // The routine starts in the base pose.
  const SceneTrack base = BaseTrack(*performer_);
  for (int m = 0; m < base.num_markers(); ++m) {
    EXPECT_LT((track->MarkerAt(0, m) - base.MarkerAt(0, m)).norm(), 1e-9);
  }
}

TEST_F(PerformerTrackTest, AppliesWorldFromMotion) {
  const Result<SceneTrack> plain =
      MakePerformerTrack(*performer_, routine_->motion, RigidTransform::Identity());
  const RigidTransform world_from_motion(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, -0.3, 1.0).normalized())),
      Eigen::Vector3d(1.5, -2.0, 0.25));
  const Result<SceneTrack> moved =
      MakePerformerTrack(*performer_, routine_->motion, world_from_motion);
  ASSERT_TRUE(plain.ok() && moved.ok());
  ASSERT_EQ(plain->marker_in_world_m.size(), moved->marker_in_world_m.size());
  for (std::size_t i = 0; i < plain->marker_in_world_m.size(); i += 7) {
    EXPECT_LT(
        (world_from_motion * plain->marker_in_world_m[i] - moved->marker_in_world_m[i]).norm(),
        1e-9);
  }
  for (std::size_t i = 0; i < plain->capsules.size(); i += 5) {
    EXPECT_LT(
        (world_from_motion * plain->capsules[i].b_in_world_m - moved->capsules[i].b_in_world_m)
            .norm(),
        1e-9);
    EXPECT_EQ(plain->capsules[i].radius_m, moved->capsules[i].radius_m);
  }
}

TEST_F(PerformerTrackTest, MissingSegmentsGiveNaNMarkers) {
  Motion motion(performer_->skeleton, 3, 100.0);
  const SegmentIndex elbow = *motion.skeleton().Find("LeftElbow");
  motion.set_present(FrameIndex(1), elbow, false);
  const Result<SceneTrack> track =
      MakePerformerTrack(*performer_, motion, RigidTransform::Identity());
  ASSERT_TRUE(track.ok()) << track.status();
  const int wra = MarkerIndex(*performer_, "LWRA"), fin = MarkerIndex(*performer_, "LFIN");
  const int elb = MarkerIndex(*performer_, "LELB");
  EXPECT_TRUE(track->MarkerAt(1, wra).array().isNaN().all());
  EXPECT_TRUE(track->MarkerAt(1, fin).array().isNaN().all());  // on a child of the elbow
  EXPECT_TRUE(track->MarkerAt(1, elb).allFinite());
  EXPECT_TRUE(track->MarkerAt(0, wra).allFinite());
  EXPECT_TRUE(track->MarkerAt(2, wra).allFinite());
}

TEST_F(PerformerTrackTest, RejectsAMotionOfAnotherSkeleton) {
  Skeleton renamed = performer_->skeleton;
  renamed.mutable_segment(SegmentIndex(3)).name = "Elsewhere";
  Result<SceneTrack> track =
      MakePerformerTrack(*performer_, Motion(renamed, 2, 100.0), RigidTransform::Identity());
  ASSERT_FALSE(track.ok());
  EXPECT_THAT(track.status().message(), HasSubstr("Elsewhere"));

  Skeleton longer = performer_->skeleton;
  Segment extra;
  extra.name = "Tail";
  extra.parent = SegmentIndex(0);
  ASSERT_TRUE(longer.AddSegment(extra).ok());
  EXPECT_FALSE(
      MakePerformerTrack(*performer_, Motion(longer, 2, 100.0), RigidTransform::Identity()).ok());

  EXPECT_FALSE(MakePerformerTrack(*performer_, Motion(performer_->skeleton, 0, 100.0),
                                  RigidTransform::Identity())
                   .ok());
}

TEST(CentreMotionInVolumeTest, StandsACmuBvhTakeUprightAtTheOrigin) {
  MOCAP_SHARED_DATA_OR_SKIP(bvh, "cmu_bvh/131_01.bvh");
  const Result<LoadedMotion> loaded = ReadMotionFile(bvh);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Motion& motion = loaded->motion;
  ASSERT_EQ(motion.up_axis(), Axis::kY);
  const RigidTransform world_from_motion = CentreMotionInVolume(motion);
  EXPECT_LT(
      (world_from_motion.rotation() * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(),
      1e-12);
  EXPECT_NEAR(world_from_motion.rotation_matrix().determinant(), 1.0, 1e-12);

  Eigen::Vector3d root_sum = Eigen::Vector3d::Zero();
  for (int f = 0; f < motion.num_frames(); ++f) {
    const Eigen::Vector3d hips_in_file = JointAt(motion, f, "Hips");
    const Eigen::Vector3d hips = world_from_motion * hips_in_file;
    const Eigen::Vector3d head = world_from_motion * JointAt(motion, f, "Head");
    root_sum += hips;
    EXPECT_NEAR(hips.z(), hips_in_file.y(), 1e-9);  // heights kept
    EXPECT_GT(head.z(), hips.z() + 0.2) << "frame " << f;
  }
  const Eigen::Vector3d root_mean = root_sum / motion.num_frames();
  EXPECT_NEAR(root_mean.x(), 0.0, 1e-9);
  EXPECT_NEAR(root_mean.y(), 0.0, 1e-9);
  EXPECT_GT(root_mean.z(), 0.5);

  // And the whole performer follows it into a valid scene.
  const Result<Performer> performer = MakePerformer(motion.skeleton(), motion.up_axis());
  ASSERT_TRUE(performer.ok()) << performer.status();
  const Result<SceneTrack> track = MakePerformerTrack(*performer, motion, world_from_motion);
  ASSERT_TRUE(track.ok()) << track.status();
  const int lfhd = MarkerIndex(*performer, "LFHD"), ltoe = MarkerIndex(*performer, "LTOE");
  EXPECT_GT(track->MarkerAt(0, lfhd).z(), track->MarkerAt(0, ltoe).z() + 1.0);
}

TEST(CentreMotionInVolumeTest, TurnsEachUpAxisToZRightHanded) {
  for (Axis up : {Axis::kX, Axis::kY, Axis::kZ}) {
    Motion motion(MakeDefaultSkeleton(), 2, 100.0);
    motion.set_up_axis(up);
    const Eigen::Vector3d up_in_file = Eigen::Vector3d::Unit(static_cast<int>(up));
    // Root at 1 m "up" and off to the side in the file's frame.
    const Eigen::Vector3d side = Eigen::Vector3d::Unit((static_cast<int>(up) + 1) % 3);
    for (int f = 0; f < 2; ++f) {
      motion.set_parent_from_segment(
          FrameIndex(f), SegmentIndex(0),
          RigidTransform::FromTranslation(up_in_file + (2.0 + f) * side));
    }
    const RigidTransform world_from_motion = CentreMotionInVolume(motion);
    EXPECT_LT((world_from_motion.rotation() * up_in_file - Eigen::Vector3d::UnitZ()).norm(), 1e-12)
        << AxisName(up);
    const Eigen::Vector3d mean = 0.5 * (world_from_motion * JointAt(motion, 0, "Hips") +
                                        world_from_motion * JointAt(motion, 1, "Hips"));
    EXPECT_LT(mean.head<2>().norm(), 1e-12);
    EXPECT_NEAR(mean.z(), 1.0, 1e-12);
  }
}

}  // namespace
}  // namespace mocap::simulators
