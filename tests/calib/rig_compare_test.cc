#include "mocap/calib/rig_compare.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

namespace mocap::calib {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = std::numbers::pi / 180.0;

RigCamera Camera(const std::string& id, const Eigen::Vector3d& centre_m, double yaw_deg) {
  const RigidTransform world_from_cam(
      Eigen::Quaterniond(Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitZ())), centre_m);
  return {CameraId(id), CameraModel(), world_from_cam.Inverse()};
}

Rig Reference() {
  Rig rig;
  rig.cameras = {Camera("a", {4, 0, 2.5}, 0), Camera("b", {0, 4, 2.5}, 90),
                 Camera("c", {-4, 0, 2.8}, 180), Camera("d", {0, -4, 2.2}, 270)};
  return rig;
}

// The reference seen in another world frame: x_rig = scale * R x_ref + t,
// camera `moved` 10 mm further along x and turned 0.5 degrees more.
Rig InOtherFrame(const Rig& reference, double scale, int moved) {
  const Eigen::Quaterniond r(Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Vector3d t(0.5, -1.0, 2.0);
  Rig rig = reference;
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    const RigidTransform& cam_from_ref = reference.cameras[i].cam_from_world;
    Eigen::Vector3d centre = cam_from_ref.Inverse().translation_m();
    Eigen::Quaterniond cam_from_ref_rotation = cam_from_ref.rotation();
    if (static_cast<int>(i) == moved) {
      centre.x() += 0.010;
      cam_from_ref_rotation =
          Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * kDeg, Eigen::Vector3d::UnitY())) *
          cam_from_ref_rotation;
    }
    const Eigen::Quaterniond cam_from_rig = cam_from_ref_rotation * r.conjugate();
    const Eigen::Vector3d centre_rig = scale * (r * centre) + t;
    rig.cameras[i].cam_from_world = RigidTransform(cam_from_rig, -(cam_from_rig * centre_rig));
  }
  return rig;
}

TEST(RigCompareTest, RigidAlignmentLeavesOnlyTheMovedCamerasDifference) {
  const Rig reference = Reference();
  const auto same =
      CompareRigs(InOtherFrame(reference, 1.0, -1), reference, RigAlignment::kRigid, "ref.yaml");
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_LT(same->worst_centre_error_mm, 1e-6);
  EXPECT_LT(same->worst_angle_error_deg, 1e-5);
  EXPECT_NEAR(same->reference_from_rig.scale, 1.0, 1e-12);

  const auto moved =
      CompareRigs(InOtherFrame(reference, 1.0, 2), reference, RigAlignment::kRigid, "ref.yaml");
  ASSERT_TRUE(moved.ok()) << moved.status();
  ASSERT_EQ(moved->cameras.size(), 4u);
  EXPECT_EQ(moved->cameras[2].id.str(), "c");
  // The least-squares alignment spreads the 10 mm over the cameras; the
  // moved one keeps most of it.
  EXPECT_GT(moved->cameras[2].centre_error_mm, 5.0);
  EXPECT_LT(moved->cameras[2].centre_error_mm, 10.0);
  EXPECT_EQ(moved->worst_centre_error_mm, moved->cameras[2].centre_error_mm);
  EXPECT_NEAR(moved->cameras[2].angle_error_deg, 0.5, 0.05);
  EXPECT_EQ(moved->worst_angle_error_deg, moved->cameras[2].angle_error_deg);
}

TEST(RigCompareTest, SimilarityAlignmentFindsTheScaleAndNoneComparesAsGiven) {
  const Rig reference = Reference();
  const Rig scaled = InOtherFrame(reference, 2.0, -1);
  const auto similar = CompareRigs(scaled, reference, RigAlignment::kSimilarity, "ref.yaml");
  ASSERT_TRUE(similar.ok()) << similar.status();
  EXPECT_NEAR(similar->reference_from_rig.scale, 0.5, 1e-9);
  EXPECT_LT(similar->worst_centre_error_mm, 1e-6);
  const auto rigid = CompareRigs(scaled, reference, RigAlignment::kRigid, "ref.yaml");
  ASSERT_TRUE(rigid.ok());
  EXPECT_GT(rigid->worst_centre_error_mm, 1000.0);  // a rigid fit cannot undo the scale
  const auto none = CompareRigs(reference, reference, RigAlignment::kNone, "ref.yaml");
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->worst_centre_error_mm, 0.0);
  EXPECT_GT(CompareRigs(InOtherFrame(reference, 1.0, -1), reference, RigAlignment::kNone, "r")
                ->worst_centre_error_mm,
            100.0);
}

TEST(RigCompareTest, MissingCameraOrTooFewCamerasAreErrors) {
  const Rig reference = Reference();
  Rig other = reference;
  other.cameras.push_back(Camera("e", {1, 1, 1}, 0));
  const auto missing = CompareRigs(other, reference, RigAlignment::kRigid, "ref.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
  EXPECT_EQ(missing.status().message(), "camera e is not in ref.yaml");
  Rig two = reference;
  two.cameras.resize(2);
  const auto few = CompareRigs(two, reference, RigAlignment::kRigid, "ref.yaml");
  ASSERT_FALSE(few.ok());
  EXPECT_THAT(few.status().message(), HasSubstr("cannot align"));
  EXPECT_TRUE(CompareRigs(two, reference, RigAlignment::kNone, "ref.yaml").ok());
}

TEST(RigCompareTest, TextAndJsonReportEveryCameraAndTheWorst) {
  const Rig reference = Reference();
  const auto similar = CompareRigs(InOtherFrame(reference, 2.0, 1), reference,
                                   RigAlignment::kSimilarity, "ref.yaml");
  ASSERT_TRUE(similar.ok());
  const std::string text = RigComparisonText(*similar);
  EXPECT_THAT(text, ::testing::StartsWith("camera              centre mm    angle deg\n"
                                          "a                "));
  EXPECT_THAT(text, HasSubstr("\nd                "));
  EXPECT_THAT(text, HasSubstr("(alignment: similarity, scale 0.50"));
  const auto rigid = CompareRigs(reference, reference, RigAlignment::kRigid, "ref.yaml");
  EXPECT_THAT(RigComparisonText(*rigid),
              HasSubstr("worst: 0.0000 mm, 0.00000 deg (alignment: rigid)\n"));

  const nlohmann::json json = RigComparisonJson(*similar);
  EXPECT_EQ(json["alignment"], "similarity");
  EXPECT_NEAR(json["scale"].get<double>(), 0.5, 1e-3);
  ASSERT_EQ(json["cameras"].size(), 4u);
  EXPECT_EQ(json["cameras"][1]["id"], "b");
  EXPECT_EQ(json["cameras"][1]["centre_error_mm"].get<double>(),
            similar->cameras[1].centre_error_mm);
  EXPECT_EQ(json["worst_angle_error_deg"].get<double>(), similar->worst_angle_error_deg);
}

TEST(RigCompareTest, AlignmentNamesRoundTrip) {
  for (RigAlignment a : {RigAlignment::kNone, RigAlignment::kRigid, RigAlignment::kSimilarity}) {
    EXPECT_EQ(ParseRigAlignment(RigAlignmentName(a)), a);
  }
  EXPECT_FALSE(ParseRigAlignment("affine").has_value());
}

}  // namespace
}  // namespace mocap::calib
