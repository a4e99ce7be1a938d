// Replaying recorded frames: takes written by the simulator and by the
// frame recorder come back pixel for pixel with their timing.
#include "mocap/capture/replay_source.h"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <random>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "mocap/capture/frame_files.h"
#include "mocap/capture/frame_recorder.h"
#include "mocap/simulators/props.h"
#include "mocap/simulators/take_writer.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::capture {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("replay_source_" + name);
  fs::remove_all(dir);
  return dir;
}

std::unique_ptr<simulators::SimulatedFrameSource> SmallTake(simulators::PixelFormat format) {
  simulators::VirtualRigOptions rig_options;
  rig_options.num_cameras = 2;
  rig_options.width_px = 320;
  rig_options.height_px = 240;
  simulators::SimulationOptions options;
  options.timing.frame_rate_hz = 100.0;
  options.timing.drop_probability = 0.2;
  options.timing.seed = 3;
  options.duration_s = 0.1;
  options.render.format = format;
  auto take = simulators::SimulatedFrameSource::Create(simulators::MakeVirtualRig(rig_options).value(),
                                                       simulators::MakeLFrameTrack().value(), options);
  EXPECT_TRUE(take.ok()) << take.status();
  return std::move(take).value();
}

// Replays camera `id` of `dir` and checks every frame against the take.
void ExpectReplayMatches(const fs::path& dir, const simulators::SimulatedFrameSource& take, int camera) {
  const CameraId& id = take.rig().cameras[static_cast<std::size_t>(camera)].id;
  ReplayFrameSource replay(dir, id, camera, std::make_shared<SharedEpoch>());
  ASSERT_TRUE(replay.Open().ok());
  ASSERT_TRUE(replay.Configure({}).ok());
  ASSERT_TRUE(replay.Start().ok());
  simulators::SimulatedFrame expected;
  std::int64_t checked = 0;
  for (std::int64_t i = 0; i < take.frames_total(); ++i) {
    if (take.plan().frames[static_cast<std::size_t>(i)].camera != camera) continue;
    take.RenderPlanned(i, expected);
    auto frame = replay.Next(std::chrono::milliseconds(1));
    ASSERT_TRUE(frame.ok()) << frame.status();
    EXPECT_EQ(frame->sequence, expected.timing.sequence);
    EXPECT_EQ(frame->camera, camera);
    EXPECT_NEAR(std::chrono::duration<double>(frame->exposure_start.time_since_epoch()).count(),
                std::chrono::duration<double>(expected.timing.exposure_start_sensor.time_since_epoch()).count(),
                1e-9);
    ASSERT_EQ(frame->pixels.size(), expected.image.data.size());
    EXPECT_TRUE(std::equal(frame->pixels.begin(), frame->pixels.end(), expected.image.data.begin()));
    replay.Release(*frame);
    ++checked;
  }
  EXPECT_GT(checked, 3);
  EXPECT_EQ(replay.Next(std::chrono::milliseconds(1)).status().code(), ErrorCode::kNotFound);
}

TEST(ReplayFrameSourceTest, ReplaysASimulatedTakePixelForPixel) {
  for (auto format : {simulators::PixelFormat::kGrey8, simulators::PixelFormat::kY16}) {
    const fs::path dir = FreshDir(format == simulators::PixelFormat::kGrey8 ? "sim8" : "sim16");
    auto take = SmallTake(format);
    ASSERT_TRUE(simulators::WriteSimulatedTake(dir, *take, {}, {}).ok());
    auto ids = ListReplayCameras(dir);
    ASSERT_TRUE(ids.ok()) << ids.status();
    EXPECT_EQ(ids->size(), 2u);
    ExpectReplayMatches(dir, *take, 0);
    ExpectReplayMatches(dir, *take, 1);
  }
}

TEST(ReplayFrameSourceTest, ReplaysWhatTheFrameRecorderWrote) {
  const fs::path dir = FreshDir("recorder");
  auto take = SmallTake(simulators::PixelFormat::kGrey8);
  std::vector<CameraId> ids;
  for (const auto& camera : take->rig().cameras) ids.push_back(camera.id);
  auto recorder = FrameRecorder::Create(dir, ids, 320 * 240, 64);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  const HostTime zero{};
  simulators::SimulatedFrame simulated;
  for (std::int64_t i = 0; i < take->frames_total(); ++i) {
    take->RenderPlanned(i, simulated);
    Frame frame;
    frame.camera = simulated.timing.camera;
    frame.sequence = simulated.timing.sequence;
    frame.exposure_start = simulated.timing.exposure_start_sensor;
    frame.arrival = zero + std::chrono::duration_cast<HostTime::duration>(
                               Seconds(simulated.timing.arrival_host_s));
    frame.format = {320, 240, PixelFormat::kGrey8, 320};
    frame.pixels = simulated.image.data;
    ASSERT_TRUE((*recorder)->Offer(frame, zero, 4));
  }
  ASSERT_TRUE((*recorder)->Close().ok());
  EXPECT_EQ((*recorder)->written(), take->frames_total());
  EXPECT_EQ((*recorder)->skipped(), 0);
  ExpectReplayMatches(dir, *take, 0);
  ExpectReplayMatches(dir, *take, 1);
}

// Raw frames that cannot be written (a full disk; the file-size limit
// stands in for it) are counted as failed, not as "encoder behind", and
// leave no truncated PNG. In a child process, which alone gets the limit.
TEST(FrameRecorderTest, FailedWritesAreCountedApartAndLeaveNoFile) {
  const fs::path dir = FreshDir("full_disk");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    auto recorder = FrameRecorder::Create(dir, {CameraId("cam0")}, 640 * 480, 4);
    if (!recorder.ok()) ::_exit(10);
    // Noise compresses badly: a PNG of about 300 kB, over the 64 kB limit.
    std::vector<std::uint8_t> pixels(640 * 480);
    std::mt19937 random(7);
    for (auto& p : pixels) p = static_cast<std::uint8_t>(random());
    const rlimit limit{64 * 1024, 64 * 1024};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    Frame frame;
    frame.camera = 0;
    frame.format = {640, 480, PixelFormat::kGrey8, 640};
    frame.pixels = pixels;
    for (int i = 0; i < 3; ++i) {
      frame.sequence = i;
      if (!(*recorder)->Offer(frame, HostTime{}, 0)) ::_exit(11);
    }
    const Status closed = (*recorder)->Close();
    const bool reason = closed.message().find("File too large") != std::string::npos;
    ::_exit((*recorder)->failed() == 3 && (*recorder)->skipped() == 0 && (*recorder)->written() == 0 && reason
                ? 0
                : 12);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "10: create, 11: offer, 12: counts or message";
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().filename() != "frames.csv") {
      ++files;
      ADD_FAILURE() << "left behind: " << entry.path();
    }
  }
  EXPECT_EQ(files, 0);
}

TEST(ReplayFrameSourceTest, BadIndexNamesFileAndLine) {
  const fs::path dir = FreshDir("bad");
  fs::create_directories(dir);
  {
    std::ofstream out(dir / "frames.csv");
    out << "camera,sequence,exposure_start_host_s,sensor_timestamp_s,arrival_host_s,markers,image\n"
        << "c0,0,0,1.0,0.1,0,frames/c0/0.png\n"
        << "c0,x,0,1.0,0.1,0,frames/c0/1.png\n";
  }
  ReplayFrameSource replay(dir, CameraId("c0"), 0, nullptr);
  const Status opened = replay.Open();
  EXPECT_THAT(opened.message(), HasSubstr("frames.csv:3"));
  EXPECT_THAT(opened.message(), HasSubstr("sequence"));
  ReplayFrameSource absent(dir, CameraId("c9"), 0, nullptr);
  EXPECT_FALSE(absent.Open().ok());
  ReplayFrameSource nowhere(dir / "missing", CameraId("c0"), 0, nullptr);
  EXPECT_THAT(nowhere.Open().message(), HasSubstr("frames.csv"));
  {
    std::ofstream out(dir / "frames.csv");
    out << "camera,sequence,exposure_start_host_s,sensor_timestamp_s,arrival_host_s,markers,image\n"
        << "c0,0,0,1.0,0.1,0,../../etc/passwd\n";
  }
  ReplayFrameSource escape(dir, CameraId("c0"), 0, nullptr);
  EXPECT_THAT(escape.Open().message(), HasSubstr("leaves the take folder"));
}

TEST(FrameFilesTest, FolderNamesAreSafeAndPngsRefuseBadFrames) {
  EXPECT_EQ(FrameFolderName(CameraId("sim-0")), "sim-0");
  EXPECT_EQ(FrameFolderName(CameraId("pci-0000:00:14.0-usb-0:1/video0")),
            "pci-0000_00_14.0-usb-0_1_video0");
  EXPECT_EQ(FrameFolderName(CameraId("..")), "camera");
  const std::vector<std::uint8_t> pixels(10, 0);
  EXPECT_FALSE(EncodeFramePng(pixels, {4, 4, PixelFormat::kGrey8, 4}).ok());  // too few bytes
  EXPECT_FALSE(EncodeFramePng(pixels, {2, 2, PixelFormat::kGrey8, 2}, 12).ok());
  EXPECT_TRUE(EncodeFramePng(pixels, {2, 2, PixelFormat::kGrey8, 2}).ok());
}

}  // namespace
}  // namespace mocap::capture
