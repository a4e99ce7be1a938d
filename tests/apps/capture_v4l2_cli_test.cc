// `mocap cameras rig` and `mocap capture --source v4l2` as a user runs them,
// against an emulated V4L2 camera on umockdev (MMAP streaming through the
// test shim): the starter rig names the camera by its id, the frames go
// through the capture pipeline to detections, a rig camera that is not
// connected is recorded as failed at start, and an unplug mid-take as
// failed during the take, with every frame before it kept.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <thread>

#include "mocap/calib/rig.h"
#include "mocap/capture/recording.h"
#include "mocap/testing/cli.h"
#include "mocap/testing/emulated_v4l2.h"
#include "mocap/testing/marker_image.h"

namespace mocap {
namespace {

using ::testing::HasSubstr;

constexpr int kMarkers = 4;

testing::MarkerSpots Spots() {
  testing::MarkerSpots spots;
  for (int i = 0; i < kMarkers; ++i)
    spots.centres_px.emplace_back(100.3 + 110.0 * i, 90.7 + 70.0 * i);
  spots.sigma_px = 1.8;
  spots.peak_dn = 240.0;
  spots.background_dn = 6.0;
  return spots;
}

void Markers(std::uint32_t, int w, int h, std::vector<std::uint8_t>& grey) {
  testing::DrawMarkerSpots(Spots(), w, h, grey);
}

TEST(CaptureV4l2Cli, StarterRigThenCaptureToDetections) {
  testing::EmulatedV4l2Config config;
  config.width_px = 640;
  config.height_px = 480;
  config.formats = {testing::V4l2Fourcc('G', 'R', 'E', 'Y')};
  config.grey_content = Markers;
  testing::EmulatedV4l2 device(config);
  const std::filesystem::path dir = testing::ScratchDir("capture_v4l2_cli");
  const std::string env = "LD_PRELOAD='libumockdev-preload.so.0 " MOCAP_V4L2_MMAP_SHIM_PATH
                          "' UMOCKDEV_DIR=" +
                          testing::ShellQuote(device.root_dir()) + " ";

  // The starter rig: the camera by its id, at the size it streams at.
  testing::CommandResult result = testing::RunCommand(
      env + testing::MocapBinary(), "cameras rig --out " + testing::ShellQuote(dir / "rig.yaml"));
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.stdout_text, HasSubstr("v4l2:dev:video0  640x480"));
  auto rig = calib::ReadRig(dir / "rig.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status();
  ASSERT_EQ(rig->cameras.size(), 1u);
  EXPECT_EQ(rig->cameras[0].id.str(), "v4l2:dev:video0");
  EXPECT_NEAR(rig->cameras[0].model.intrinsics().fx_px, 320.0 / std::tan(28.0 * M_PI / 180.0),
              1e-6);
  // A second camera the rig knows but that is not plugged in.
  calib::RigCamera absent = rig->cameras[0];
  absent.id = CameraId("v4l2:serial:NOT-HERE");
  rig->cameras.push_back(absent);
  ASSERT_TRUE(calib::WriteRig(*rig, dir / "rig.yaml").ok());
  result = testing::RunCommand(env + testing::MocapBinary(),
                               "cameras rig --out " + testing::ShellQuote(dir / "rig.yaml"));
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_THAT(result.stderr_text,
              HasSubstr("--force"));  // a rig file is never overwritten silently

  constexpr int kFrames = 60;
  constexpr int kUnplugAt = 40;
  std::atomic<bool> stop{false};
  // The sensor makes a frame about every 33 ms, in step with the driver:
  // frame k + 1 only once frame k was dequeued, so a loaded machine delays
  // the take instead of losing frames (timestamps come from the simulated
  // clock). The unplug after kUnplugAt frames ends the take.
  std::thread sensor([&] {
    const auto wait_for = [&](const auto& done) {
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      while (!done() && !stop.load() && std::chrono::steady_clock::now() < give_up) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    };
    wait_for([&] { return device.state().streaming; });
    auto next =
        std::chrono::steady_clock::now();  // a fixed schedule: host time keeps the clock's rate
    for (int k = 0; k < kFrames && !stop.load(); ++k) {
      if (k == kUnplugAt) {
        device.Unplug();  // the driver has every frame before it
        break;
      }
      device.Produce(1);
      wait_for([&] { return device.state().delivered >= k + 1; });
      next += std::chrono::microseconds(33333);
      std::this_thread::sleep_until(next);
    }
  });
  result = testing::RunCommand(env + testing::MocapBinary(),
                               "capture --rig " + testing::ShellQuote(dir / "rig.yaml") +
                                   " --source v4l2 --fps 30 --sync hardware --exposure-us 2000 "
                                   // The unplug ends the take; --duration only bounds a broken run.
                                   "--duration 120 --set-timeout-ms 2000 "
                                   "--quiet --out " +
                                   testing::ShellQuote(dir / "take"));
  stop.store(true);
  sensor.join();
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.stderr_text, HasSubstr("v4l2:serial:NOT-HERE failed at start"));
  EXPECT_EQ(device.state().exposure_absolute, 20);  // 2000 us in 100 us units

  const nlohmann::json report =
      nlohmann::json::parse(testing::ReadFileText(dir / "take" / "cameras.json"));
  const auto& cameras = report.at("cameras");
  ASSERT_EQ(cameras.size(), 2u);
  EXPECT_EQ(cameras[0].at("kind"), "v4l2");
  EXPECT_EQ(cameras[0].at("device"), "/dev/video0");
  EXPECT_EQ(cameras[0].at("status"), "failed during take") << report.dump(2);
  EXPECT_THAT(cameras[0].at("error").get<std::string>(), HasSubstr("v4l2:dev:video0"));
  const int frames = cameras[0].at("frames").get<int>();
  // Every frame the sensor made was dequeued (the sensor waited for it);
  // the pipeline may drop some on a loaded machine, counted.
  EXPECT_EQ(frames, kUnplugAt) << report.dump(2);
  EXPECT_EQ(
      frames + cameras[0].at("dropped").get<int>() - cameras[0].at("pipeline_drops").get<int>(),
      kUnplugAt)
      << report.dump(2);
  EXPECT_EQ(cameras[1].at("status"), "failed at start");

  auto reader = capture::RecordingReader::Open(dir / "take");
  ASSERT_TRUE(reader.ok()) << reader.status();
  auto sets = (*reader)->ReadAll();
  ASSERT_TRUE(sets.ok()) << sets.status();
  int complete = 0;
  double worst_px = 0.0;
  for (const capture::FrameSet& set : sets.value()) {
    const capture::CameraSlot& slot = set.cameras[0];
    EXPECT_FALSE(set.cameras[1].present);
    if (!slot.present) continue;
    std::vector<Eigen::Vector2d> centroids;
    for (const auto& blob : slot.detections.blobs) centroids.push_back(blob.centroid_px);
    const testing::SpotMatch match = testing::MatchSpots(Spots(), centroids, 0.5);
    const int matched = match.matched;
    worst_px = std::max(worst_px, match.worst_px);
    if (matched == kMarkers && slot.detections.blobs.size() == kMarkers) ++complete;
  }
  // Every frame in a set has its markers; every frame delivered is in a set
  // or counted as rejected (the emulated camera's delivery jitters with the
  // machine's load against its exact simulated clock).
  const int in_sets = cameras[0].at("sync").at("frames_in_sets").get<int>();
  EXPECT_EQ(complete, in_sets);
  EXPECT_EQ(
      in_sets + cameras[0].at("rejected").get<int>() + cameras[0].at("pipeline_drops").get<int>(),
      frames)
      << report.dump(2);
  EXPECT_GT(in_sets, 0);
  EXPECT_LT(worst_px, 0.1);
}

}  // namespace
}  // namespace mocap
