// Cameras by id: the driver a rig id names, or the reason there is none.
#include "mocap/capture/camera_factory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mocap::capture {
namespace {

using ::testing::HasSubstr;

TEST(CameraFactoryTest, OpenCameraSaysWhyACameraCannotBeDriven) {
  DiscoveryResult connected;
  connected.cameras.push_back({"v4l2:serial:A1", "v4l2", "/dev/video4", "IR cam", "usb-1-2", "A1"});
  connected.cameras.push_back(
      {"ps3eye:path:usb-1-3", "ps3eye", "001:007", "PS3 Eye", "usb-1-3", ""});

  auto not_an_id = OpenCamera(CameraId("sim-0"), 0, {}, connected);
  EXPECT_THAT(not_an_id.status().message(), HasSubstr("is not a camera id"));
  CameraOpenOptions ps3eye_only;
  ps3eye_only.kind = CameraKind::kPs3Eye;
  auto wrong_kind = OpenCamera(CameraId("v4l2:serial:A1"), 0, ps3eye_only, connected);
  EXPECT_THAT(wrong_kind.status().message(), HasSubstr("is a v4l2 camera, but --source ps3eye"));
  auto absent = OpenCamera(CameraId("v4l2:serial:B2"), 0, {}, connected);
  EXPECT_EQ(absent.status().code(), ErrorCode::kNotFound);
  EXPECT_THAT(absent.status().message(), HasSubstr("not connected"));

  auto v4l2 = OpenCamera(CameraId("v4l2:serial:A1"), 0, {}, connected);
  ASSERT_TRUE(v4l2.ok()) << v4l2.status();
  EXPECT_EQ((*v4l2)->kind(), "v4l2");
  EXPECT_EQ((*v4l2)->device(), "/dev/video4");
  EXPECT_EQ((*v4l2)->state(), SourceState::kClosed);
  auto ps3eye = OpenCamera(CameraId("ps3eye:path:usb-1-3"), 1, {}, connected);
  ASSERT_TRUE(ps3eye.ok()) << ps3eye.status();
  EXPECT_EQ((*ps3eye)->kind(), "ps3eye");
  EXPECT_EQ((*ps3eye)->device(), "001:007");

  auto unavailable = MakeUnavailableCamera(CameraId("v4l2:serial:B2"), absent.status());
  EXPECT_EQ(unavailable->id(), CameraId("v4l2:serial:B2"));
  EXPECT_THAT(unavailable->Open().message(), HasSubstr("not connected"));
  EXPECT_TRUE(unavailable->warnings().empty());
}

TEST(CameraFactoryTest, OpenCamerasKeepsTheOrderAndStandsInForTheMissing) {
  DiscoveryResult connected;
  connected.cameras.push_back({"v4l2:serial:A1", "v4l2", "/dev/video4", "IR cam", "usb-1-2", "A1"});
  connected.cameras.push_back(
      {"ps3eye:path:usb-1-3", "ps3eye", "001:007", "PS3 Eye", "usb-1-3", ""});
  const std::vector<CameraId> ids = {CameraId("ps3eye:path:usb-1-3"), CameraId("v4l2:serial:B2"),
                                     CameraId("v4l2:serial:A1")};
  const auto cameras = OpenCameras(ids, {}, connected);
  ASSERT_EQ(cameras.size(), 3u);
  EXPECT_EQ(cameras[0]->kind(), "ps3eye");
  EXPECT_EQ(cameras[0]->id(), ids[0]);
  // Not connected: still there, in its place, failing at open with why.
  EXPECT_EQ(cameras[1]->id(), ids[1]);
  EXPECT_THAT(cameras[1]->Open().message(), HasSubstr("not connected"));
  EXPECT_EQ(cameras[2]->kind(), "v4l2");
  EXPECT_EQ(cameras[2]->device(), "/dev/video4");
  EXPECT_EQ(cameras[2]->state(), SourceState::kClosed);
}

}  // namespace
}  // namespace mocap::capture
