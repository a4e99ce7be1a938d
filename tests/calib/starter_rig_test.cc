// The uncalibrated starter rig `mocap cameras rig` writes.
#include "mocap/calib/starter_rig.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mocap::calib {
namespace {

TEST(StarterRigTest, FocalLengthFromTheFieldOfViewAndCentredPrincipalPoint) {
  const Rig rig = MakeStarterRig(
      {{CameraId("ps3eye:path:usb-1-3"), 640, 480}, {CameraId("v4l2:serial:A1"), 1280, 720}}, 90.0,
      "mocap cameras rig");
  ASSERT_EQ(rig.cameras.size(), 2u);
  EXPECT_EQ(rig.cameras[0].id, CameraId("ps3eye:path:usb-1-3"));
  EXPECT_EQ(rig.cameras[1].id, CameraId("v4l2:serial:A1"));
  // 90 deg across: the focal length is half the width.
  const PinholeIntrinsics& eye = rig.cameras[0].model.intrinsics();
  EXPECT_NEAR(eye.fx_px, 320.0, 1e-9);
  EXPECT_NEAR(eye.fy_px, 320.0, 1e-9);
  EXPECT_EQ(eye.cx_px, 320.0);
  EXPECT_EQ(eye.cy_px, 240.0);
  EXPECT_EQ(rig.cameras[1].model.width_px(), 1280);
  EXPECT_EQ(rig.cameras[1].model.height_px(), 720);
  EXPECT_NEAR(rig.cameras[1].model.intrinsics().fx_px, 640.0, 1e-9);
  EXPECT_EQ(rig.provenance.at("source"), "mocap cameras rig");
  EXPECT_EQ(rig.provenance.at("calibrated"),
            "no: poses unknown, intrinsics from a 90 deg field of view");
}

TEST(StarterRigTest, NarrowerLensLongerFocalLength) {
  const Rig rig = MakeStarterRig({{CameraId("c"), 640, 480}}, 56.0, "test");
  EXPECT_NEAR(rig.cameras[0].model.intrinsics().fx_px, 320.0 / std::tan(28.0 * M_PI / 180.0), 1e-9);
  EXPECT_EQ(rig.provenance.at("calibrated"),
            "no: poses unknown, intrinsics from a 56 deg field of view");
}

}  // namespace
}  // namespace mocap::calib
