// One capture session on simulated cameras: its state machine, the take it
// records, the consumers it feeds and the cameras.json it writes.
#include "mocap/capture/capture_session.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "mocap/capture/camera_factory.h"
#include "mocap/capture/recording.h"
#include "mocap/simulators/simulated_capture.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::capture {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class CaptureSessionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("mocap_capture_session_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    simulators::VirtualRigOptions rig_options;
    rig_options.num_cameras = 3;
    rig_options.width_px = 320;
    rig_options.height_px = 240;
    rig_ = simulators::MakeVirtualRig(rig_options).value();
  }
  void TearDown() override { fs::remove_all(dir_); }

  // 0.2 s of wand at 50 Hz: 10 frame sets from each of the three cameras.
  std::vector<std::unique_ptr<FrameSource>> Cameras() const {
    simulators::SimulatedCaptureOptions sim;
    sim.scene = simulators::StandardScene::kWand;
    sim.duration_s = 0.2;
    sim.frame_rate_hz = 50.0;
    auto cameras = simulators::MakeSimulatedCaptureCameras(rig_, sim);
    EXPECT_TRUE(cameras.ok()) << cameras.status();
    return std::move(cameras).value();
  }

  CaptureSessionConfig Config() const {
    CaptureSessionConfig config;
    config.take_dir = dir_ / "take";
    for (const auto& camera : rig_.cameras) {
      RecordedCamera recorded;
      recorded.id = camera.id;
      recorded.format = {camera.model.width_px(), camera.model.height_px(), PixelFormat::kGrey8,
                         camera.model.width_px()};
      config.session.cameras.push_back(recorded);
    }
    config.session.nominal_rate_hz = 50.0;
    config.session.rig_snapshot = "cameras: []\n";
    config.simulated_time = true;
    return config;
  }

  static void WaitToEnd(CaptureSession& session) {
    // The simulated cameras end by count; the bound only stops a broken run.
    EXPECT_TRUE(session.Wait(std::chrono::minutes(5)));
  }

  fs::path dir_;
  calib::Rig rig_;
};

TEST_F(CaptureSessionTest, RecordsEverySetFeedsConsumersAndReportsTheCameras) {
  CaptureSession session(Cameras());
  EXPECT_EQ(session.state(), SessionState::kCreated);
  ASSERT_TRUE(session.Configure(Config()).ok());
  EXPECT_EQ(session.state(), SessionState::kConfigured);
  std::atomic<int> seen{0};
  std::atomic<int> complete{0};
  ASSERT_TRUE(session
                  .AddConsumer([&](const FrameSet& set) {
                    ++seen;
                    complete += set.partial() ? 0 : 1;
                  })
                  .ok());
  ASSERT_TRUE(session.Start().ok());
  EXPECT_EQ(session.state(), SessionState::kRunning);
  WaitToEnd(session);
  ASSERT_TRUE(session.Stop().ok());
  EXPECT_EQ(session.state(), SessionState::kStopped);

  const CaptureSessionStats stats = session.Statistics();
  EXPECT_EQ(stats.pipeline.sets, 10);
  EXPECT_EQ(stats.sets_recorded, 10);
  EXPECT_GT(stats.bytes_recorded, 0);
  EXPECT_EQ(seen.load(), 10);
  EXPECT_EQ(complete.load(), 10);

  // The take reads back with every set.
  auto reader = RecordingReader::Open(dir_ / "take");
  ASSERT_TRUE(reader.ok()) << reader.status();
  EXPECT_TRUE((*reader)->complete());
  auto sets = (*reader)->ReadAll();
  ASSERT_TRUE(sets.ok());
  EXPECT_EQ(sets->size(), 10u);

  std::ifstream in(dir_ / "take" / "cameras.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  ASSERT_EQ(report["cameras"].size(), 3u);
  for (std::size_t c = 0; c < 3; ++c) {
    const nlohmann::json& camera = report["cameras"][c];
    EXPECT_EQ(camera["id"], rig_.cameras[c].id.str());
    EXPECT_EQ(camera["kind"], "sim");
    EXPECT_EQ(camera["status"], "ok");
    EXPECT_EQ(camera["frames"], 10);
    EXPECT_EQ(camera["dropped"], 0);
    EXPECT_EQ(camera["sync"]["frames_in_sets"], 10);
  }
  EXPECT_FALSE(fs::exists(dir_ / "take" / "cameras.json.tmp"));
}

TEST_F(CaptureSessionTest, CallsInTheWrongStateFailNamingTheState) {
  CaptureSession session(Cameras());
  Status early = session.Start();
  EXPECT_EQ(early.code(), ErrorCode::kFailedPrecondition);
  EXPECT_THAT(early.message(), HasSubstr("Start needs a configured session, this one is created"));
  EXPECT_EQ(session.Stop().code(), ErrorCode::kFailedPrecondition);
  ASSERT_TRUE(session.Configure(Config()).ok());
  Status twice = session.Configure(Config());
  EXPECT_EQ(twice.code(), ErrorCode::kFailedPrecondition);
  EXPECT_THAT(twice.message(), HasSubstr("configured"));
  ASSERT_TRUE(session.Start().ok());
  EXPECT_EQ(session.AddConsumer([](const FrameSet&) {}).code(), ErrorCode::kFailedPrecondition);
  WaitToEnd(session);
  ASSERT_TRUE(session.Stop().ok());
  EXPECT_THAT(session.Stop().message(), HasSubstr("this one is stopped"));
  EXPECT_THAT(session.Start().message(), HasSubstr("this one is stopped"));
}

TEST_F(CaptureSessionTest, ConfigurationThatDisagreesWithTheCamerasIsRefused) {
  CaptureSession session(Cameras());
  CaptureSessionConfig fewer = Config();
  fewer.session.cameras.pop_back();
  EXPECT_THAT(session.Configure(fewer).message(), HasSubstr("3 cameras but 2"));
  CaptureSessionConfig swapped = Config();
  std::swap(swapped.session.cameras[0], swapped.session.cameras[1]);
  EXPECT_THAT(session.Configure(swapped).message(), HasSubstr("camera 0 is"));
  EXPECT_EQ(session.state(), SessionState::kCreated);
  EXPECT_FALSE(fs::exists(dir_ / "take"));  // nothing made on a refused configuration
}

TEST_F(CaptureSessionTest, ACameraThatCannotOpenIsNamedInCamerasJson) {
  auto cameras = Cameras();
  cameras[1] =
      MakeUnavailableCamera(cameras[1]->id(), NotFoundError("camera unplugged before the take"));
  CaptureSession strict(std::move(cameras));
  const Status configured = strict.Configure(Config());
  ASSERT_FALSE(configured.ok());
  EXPECT_THAT(configured.message(), HasSubstr("unplugged before the take"));
  EXPECT_EQ(strict.state(), SessionState::kCreated);
  // The take folder keeps its session and says which camera failed.
  EXPECT_TRUE(fs::exists(dir_ / "take" / "session.txt"));
  std::ifstream in(dir_ / "take" / "cameras.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  ASSERT_EQ(report["cameras"].size(), 3u);
  EXPECT_EQ(report["cameras"][1]["kind"], "");
  EXPECT_EQ(report["cameras"][0]["kind"], "sim");
}

TEST_F(CaptureSessionTest, RealCameraSessionsGoOnWithoutAFailedCamera) {
  auto cameras = Cameras();
  cameras[2] = MakeUnavailableCamera(cameras[2]->id(), NotFoundError("camera not connected"));
  CaptureSession session(std::move(cameras));
  CaptureSessionConfig config = Config();
  config.real_cameras = true;
  ASSERT_TRUE(session.Configure(config).ok());
  ASSERT_TRUE(session.Start().ok());
  WaitToEnd(session);
  ASSERT_TRUE(session.Stop().ok());
  const CaptureSessionStats stats = session.Statistics();
  EXPECT_TRUE(stats.pipeline.cameras[2].failed_at_start);
  EXPECT_EQ(stats.sets_recorded, 10);
  std::ifstream in(dir_ / "take" / "cameras.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  EXPECT_EQ(report["cameras"][2]["status"], "failed at start");
  EXPECT_THAT(report["cameras"][2]["error"].get<std::string>(), HasSubstr("not connected"));
  EXPECT_EQ(report["cameras"][0]["status"], "ok");
}

TEST_F(CaptureSessionTest, ASessionConfiguredButNeverStartedLeavesAClosedTake) {
  {
    CaptureSession session(Cameras());
    ASSERT_TRUE(session.Configure(Config()).ok());
  }
  auto reader = RecordingReader::Open(dir_ / "take");
  ASSERT_TRUE(reader.ok()) << reader.status();
  EXPECT_TRUE((*reader)->complete());
  EXPECT_EQ((*reader)->ReadAll()->size(), 0u);
  std::ifstream in(dir_ / "take" / "cameras.json");
  EXPECT_EQ(nlohmann::json::parse(in)["cameras"].size(), 3u);
}

TEST_F(CaptureSessionTest, RawFramesAreRecordedWhenAsked) {
  CaptureSession session(Cameras());
  CaptureSessionConfig config = Config();
  config.record_frames = true;
  ASSERT_TRUE(session.Configure(config).ok());
  ASSERT_TRUE(session.Start().ok());
  WaitToEnd(session);
  ASSERT_TRUE(session.Stop().ok());
  const CaptureSessionStats stats = session.Statistics();
  // Not live: the encoder is waited for, so every frame is kept.
  EXPECT_EQ(stats.frames_written, 30);
  EXPECT_EQ(stats.frames_skipped, 0);
  EXPECT_EQ(stats.frames_error, "");
  EXPECT_TRUE(fs::exists(dir_ / "take" / "frames.csv"));
}

}  // namespace
}  // namespace mocap::capture
