#include "mocap/simulators/virtual_rig.h"

#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mocap::simulators {
namespace {

std::vector<Eigen::Vector3d> VolumeCorners(const VirtualRigOptions& o) {
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i < 8; ++i) {
    corners.emplace_back((i & 1 ? 0.5 : -0.5) * o.volume_size_m.x(),
                         (i & 2 ? 0.5 : -0.5) * o.volume_size_m.y(),
                         (i & 4 ? 1.0 : 0.0) * o.volume_size_m.z());
  }
  return corners;
}

TEST(VirtualRigTest, EveryCameraSeesTheWholeVolume) {
  for (auto [w, h] : {std::pair{1280, 1024}, std::pair{640, 480}, std::pair{320, 240}}) {
    VirtualRigOptions options;
    options.width_px = w;
    options.height_px = h;
    options.distortion.k1 = -0.05;  // mild barrel, as IR lenses have
    auto rig = MakeVirtualRig(options);
    ASSERT_TRUE(rig.ok()) << rig.status();
    ASSERT_EQ(rig->cameras.size(), 6u);
    std::set<std::string> ids;
    for (const calib::RigCamera& c : rig->cameras) {
      ids.insert(c.id.str());
      for (const Eigen::Vector3d& corner : VolumeCorners(options)) {
        const auto pixel = c.model.Project(c.cam_from_world * corner);
        ASSERT_TRUE(pixel.has_value());
        EXPECT_TRUE(c.model.InImage(*pixel)) << c.id << " corner " << corner.transpose();
      }
      // The volume centre is near the image centre: the camera looks inward.
      const Eigen::Vector3d centre(0, 0, 1.25);
      const auto pixel = c.model.Project(c.cam_from_world * centre);
      ASSERT_TRUE(pixel.has_value());
      EXPECT_NEAR(pixel->x(), 0.5 * (w - 1), 1e-6);
      EXPECT_NEAR(pixel->y(), 0.5 * (h - 1), 1e-6);
      // Mounted above the volume, outside it.
      const Eigen::Vector3d position = c.cam_from_world.Inverse().translation_m();
      EXPECT_NEAR(position.z(), options.mount_height_m, 1e-12);
      EXPECT_GT(position.head<2>().norm(), 2.0 * std::sqrt(2.0));
      // Image y points down in the world: a point above the centre is higher
      // in the image (smaller y).
      const auto above = c.model.Project(c.cam_from_world * (centre + Eigen::Vector3d(0, 0, 0.5)));
      EXPECT_LT(above->y(), pixel->y());
    }
    EXPECT_EQ(ids.size(), 6u);
  }
}

TEST(VirtualRigTest, RoundTripsThroughTheRigFile) {
  auto rig = MakeVirtualRig();
  ASSERT_TRUE(rig.ok());
  auto text = calib::FormatRig(*rig);
  ASSERT_TRUE(text.ok());
  auto back = calib::ParseRig(*text, "sim.yaml");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->cameras.size(), rig->cameras.size());
  EXPECT_EQ(back->provenance.at("source"), "simulator (virtual rig)");
}

TEST(VirtualRigTest, RejectsImpossibleLayouts) {
  VirtualRigOptions inside;
  inside.circle_radius_m = 1.0;
  EXPECT_THAT(MakeVirtualRig(inside).status().message(), ::testing::HasSubstr("outside the volume"));
  VirtualRigOptions none;
  none.num_cameras = 0;
  EXPECT_EQ(MakeVirtualRig(none).status().code(), ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace mocap::simulators
