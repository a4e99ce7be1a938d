// Runs `mocap cameras list` as a user would, on a umockdev testbed: the
// binary runs with the umockdev preload, so its /sys and /dev are the testbed's.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <umockdev.h>

#include <nlohmann/json.hpp>
#include <string>

#include "mocap/testing/cli.h"

namespace {

using mocap::testing::CommandResult;
using ::testing::HasSubstr;

class CamerasCli : public ::testing::Test {
 protected:
  CamerasCli() : testbed_(umockdev_testbed_new()) {}
  ~CamerasCli() override { g_object_unref(testbed_); }

  void Add(const std::string& record) {
    GError* error = nullptr;
    ASSERT_TRUE(umockdev_testbed_add_from_string(testbed_, record.c_str(), &error))
        << (error ? error->message : "umockdev error");
  }

  void AddRig() {
    const std::string hub = "/devices/pci0000:00/0000:00:14.0/usb1/1-2";
    Add("P: " + hub +
        "/1-2.1\nE: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nA: idVendor=046d\n"
        "A: idProduct=0825\nA: busnum=1\nA: devnum=5\nA: serial=A1B2C3\n");
    Add("P: " + hub +
        "/1-2.1/1-2.1:1.0/video4linux/video0\nN: video0\n"
        "E: SUBSYSTEM=video4linux\nE: DEVNAME=/dev/video0\nA: dev=81:0\nA: name=Webcam A\n"
        "A: index=0\n");
    Add("P: " + hub +
        "/1-2.4\nE: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nA: idVendor=1415\n"
        "A: idProduct=2000\nA: busnum=1\nA: devnum=7\nA: product=USB Camera-B4.09.24.1\n");
  }

  CommandResult Mocap(const std::string& args) {
    gchar* root = umockdev_testbed_get_root_dir(testbed_);
    const std::string env =
        "LD_PRELOAD=libumockdev-preload.so.0 UMOCKDEV_DIR=" + mocap::testing::ShellQuote(root) +
        " ";
    g_free(root);
    return mocap::testing::RunCommand(env + mocap::testing::MocapBinary(), args);
  }

 private:
  UMockdevTestbed* testbed_;
};

TEST_F(CamerasCli, ListsCamerasAsATable) {
  AddRig();
  const CommandResult result = Mocap("cameras list");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.stdout_text, HasSubstr("id"));
  EXPECT_THAT(result.stdout_text, HasSubstr("ps3eye:path:usb-1-2.4"));
  EXPECT_THAT(result.stdout_text, HasSubstr("v4l2:serial:A1B2C3"));
  EXPECT_THAT(result.stdout_text, HasSubstr("/dev/video0"));
  EXPECT_THAT(result.stdout_text, HasSubstr("Webcam A"));
  // Sorted by id: the PS3 Eye row comes first.
  EXPECT_LT(result.stdout_text.find("ps3eye:"), result.stdout_text.find("v4l2:"));
}

TEST_F(CamerasCli, ListsCamerasAsJson) {
  AddRig();
  const CommandResult result = Mocap("cameras list --json");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const auto json = nlohmann::json::parse(result.stdout_text, nullptr, false);
  ASSERT_TRUE(json.is_array()) << result.stdout_text;
  ASSERT_EQ(json.size(), 2u) << result.stdout_text;
  EXPECT_EQ(json[0]["id"], "ps3eye:path:usb-1-2.4");
  EXPECT_EQ(json[0]["kind"], "ps3eye");
  EXPECT_EQ(json[0]["device"], "001:007");
  EXPECT_EQ(json[1]["id"], "v4l2:serial:A1B2C3");
  EXPECT_EQ(json[1]["device"], "/dev/video0");
  EXPECT_EQ(json[1]["bus_path"], "usb-1-2.1");
  EXPECT_EQ(json[1]["serial"], "A1B2C3");
}

TEST_F(CamerasCli, NoCamerasIsNotAnError) {
  const CommandResult result = Mocap("cameras list");
  EXPECT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.stdout_text, HasSubstr("no cameras found"));
}

}  // namespace
