// `mocap capture --source ps3eye` as a user runs it, against emulated PS3
// Eyes on umockdev: the binary runs with the umockdev preload, its libusb
// driver talks to the cameras emulated in this process, the frames go
// through the capture pipeline to detections, and a camera missing at start
// and one unplugged mid-take are recorded in cameras.json while the take
// goes on with the others.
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
#include "mocap/testing/emulated_ps3eye.h"
#include "mocap/testing/marker_image.h"

namespace mocap {
namespace {

using testing::EmulatedPs3EyeConfig;
using testing::EmulatedPs3Eyes;
using ::testing::HasSubstr;

constexpr int kWidth = 320;
constexpr int kHeight = 240;
constexpr int kMarkers = 3;

// What camera `camera` sees: its own spots at sub-pixel centres, fixed over the take.
testing::MarkerSpots Spots(int camera) {
  testing::MarkerSpots spots;
  for (int i = 0; i < kMarkers; ++i)
    spots.centres_px.emplace_back(60.25 + 80.0 * i + 7.0 * camera, 70.5 + 45.0 * i + 3.0 * camera);
  return spots;
}

testing::FrameContent Markers(int camera) {
  return [camera](std::int64_t, int w, int h, std::vector<std::uint8_t>& grey) {
    testing::DrawMarkerSpots(Spots(camera), w, h, grey);
  };
}

std::string Id(int port) { return "ps3eye:path:usb-1-" + std::to_string(port); }

// What cameras.json says of a camera whose sensor made `produced` frames:
// every one came out of the driver or shows as a gap in its counter, and
// every one delivered is in a set, rejected, or dropped by the pipeline:
// nothing is lost uncounted. These are counts, exact whatever the machine's
// load. Returns the frames in sets.
int ExpectAccounted(const nlohmann::json& camera, int produced) {
  const int frames = camera.at("frames").get<int>();
  const int dropped = camera.at("dropped").get<int>();
  const int pipeline = camera.at("pipeline_drops").get<int>();
  const int in_sets = camera.at("sync").at("frames_in_sets").get<int>();
  const int rejected = camera.at("rejected").get<int>();
  EXPECT_EQ(in_sets + rejected + pipeline, frames) << camera.dump(2);
  EXPECT_LE(frames, produced) << camera.dump(2);
  // Gaps in the counter are frames lost after the sensor; the pipeline's
  // drops are among them. (Frames lost at the very end of a stream leave
  // no gap to see.)
  EXPECT_GE(frames + dropped - pipeline, produced - 2) << camera.dump(2);
  EXPECT_LE(frames + dropped - pipeline, produced) << camera.dump(2);
  return in_sets;
}

TEST(CapturePs3EyeCli, StreamsToDetectionsAndRecordsFailedCameras) {
  EmulatedPs3Eyes bus;
  constexpr int kConnected = 3;
  for (int c = 0; c < kConnected; ++c) {
    EmulatedPs3EyeConfig config;
    config.port = "1-" + std::to_string(c + 1);
    config.devnum = 2 + c;
    config.capabilities = c == 1 ? testing::kUsbCapsContinuation : testing::kUsbCapsScatterGather;
    config.content = Markers(c);
    (void)bus.Add(config);
  }
  const std::filesystem::path dir = testing::ScratchDir("capture_ps3eye_cli");
  calib::Rig rig;
  for (int port : {1, 2, 3, 9}) {  // usb-1-9 is not plugged in
    rig.cameras.push_back({CameraId(Id(port)),
                           calib::CameraModel(kWidth, kHeight, {300, 300, 160, 120}, {}),
                           RigidTransform()});
  }
  ASSERT_TRUE(calib::WriteRig(rig, dir / "rig.yaml").ok());

  // The cameras' sensors make a frame each on a 30 fps schedule once the
  // driver has started them, but in step with the bus: frame k + 1 is made
  // only once every camera's frame k is in the driver's hands, so a slow or
  // loaded machine delays frames instead of losing them at the sensor. The
  // schedule stays fixed (a late frame is followed by prompt ones), so the
  // host clock keeps the rate of the PTS, which the simulated clock gives.
  // Camera 2 is unplugged after 45 frames, the others once their kFrames
  // frames are all in the driver's hands: the take ends by count.
  constexpr int kFrames = 90;
  constexpr int kUnplugAt = 45;
  std::atomic<bool> stop{false};
  std::thread sensors([&] {
    const auto wait_for = [&](const auto& done) {
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      while (!done() && !stop.load() && std::chrono::steady_clock::now() < give_up) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    };
    wait_for([&] {
      for (int c = 0; c < kConnected; ++c) {
        if (!bus.state(c).streaming) return false;
      }
      return true;
    });
    auto next = std::chrono::steady_clock::now();
    for (int k = 0; k < kFrames && !stop.load(); ++k) {
      if (k == kUnplugAt) bus.Unplug(2);  // its 45 frames are all in the driver's hands
      for (int c = 0; c < kConnected; ++c) {
        if (c != 2 || k < kUnplugAt) bus.Produce(c, 1);
      }
      wait_for([&] {
        for (int c = 0; c < kConnected; ++c) {
          if ((c != 2 || k < kUnplugAt) && bus.state(c).frames_sent < k + 1) return false;
        }
        return true;
      });
      next += std::chrono::microseconds(33333);
      std::this_thread::sleep_until(next);
    }
    for (int c = 0; c < 2; ++c) bus.Unplug(c);
  });
  const std::string env =
      "LD_PRELOAD=libumockdev-preload.so.0 UMOCKDEV_DIR=" + testing::ShellQuote(bus.root_dir()) +
      " ";
  const testing::CommandResult result =
      testing::RunCommand(env + testing::MocapBinary(),
                          "capture --rig " + testing::ShellQuote(dir / "rig.yaml") +
                              " --source ps3eye --fps 30 --sync hardware --quiet "
                              // The unplugs end the take; --duration only bounds a broken run. A
                              // frame set waits up to 2 s for a camera late on a loaded machine.
                              "--duration 120 --set-timeout-ms 2000 "
                              "--out " +
                              testing::ShellQuote(dir / "take"));
  stop.store(true);
  sensors.join();
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.stderr_text, HasSubstr(Id(9) + " failed at start"));
  EXPECT_THAT(result.stderr_text, HasSubstr("not connected"));
  EXPECT_THAT(result.stderr_text, HasSubstr("goes on with 3 of 4 cameras"));

  const nlohmann::json report =
      nlohmann::json::parse(testing::ReadFileText(dir / "take" / "cameras.json"));
  const auto& cameras = report.at("cameras");
  ASSERT_EQ(cameras.size(), 4u) << report.dump(2);
  for (int c : {0, 1}) {
    EXPECT_EQ(cameras[c].at("status"), "failed during take")
        << report.dump(2);  // unplugged at the end
    EXPECT_EQ(cameras[c].at("kind"), "ps3eye");
    EXPECT_EQ(cameras[c].at("device"), bus.UsbDevice(c));
  }
  std::vector<int> in_sets = {ExpectAccounted(cameras[0], kFrames),
                              ExpectAccounted(cameras[1], kFrames),
                              ExpectAccounted(cameras[2], kUnplugAt)};
  EXPECT_EQ(cameras[2].at("status"), "failed during take") << report.dump(2);
  EXPECT_THAT(cameras[2].at("error").get<std::string>(), HasSubstr("unplugged"));
  EXPECT_EQ(cameras[3].at("status"), "failed at start");
  EXPECT_THAT(cameras[3].at("error").get<std::string>(), HasSubstr("not connected"));
  EXPECT_EQ(cameras[3].at("frames"), 0);

  // The detections: every marker of every frame, where the camera saw it.
  auto reader = capture::RecordingReader::Open(dir / "take");
  ASSERT_TRUE(reader.ok()) << reader.status();
  auto sets = (*reader)->ReadAll();
  ASSERT_TRUE(sets.ok()) << sets.status();
  std::vector<int> frames_with_all_markers(4, 0);
  std::vector<int> present(4, 0);
  std::string odd;  // what the sets that miss markers look like, for the failure message
  double worst_px = 0.0;
  for (const capture::FrameSet& set : sets.value()) {
    for (int c = 0; c < 4; ++c) {
      const capture::CameraSlot& slot = set.cameras[static_cast<std::size_t>(c)];
      if (!slot.present) continue;
      ASSERT_LT(c, kConnected);
      std::vector<Eigen::Vector2d> centroids;
      for (const auto& blob : slot.detections.blobs) centroids.push_back(blob.centroid_px);
      const testing::SpotMatch match = testing::MatchSpots(Spots(c), centroids, 0.5);
      const int matched = match.matched;
      worst_px = std::max(worst_px, match.worst_px);
      ++present[static_cast<std::size_t>(c)];
      if (matched == kMarkers && slot.detections.blobs.size() == kMarkers) {
        ++frames_with_all_markers[c];
      } else if (odd.size() < 2000) {
        odd += "camera " + std::to_string(c) + " seq " + std::to_string(slot.detections.sequence) +
               ": " + std::to_string(slot.detections.blobs.size()) + " blobs, " +
               std::to_string(matched) + " matched\n";
      }
    }
  }
  SCOPED_TRACE(::testing::Message() << "sets " << sets.value().size() << ", present " << present[0]
                                    << " " << present[1] << " " << present[2] << "\n"
                                    << odd << report.dump(2));
  // Every frame in a set has its markers where the camera saw them, and
  // every frame a camera delivered is in the recording.
  for (int c = 0; c < kConnected; ++c) {
    const std::size_t i = static_cast<std::size_t>(c);
    EXPECT_EQ(frames_with_all_markers[i], in_sets[i]);
    EXPECT_EQ(present[i], in_sets[i]);
    EXPECT_GT(in_sets[i], 0);
  }
  // (How many frames make it into sets depends on the machine's load: the
  // synchroniser holds out frames whose arrival jumps against their
  // camera's clock, and counts them, as checked above.)
  EXPECT_LT(worst_px, 0.1) << "centroids against the emulated markers' positions";
}

// Every camera failing at start (a rate the PS3 Eye cannot do, one not
// plugged in): a clear error, exit 1, and cameras.json still says why.
TEST(CapturePs3EyeCli, NoCameraStartingIsAClearErrorAndRecorded) {
  EmulatedPs3Eyes bus;
  (void)bus.Add({});
  const std::filesystem::path dir = testing::ScratchDir("capture_ps3eye_cli_none");
  calib::Rig rig;
  for (int port : {1, 9}) {
    rig.cameras.push_back({CameraId(Id(port)),
                           calib::CameraModel(640, 480, {600, 600, 320, 240}, {}),
                           RigidTransform()});
  }
  ASSERT_TRUE(calib::WriteRig(rig, dir / "rig.yaml").ok());
  const std::string env =
      "LD_PRELOAD=libumockdev-preload.so.0 UMOCKDEV_DIR=" + testing::ShellQuote(bus.root_dir()) +
      " ";
  const std::string common =
      "capture --rig " + testing::ShellQuote(dir / "rig.yaml") + " --source auto ";
  testing::CommandResult result = testing::RunCommand(
      env + testing::MocapBinary(),
      common + "--fps 120 --duration 1 --quiet --out " + testing::ShellQuote(dir / "take"));
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_THAT(result.stderr_text, HasSubstr("no camera could be started"));
  EXPECT_THAT(result.stderr_text, HasSubstr(Id(1)));
  const nlohmann::json report =
      nlohmann::json::parse(testing::ReadFileText(dir / "take" / "cameras.json"));
  ASSERT_EQ(report.at("cameras").size(), 2u);
  for (const auto& camera : report.at("cameras")) EXPECT_EQ(camera.at("status"), "failed at start");
  EXPECT_THAT(report.at("cameras")[0].at("error").get<std::string>(),
              HasSubstr("75"));  // VGA's top rate
  // Simulator-only options are refused with real cameras.
  result = testing::RunCommand(env + testing::MocapBinary(),
                               common + "--fast --out " + testing::ShellQuote(dir / "take2"));
  EXPECT_EQ(result.exit_code, 2) << result.output;
  EXPECT_THAT(result.stderr_text, HasSubstr("for the simulator"));
}

}  // namespace
}  // namespace mocap
