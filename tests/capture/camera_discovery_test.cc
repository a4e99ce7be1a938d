// Camera discovery against a umockdev testbed: two UVC cameras on one hub
// (one with a serial), a metadata node, a PS3 Eye, and re-plugging.
#include "mocap/capture/camera_discovery.h"

#include <gtest/gtest.h>
#include <umockdev.h>

#include <algorithm>
#include <string>
#include <vector>

namespace mocap::capture {
namespace {

constexpr char kHub[] = "/devices/pci0000:00/0000:00:14.0/usb1/1-2";

// A testbed with the preload linked in: /sys and /dev are redirected to it.
class Testbed {
 public:
  Testbed() : testbed_(umockdev_testbed_new()) {}
  ~Testbed() { g_object_unref(testbed_); }
  Testbed(const Testbed&) = delete;
  Testbed& operator=(const Testbed&) = delete;

  void Add(const std::string& record) {
    GError* error = nullptr;
    const bool ok = umockdev_testbed_add_from_string(testbed_, record.c_str(), &error);
    ASSERT_TRUE(ok) << (error ? error->message : "umockdev error") << "\n" << record;
  }
  void Remove(const std::string& syspath) {
    umockdev_testbed_remove_device(testbed_, ("/sys" + syspath).c_str());
  }

  // A USB device at `port` under the hub ("1-2.3").
  void AddUsb(const std::string& port, const std::string& vendor, const std::string& product,
              int devnum, const std::string& serial, const std::string& product_name) {
    std::string record = "P: " + std::string(kHub) + "/" + port +
                         "\nE: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nA: idVendor=" + vendor +
                         "\nA: idProduct=" + product +
                         "\nA: busnum=1\nA: devnum=" + std::to_string(devnum) +
                         "\nA: product=" + product_name + "\n";
    if (!serial.empty()) record += "A: serial=" + serial + "\n";
    Add(record);
  }
  // A video4linux node videoN in interface 1.0 of the USB device at `port`.
  // umockdev keeps a removed device's /dev node (and refuses to create it
  // again), so a device re-added on its old node passes make_node = false.
  void AddVideo(const std::string& port, int n, int index, const std::string& name,
                bool make_node = true) {
    const std::string node = "video" + std::to_string(n);
    Add("P: " + std::string(kHub) + "/" + port + "/" + port + ":1.0/video4linux/" + node +
        (make_node ? "\nN: " + node : std::string()) +
        "\nE: SUBSYSTEM=video4linux\nE: DEVNAME=/dev/" + node +
        "\nE: MAJOR=81\nE: MINOR=" + std::to_string(n) + "\nA: dev=81:" + std::to_string(n) +
        "\nA: name=" + name + "\nA: index=" + std::to_string(index) + "\n");
  }
  static std::string VideoSyspath(const std::string& port, int n) {
    return std::string(kHub) + "/" + port + "/" + port + ":1.0/video4linux/video" +
           std::to_string(n);
  }

 private:
  UMockdevTestbed* testbed_;
};

// The rig of most tests: cam A (serial) at 1-2.1, cam B (no serial) at 1-2.3
// with a metadata node, a PS3 Eye at 1-2.4.
void AddRig(Testbed& bed) {
  bed.AddUsb("1-2.1", "046d", "0825", 5, "A1B2C3", "Webcam A");
  bed.AddVideo("1-2.1", 0, 0, "Webcam A");
  bed.AddUsb("1-2.3", "0c45", "6366", 6, "", "Webcam B");
  bed.AddVideo("1-2.3", 2, 0, "Webcam B");
  bed.AddVideo("1-2.3", 3, 1, "Webcam B");  // the metadata node
  bed.AddUsb("1-2.4", "1415", "2000", 7, "", "USB Camera-B4.09.24.1");
}

DiscoveryResult Discover() {
  auto result = DiscoverCameras();
  EXPECT_TRUE(result.ok()) << result.status();
  return result.ok() ? std::move(result).value() : DiscoveryResult{};
}

std::vector<std::string> Ids(const DiscoveryResult& result) {
  std::vector<std::string> ids;
  for (const auto& camera : result.cameras) ids.push_back(camera.id);
  return ids;
}

const DiscoveredCamera* Find(const DiscoveryResult& result, const std::string& id) {
  for (const auto& camera : result.cameras) {
    if (camera.id == id) return &camera;
  }
  return nullptr;
}

TEST(CameraDiscovery, FindsV4l2CamerasAndPs3EyeWithStableIds) {
  Testbed bed;
  AddRig(bed);
  const DiscoveryResult result = Discover();
  EXPECT_EQ(Ids(result), (std::vector<std::string>{"ps3eye:path:usb-1-2.4", "v4l2:path:usb-1-2.3",
                                                   "v4l2:serial:A1B2C3"}));
  EXPECT_TRUE(result.warnings.empty()) << ::testing::Message() << result.warnings.front();

  const DiscoveredCamera* a = Find(result, "v4l2:serial:A1B2C3");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->kind, "v4l2");
  EXPECT_EQ(a->device, "/dev/video0");
  EXPECT_EQ(a->name, "Webcam A");
  EXPECT_EQ(a->bus_path, "usb-1-2.1");
  EXPECT_EQ(a->serial, "A1B2C3");

  const DiscoveredCamera* b = Find(result, "v4l2:path:usb-1-2.3");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->device, "/dev/video2");  // not the metadata node video3
  EXPECT_EQ(b->serial, "");

  const DiscoveredCamera* eye = Find(result, "ps3eye:path:usb-1-2.4");
  ASSERT_NE(eye, nullptr);
  EXPECT_EQ(eye->kind, "ps3eye");
  EXPECT_EQ(eye->device, "001:007");
  EXPECT_EQ(eye->name, "USB Camera-B4.09.24.1");
  EXPECT_EQ(eye->bus_path, "usb-1-2.4");
}

TEST(CameraDiscovery, IdsAreTheSameOnEveryDiscovery) {
  Testbed bed;
  AddRig(bed);
  const auto first = Ids(Discover());
  const auto second = Ids(Discover());
  EXPECT_EQ(first.size(), 3u);
  EXPECT_EQ(first, second);
}

TEST(CameraDiscovery, ReplugKeepsTheIdEvenOnAnotherNode) {
  Testbed bed;
  AddRig(bed);
  const auto before = Ids(Discover());

  // Same port, same node.
  bed.Remove(Testbed::VideoSyspath("1-2.3", 2));
  EXPECT_EQ(Find(Discover(), "v4l2:path:usb-1-2.3"), nullptr);
  bed.AddVideo("1-2.3", 2, 0, "Webcam B", /*make_node=*/false);
  EXPECT_EQ(Ids(Discover()), before);

  // Both cameras come back on other nodes (the kernel gives the next free one).
  bed.Remove(Testbed::VideoSyspath("1-2.3", 2));
  bed.Remove(Testbed::VideoSyspath("1-2.1", 0));
  bed.AddVideo("1-2.3", 5, 0, "Webcam B");
  bed.AddVideo("1-2.1", 6, 0, "Webcam A");
  const DiscoveryResult after = Discover();
  EXPECT_EQ(Ids(after), before);
  const DiscoveredCamera* b = Find(after, "v4l2:path:usb-1-2.3");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->device, "/dev/video5");
  const DiscoveredCamera* a = Find(after, "v4l2:serial:A1B2C3");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->device, "/dev/video6");
}

TEST(CameraDiscovery, ASerialFollowsTheCameraToAnotherPort) {
  Testbed bed;
  AddRig(bed);
  bed.Remove(Testbed::VideoSyspath("1-2.1", 0));
  bed.Remove(std::string(kHub) + "/1-2.1");
  bed.AddUsb("1-2.2", "046d", "0825", 9, "A1B2C3", "Webcam A");
  bed.AddVideo("1-2.2", 1, 0, "Webcam A");
  const DiscoveryResult result = Discover();
  EXPECT_EQ(result.cameras.size(), 3u);
  const DiscoveredCamera* a = Find(result, "v4l2:serial:A1B2C3");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->bus_path, "usb-1-2.2");
  EXPECT_EQ(a->device, "/dev/video1");
}

TEST(CameraDiscovery, SharedSerialsFallBackToPortsWithAWarning) {
  Testbed bed;
  bed.AddUsb("1-2.1", "046d", "0825", 5, "0001", "Cheap cam");
  bed.AddVideo("1-2.1", 0, 0, "Cheap cam");
  bed.AddUsb("1-2.3", "046d", "0825", 6, "0001", "Cheap cam");
  bed.AddVideo("1-2.3", 2, 0, "Cheap cam");
  const DiscoveryResult result = Discover();
  EXPECT_EQ(Ids(result), (std::vector<std::string>{"v4l2:path:usb-1-2.1", "v4l2:path:usb-1-2.3"}));
  EXPECT_EQ(result.warnings.size(), 2u);
}

TEST(CameraDiscovery, NodeWithoutUsbParentIsIdentifiedByNodeWithAWarning) {
  Testbed bed;
  bed.Add(
      "P: /devices/platform/vivid.0/video4linux/video1\nN: video1\nE: SUBSYSTEM=video4linux\n"
      "E: DEVNAME=/dev/video1\nA: dev=81:1\nA: name=vivid\nA: index=0\n");
  const DiscoveryResult result = Discover();
  EXPECT_EQ(Ids(result), (std::vector<std::string>{"v4l2:dev:video1"}));
  ASSERT_EQ(result.warnings.size(), 1u);
  EXPECT_NE(result.warnings[0].find("may change"), std::string::npos) << result.warnings[0];
}

TEST(CameraDiscovery, UnreadableEntryIsSkippedWithAWarning) {
  Testbed bed;
  AddRig(bed);
  // No `name` attribute: the entry cannot be described, so it is not listed.
  bed.Add(
      "P: /devices/platform/broken.0/video4linux/video9\nE: SUBSYSTEM=video4linux\n"
      "A: dev=81:9\nA: index=0\n");
  const DiscoveryResult result = Discover();
  EXPECT_EQ(result.cameras.size(), 3u);
  ASSERT_EQ(result.warnings.size(), 1u);
  EXPECT_NE(result.warnings[0].find("video9"), std::string::npos) << result.warnings[0];
}

TEST(CameraDiscovery, EmptySystemHasNoCameras) {
  Testbed bed;
  const DiscoveryResult result = Discover();
  EXPECT_TRUE(result.cameras.empty());
  EXPECT_TRUE(result.warnings.empty());
}

TEST(CameraDiscovery, MissingSysfsRootIsAnError) {
  DiscoveryOptions options;
  options.sysfs_root = "/nonexistent/sys";
  const auto result = DiscoverCameras(options);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), ErrorCode::kNotFound);
}

}  // namespace
}  // namespace mocap::capture
