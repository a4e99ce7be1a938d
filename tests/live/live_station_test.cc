// The station on the simulator, without a browser: the preview loops,
// commands act on the sessions folder, bad ones change nothing.
#include "mocap/live/live_station.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "mocap/simulators/simulated_capture.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::live {
namespace {

namespace fs = std::filesystem;

bool WaitFor(const std::function<bool()>& done) {
  // Polls, not a deadline tuned to this machine: 60 s is far beyond need.
  for (int i = 0; i < 6000 && !done(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

std::unique_ptr<LiveStation> MakeStation(const fs::path& sessions, const calib::Rig& rig,
                                         const std::string& scene) {
  LiveStationOptions options;
  options.rig = rig;
  options.sessions_dir = sessions;
  options.mocap_binary = "/bin/false";
  options.scene = scene;
  CameraMaker cameras =
      [rig](const std::string& filmed,
            std::uint32_t loop) -> Result<std::vector<std::unique_ptr<capture::FrameSource>>> {
    simulators::SimulatedCaptureOptions sim;
    sim.scene =
        filmed == "lframe" ? simulators::StandardScene::kLFrame : simulators::StandardScene::kWand;
    sim.duration_s = filmed == "wand" ? 1.0 : 600.0;  // the wand short: the preview must loop
    sim.seed = 1 + loop;
    sim.real_time = true;
    return simulators::MakeSimulatedCaptureCameras(rig, sim);
  };
  auto station = LiveStation::Create(options, cameras);
  EXPECT_TRUE(station.ok()) << station.status();
  return station.ok() ? std::move(*station) : nullptr;
}

calib::Rig SmallRig() {
  simulators::VirtualRigOptions options;
  options.num_cameras = 3;
  options.width_px = 320;
  options.height_px = 240;
  return *simulators::MakeVirtualRig(options);
}

TEST(ValidateTakeNameTest, NamesNotPaths) {
  for (const char* good : {"take1", "Take_01-b.2", "a"}) EXPECT_TRUE(ValidateTakeName(good).ok());
  for (const char* bad : {"", "../x", "a/b", ".hidden", "-rf", "a b", "x\\y", "é"}) {
    EXPECT_FALSE(ValidateTakeName(bad).ok()) << bad;
  }
  EXPECT_FALSE(ValidateTakeName(std::string(65, 'a')).ok());
}

TEST(LiveStationTest, PreviewLoopsAndRecordsATake) {
  const fs::path sessions = fs::path(::testing::TempDir()) / "station_record";
  fs::remove_all(sessions);
  auto station = MakeStation(sessions, SmallRig(), "wand");
  ASSERT_NE(station, nullptr);
  ASSERT_TRUE(station->Start().ok());
  // The 1 s scene ends and the preview starts again, the frames flowing on.
  ASSERT_TRUE(WaitFor([&] { return station->Counters().preview_restarts >= 1; }));
  const std::int64_t seen = station->Counters().sets_seen;
  ASSERT_TRUE(WaitFor([&] { return station->Counters().sets_seen > seen + 60; }));

  // The L-frame scene lasts: the take ends when told to.
  station->OnMessage(1, R"({"type":"command","id":1,"command":"scene","scene":"lframe"})");
  station->OnMessage(1, R"({"type":"command","id":1,"command":"record","take":"t1"})");
  ASSERT_TRUE(WaitFor([&] { return fs::exists(sessions / "t1" / "detections.bin"); }));
  station->OnMessage(1, R"({"type":"command","id":2,"command":"stop"})");
  ASSERT_TRUE(WaitFor([&] { return fs::exists(sessions / "t1" / "console.json"); }));

  // Bad commands: counted, nothing made.
  const std::int64_t bad = station->Counters().bad_commands;
  for (const char* message :
       {"not json", R"({"type":"command"})",
        R"({"type":"command","command":"record","take":"../escaped_take_zz"})",
        R"({"type":"command","command":"record","take":"a/b"})",
        R"({"type":"command","command":"record","take":"t1"})",  // exists
        R"({"type":"command","command":"record","take":7})",
        R"({"type":"command","command":"camera","threshold":999})",
        R"({"type":"command","command":"reconstruct","take":"nope"})",
        R"({"type":"command","command":"launch_missiles"})", R"([1,2,3])"}) {
    station->OnMessage(1, message);
  }
  ASSERT_TRUE(WaitFor([&] { return station->Counters().bad_commands == bad + 10; }));
  EXPECT_FALSE(fs::exists(sessions.parent_path() / "escaped_take_zz"));
  EXPECT_FALSE(fs::exists(sessions / "a"));
  station->Stop();
}

// The other cameras' IR strobes stay put in every frame: the mask learns
// them, and clearing it brings them back.
TEST(LiveStationTest, MaskLearnsStaticReflections) {
  const fs::path sessions = fs::path(::testing::TempDir()) / "station_mask";
  fs::remove_all(sessions);
  auto station = MakeStation(sessions, SmallRig(), "lframe");
  ASSERT_NE(station, nullptr);
  ASSERT_TRUE(station->Start().ok());
  const std::int64_t restarts = station->Counters().preview_restarts;
  station->OnMessage(1, R"({"type":"command","id":1,"command":"mask"})");
  ASSERT_TRUE(WaitFor([&] { return station->Counters().masked_px > 0; }));
  ASSERT_TRUE(WaitFor([&] { return station->Counters().preview_restarts > restarts; }));
  station->OnMessage(1, R"({"type":"command","id":2,"command":"clear_mask"})");
  ASSERT_TRUE(WaitFor([&] { return station->Counters().masked_px == 0; }));
  EXPECT_EQ(station->Counters().bad_commands, 0);
  station->Stop();
}

TEST(LiveStationTest, StopClosesATakeBeingRecorded) {
  const fs::path sessions = fs::path(::testing::TempDir()) / "station_stop";
  fs::remove_all(sessions);
  auto station = MakeStation(sessions, SmallRig(), "lframe");
  ASSERT_NE(station, nullptr);
  ASSERT_TRUE(station->Start().ok());
  station->OnMessage(1, R"({"type":"command","id":1,"command":"record","take":"kept"})");
  ASSERT_TRUE(WaitFor([&] { return fs::exists(sessions / "kept" / "detections.bin"); }));
  EXPECT_FALSE(fs::exists(sessions / "kept" / "console.json"));  // still recording
  station->Stop();
  EXPECT_TRUE(fs::exists(sessions / "kept" / "console.json"));
  EXPECT_TRUE(fs::exists(sessions / "kept" / "cameras.json"));  // closed by the session
}

}  // namespace
}  // namespace mocap::live
