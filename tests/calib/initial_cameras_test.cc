// InitialCameras: the cameras a rig calibration starts from.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "mocap/calib/rig_calibration.h"

namespace mocap::calib {
namespace {

RigCamera Model(const std::string& id, double fx_px) {
  RigCamera camera;
  camera.id = CameraId(id);
  camera.model = CameraModel(640, 480, {fx_px, fx_px, 319.5, 239.5}, {});
  camera.cam_from_world = RigidTransform(Eigen::Quaterniond::Identity(), {1.0, 2.0, 3.0});
  return camera;
}

TEST(InitialCamerasTest, EveryCameraOfTheModelsWithoutIds) {
  Rig models;
  models.cameras = {Model("a", 500.0), Model("b", 600.0)};
  bool shared = true;
  const auto cameras = InitialCameras(models, {}, "rig.yaml", &shared);
  ASSERT_TRUE(cameras.ok()) << cameras.status();
  ASSERT_EQ(cameras->size(), 2u);
  EXPECT_EQ((*cameras)[1].id.str(), "b");
  EXPECT_EQ((*cameras)[1].model.intrinsics().fx_px, 600.0);
  EXPECT_FALSE(shared);
  // Poses are not used.
  for (const RigCamera& camera : *cameras) {
    EXPECT_EQ(camera.cam_from_world.translation_m(), Eigen::Vector3d::Zero());
  }
}

TEST(InitialCamerasTest, EachIdGetsItsOwnModelInTheIdsOrder) {
  Rig models;
  models.cameras = {Model("a", 500.0), Model("b", 600.0), Model("c", 700.0)};
  const std::vector<CameraId> ids = {CameraId("c"), CameraId("a")};
  bool shared = true;
  const auto cameras = InitialCameras(models, ids, "rig.yaml", &shared);
  ASSERT_TRUE(cameras.ok()) << cameras.status();
  ASSERT_EQ(cameras->size(), 2u);
  EXPECT_EQ((*cameras)[0].id.str(), "c");
  EXPECT_EQ((*cameras)[0].model.intrinsics().fx_px, 700.0);
  EXPECT_EQ((*cameras)[1].model.intrinsics().fx_px, 500.0);
  EXPECT_FALSE(shared);
}

TEST(InitialCamerasTest, OneUnnamedModelServesEveryCamera) {
  Rig models;
  models.cameras = {Model("camera", 550.0)};
  const std::vector<CameraId> ids = {CameraId("sim-0"), CameraId("sim-1"), CameraId("sim-2")};
  bool shared = false;
  const auto cameras = InitialCameras(models, ids, "intrinsics.yaml", &shared);
  ASSERT_TRUE(cameras.ok()) << cameras.status();
  ASSERT_EQ(cameras->size(), 3u);
  EXPECT_TRUE(shared);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    EXPECT_EQ((*cameras)[i].id, ids[i]);
    EXPECT_EQ((*cameras)[i].model.intrinsics().fx_px, 550.0);
    EXPECT_EQ((*cameras)[i].cam_from_world.translation_m(), Eigen::Vector3d::Zero());
  }
  // A single model named like the first id is that camera's only.
  const std::vector<CameraId> named = {CameraId("camera"), CameraId("other")};
  const auto missing = InitialCameras(models, named, "intrinsics.yaml", &shared);
  ASSERT_FALSE(missing.ok());
  EXPECT_FALSE(shared);
}

TEST(InitialCamerasTest, ACameraWithoutAModelIsAnErrorNamingItAndTheFile) {
  Rig models;
  models.cameras = {Model("a", 500.0), Model("b", 600.0)};
  const std::vector<CameraId> ids = {CameraId("a"), CameraId("z")};
  bool shared = false;
  const auto cameras = InitialCameras(models, ids, "take/rig.yaml", &shared);
  ASSERT_FALSE(cameras.ok());
  EXPECT_EQ(cameras.status().code(), ErrorCode::kNotFound);
  EXPECT_EQ(cameras.status().message(), "camera z of the take has no intrinsics in take/rig.yaml");
}

}  // namespace
}  // namespace mocap::calib
