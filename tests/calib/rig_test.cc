#include "mocap/calib/rig.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <string>

#include "mocap/testing/random_motion.h"
#include "mocap/testing/validation.h"

namespace mocap::calib {
namespace {

using ::testing::HasSubstr;

Rig SampleRig(std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Rig rig;
  rig.up_axis = Axis::kZ;
  rig.provenance["source"] = "test";
  rig.quality["rms_reprojection_px"] = 0.123456789012345;
  for (int i = 0; i < 6; ++i) {
    RigCamera c;
    c.id = CameraId("usb-1.2." + std::to_string(i));
    Distortion d;
    d.k1 = 0.1 * u(rng);
    d.k2 = 0.01 * u(rng);
    d.p1 = 0.001 * u(rng);
    d.p2 = 0.001 * u(rng);
    d.k3 = 0.001 * u(rng);
    if (i % 2) d.k4 = 0.01 * u(rng);
    c.model = CameraModel(1280, 1024,
                          {900 + 10 * u(rng), 901 + 10 * u(rng), 640 + u(rng), 512 + u(rng)}, d);
    c.cam_from_world =
        RigidTransform(testing::RandomRotation(rng), Eigen::Vector3d(u(rng), u(rng), 3 + u(rng)));
    rig.cameras.push_back(c);
  }
  return rig;
}

TEST(RigTest, RoundTripsExactly) {
  const Rig rig = SampleRig(1);
  auto text = FormatRig(rig);
  ASSERT_TRUE(text.ok()) << text.status();
  EXPECT_THAT(*text, HasSubstr("format: mocap-rig"));
  EXPECT_THAT(*text, HasSubstr("centre of the top-left pixel"));
  auto back = ParseRig(*text, "rig.yaml");
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->cameras.size(), rig.cameras.size());
  EXPECT_EQ(back->up_axis, rig.up_axis);
  EXPECT_EQ(back->provenance, rig.provenance);
  EXPECT_EQ(back->quality, rig.quality);
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    const RigCamera& a = rig.cameras[i];
    const RigCamera& b = back->cameras[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.model.width_px(), b.model.width_px());
    EXPECT_EQ(a.model.intrinsics().fx_px, b.model.intrinsics().fx_px);
    EXPECT_EQ(a.model.intrinsics().cy_px, b.model.intrinsics().cy_px);
    EXPECT_EQ(a.model.distortion().k1, b.model.distortion().k1);
    EXPECT_EQ(a.model.distortion().k4, b.model.distortion().k4);
    EXPECT_LT((a.cam_from_world.translation_m() - b.cam_from_world.translation_m()).norm(), 1e-15);
    EXPECT_LT(a.cam_from_world.rotation().angularDistance(b.cam_from_world.rotation()), 1e-12);
  }
  EXPECT_NE(back->Find(CameraId("usb-1.2.3")), nullptr);
  EXPECT_EQ(back->Find(CameraId("nope")), nullptr);
}

// Ids with control bytes do not survive YAML next to bytes that are not
// UTF-8 (the calib_files fuzzer found "\377\032"), and terminals act on
// them: refused, with the id escaped in the message. Latin-1 ids still
// round-trip.
TEST(RigTest, CameraIdsWithControlBytesAreRefusedAndLatin1IdsRoundTrip) {
  Rig rig = SampleRig(2);
  rig.cameras[0].id = CameraId("\xff\x1a");
  auto text = FormatRig(rig);
  ASSERT_FALSE(text.ok());
  EXPECT_THAT(text.status().message(), HasSubstr("'\\xff\\x1a' holds control characters"));
  rig.cameras[0].id = CameraId("cam\n1");
  EXPECT_FALSE(FormatRig(rig).ok());
  rig.cameras[0].id = CameraId("sim-\xff");
  text = FormatRig(rig);
  ASSERT_TRUE(text.ok()) << text.status();
  auto back = ParseRig(*text, "rig.yaml");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->cameras[0].id, rig.cameras[0].id);
}

TEST(RigTest, WriteAndReadFile) {
  const auto path = std::filesystem::temp_directory_path() / "mocap_rig_test.yaml";
  ASSERT_TRUE(WriteRig(SampleRig(2), path).ok());
  auto back = ReadRig(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->cameras.size(), 6u);
  std::filesystem::remove(path);
  EXPECT_EQ(ReadRig(path).status().code(), ErrorCode::kNotFound);
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos)
    ADD_FAILURE() << "missing " << from;
  else
    text.replace(at, from.size(), to);
  return text;
}

TEST(RigTest, BadFilesGiveClearErrors) {
  const std::string good = *FormatRig(SampleRig(3));
  struct Case {
    std::string text;
    std::string message;
  } cases[] = {
      {"cameras: [", "invalid YAML"},
      {"just text", "expected a YAML mapping"},
      {Replace(good, "format: mocap-rig", "format: other"), "not a mocap rig file"},
      {Replace(good, "version: 1", "version: 7"), "rig file version 7"},
      {Replace(good, "fx_px:", "fx:"), "missing 'fx_px'"},
      {Replace(good, "model: pinhole-opencv", "model: fisheye"), "must be 'pinhole-opencv'"},
      {Replace(good, "image_size_px: [1280, 1024]", "image_size_px: [1280]"), "list of 2 numbers"},
      {Replace(good, "id: usb-1.2.1", "id: usb-1.2.0"), "appears twice"},
      {Replace(good, "up_axis: Z", "up_axis: W"), "up_axis"},
      {Replace(good, "rotation_wxyz: [", "rotation_wxyz: [2, "), "list of 4 numbers"},
  };
  for (const Case& c : cases) {
    auto rig = ParseRig(c.text, "rig.yaml");
    ASSERT_FALSE(rig.ok()) << c.message;
    EXPECT_EQ(rig.status().code(), ErrorCode::kParseError) << rig.status();
    EXPECT_THAT(rig.status().message(), HasSubstr("rig.yaml")) << rig.status();
    EXPECT_THAT(rig.status().message(), HasSubstr(c.message)) << rig.status();
  }
  // A missing key is reported at its camera's line.
  auto missing = ParseRig(Replace(good, "fx_px:", "fx:"), "rig.yaml");
  EXPECT_THAT(missing.status().message(),
              ::testing::ContainsRegex("rig.yaml:[0-9]+: camera 'usb-1.2.0'"));
}

TEST(RigTest, ValidateRigNamesTheInvalidCamera) {
  using Spoil = testing::SpoiledField<Rig>;
  testing::ExpectErrorsNameFields(
      SampleRig(3), ValidateRig,
      {
          Spoil{"empty id", [](Rig& r) { r.cameras[2].id = CameraId(""); }},
          Spoil{"control characters", [](Rig& r) { r.cameras[2].id = CameraId("usb\n1"); }},
          Spoil{"camera id 'usb-1.2.0' appears twice",
                [](Rig& r) { r.cameras[4].id = r.cameras[0].id; }},
          Spoil{"camera 'usb-1.2.5': camera model: fx_px",
                [](Rig& r) {
                  const CameraModel& m = r.cameras[5].model;
                  r.cameras[5].model = CameraModel(m.width_px(), m.height_px(),
                                                   {0.0, 900.0, 640.0, 512.0}, m.distortion());
                }},
      });
}

}  // namespace
}  // namespace mocap::calib
