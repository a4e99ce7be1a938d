// How `mocap cameras` shows the attached cameras.
#include "mocap/capture/camera_list.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace mocap::capture {
namespace {

std::vector<DiscoveredCamera> Cameras() {
  return {{"v4l2:serial:A1", "v4l2", "/dev/video4", "IR cam", "usb-1-2", "A1"},
          {"ps3eye:path:usb-1-3", "ps3eye", "001:007", "PS3 Eye", "usb-1-3", ""},
          {"v4l2:path:usb-1-3", "v4l2", "/dev/video6", "USB Camera-B4.09.24.1", "usb-1-3", ""}};
}

TEST(CameraListTest, TableColumnsAreAsWideAsTheirWidestCell) {
  EXPECT_EQ(CameraTable(Cameras()),
            "id                   kind    device       name\n"
            "v4l2:serial:A1       v4l2    /dev/video4  IR cam\n"
            "ps3eye:path:usb-1-3  ps3eye  001:007      PS3 Eye\n"
            "v4l2:path:usb-1-3    v4l2    /dev/video6  USB Camera-B4.09.24.1\n");
  EXPECT_EQ(CameraTable({}), "no cameras found\n");
  // Headings set the least width.
  EXPECT_EQ(CameraTable({{"a", "b", "c", "d", "", ""}}),
            "id  kind  device  name\n"
            "a   b     c       d\n");
}

TEST(CameraListTest, JsonHasEveryField) {
  const nlohmann::json json = CameraListJson(Cameras());
  ASSERT_TRUE(json.is_array());
  ASSERT_EQ(json.size(), 3u);
  EXPECT_EQ(json[0], nlohmann::json({{"id", "v4l2:serial:A1"},
                                     {"kind", "v4l2"},
                                     {"device", "/dev/video4"},
                                     {"name", "IR cam"},
                                     {"bus_path", "usb-1-2"},
                                     {"serial", "A1"}}));
  EXPECT_EQ(json[1]["serial"], "");
  EXPECT_TRUE(CameraListJson({}).is_array());
  EXPECT_TRUE(CameraListJson({}).empty());
}

TEST(CameraListTest, AV4l2NodeOnAPs3EyesPortIsItsTwin) {
  const std::vector<DiscoveredCamera> cameras = Cameras();
  EXPECT_EQ(Ps3EyeOnSamePort(cameras, cameras[2]), "ps3eye:path:usb-1-3");
  EXPECT_EQ(Ps3EyeOnSamePort(cameras, cameras[0]), "");  // another port
  EXPECT_EQ(Ps3EyeOnSamePort(cameras, cameras[1]), "");  // the PS3 Eye itself
  DiscoveredCamera no_port = cameras[2];
  no_port.bus_path = "";
  EXPECT_EQ(Ps3EyeOnSamePort(cameras, no_port), "");
}

}  // namespace
}  // namespace mocap::capture
