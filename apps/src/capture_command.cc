#include "capture_command.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/calib/rig.h"
#include "mocap/capture/camera_factory.h"
#include "mocap/capture/capture_session.h"
#include "mocap/capture/replay_source.h"
#include "mocap/simulators/simulated_capture.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::apps {
namespace {

std::atomic<bool> g_interrupted{false};
extern "C" void OnInterrupt(int) { g_interrupted.store(true); }

struct CaptureArgs {
  std::string rig_path;
  bool default_rig = false;
  std::string source = "sim";
  std::string scene = "performer";
  double duration_s = 10.0;
  std::int64_t max_sets = 0;  // 0: --duration alone ends the take
  double fps = 120.0;
  std::string sync = "hardware";
  double drop_probability = 0.0;
  double set_timeout_ms = 5.0;
  bool fast = false;
  bool quiet = false;
  bool frames = false;
  std::uint32_t seed = 1;
  std::string out;
  // Real cameras.
  double exposure_us = 0.0;
  int gain = -1;
  std::string ps3eye_format = "raw";
};

bool IsHardware(const std::string& source) {
  return source == "v4l2" || source == "ps3eye" || source == "auto";
}

constexpr std::string_view kCommand = "mocap capture";

void Warn(const std::string& warning) { std::cerr << kCommand << ": warning: " << warning << "\n"; }

std::string StatusLine(const capture::CaptureSessionStats& session, double elapsed_s) {
  const capture::PipelineStats& stats = session.pipeline;
  std::string line = fmt::format("{:6.1f} s | sets {} (partial {}) |", elapsed_s, stats.sets,
                                 stats.sync.partial_sets);
  for (std::size_t c = 0; c < stats.cameras.size(); ++c) {
    const auto& camera = stats.cameras[c];
    const double fps = elapsed_s > 0 ? static_cast<double>(camera.frames) / elapsed_s : 0.0;
    std::int64_t dropped = camera.queue_drops;
    double skew_ms = 0.0;
    if (c < stats.sync.cameras.size()) {
      dropped += stats.sync.cameras[c].dropped;
      skew_ms = stats.sync.cameras[c].max_abs_skew_s * 1e3;
    }
    line += fmt::format(" c{} {:.0f}fps {:.1f}mk d{} s{:.2f}ms{}", c, fps, camera.blobs_per_frame,
                        dropped, skew_ms, camera.error.empty() ? "" : " ERR");
  }
  line +=
      fmt::format(" | lat {:.2f}/{:.2f} ms | {:.1f} MB", stats.latency_median_us / 1e3,
                  stats.latency_p99_us / 1e3, static_cast<double>(session.bytes_recorded) / 1e6);
  return line;
}

// The rig: a file, the take's own (replay), or the built-in one.
Result<calib::Rig> LoadRig(const CaptureArgs& args, const std::string& replay_dir) {
  if (!args.rig_path.empty()) return calib::ReadRig(args.rig_path);
  if (!replay_dir.empty()) return calib::ReadRig(std::filesystem::path(replay_dir) / "rig.yaml");
  return simulators::MakeVirtualRig();
}

using Cameras = std::vector<std::unique_ptr<capture::FrameSource>>;

// The rig's cameras on their drivers; one that cannot be driven fails at
// open with the reason, so the session keeps the rig's order and records it.
Result<Cameras> RealCameras(const CaptureArgs& args, const calib::Rig& rig) {
  MOCAP_ASSIGN_OR_RETURN(const capture::DiscoveryResult found, capture::DiscoverCameras());
  for (const std::string& warning : found.warnings) Warn(warning);
  capture::CameraOpenOptions options;
  options.kind = args.source == "v4l2"     ? capture::CameraKind::kV4l2
                 : args.source == "ps3eye" ? capture::CameraKind::kPs3Eye
                                           : capture::CameraKind::kAuto;
  options.gain = args.gain;
  options.ps3eye_yuyv = args.ps3eye_format == "yuyv";
  Cameras cameras;
  for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
    const CameraId& id = rig.cameras[c].id;
    auto camera = capture::OpenCamera(id, static_cast<int>(c), options, found);
    cameras.push_back(camera.ok() ? std::move(camera).value()
                                  : capture::MakeUnavailableCamera(id, camera.status()));
  }
  return cameras;
}

// The cameras --source names, in session order; a replay's rig keeps only
// the take's cameras, in the order the take has them.
Result<Cameras> MakeCameras(const CaptureArgs& args, const std::string& replay_dir,
                            calib::Rig& rig) {
  if (IsHardware(args.source)) return RealCameras(args, rig);
  if (!replay_dir.empty()) {
    std::vector<CameraId> rig_ids;
    for (const auto& camera : rig.cameras) rig_ids.push_back(camera.id);
    MOCAP_ASSIGN_OR_RETURN(const std::vector<CameraId> ids,
                           capture::OrderReplayCameras(replay_dir, rig_ids));
    calib::Rig ordered = rig;
    ordered.cameras.clear();
    for (const CameraId& id : ids) ordered.cameras.push_back(*rig.Find(id));
    rig = std::move(ordered);
    return capture::MakeReplayCameras(
        replay_dir, ids,
        args.fast ? capture::ReplayPacing::kAsFastAsPossible : capture::ReplayPacing::kRealTime);
  }
  simulators::SimulatedCaptureOptions sim;
  sim.scene = args.scene == "wand"     ? simulators::StandardScene::kWand
              : args.scene == "lframe" ? simulators::StandardScene::kLFrame
                                       : simulators::StandardScene::kPerformer;
  sim.duration_s = args.duration_s;
  sim.frame_rate_hz = args.fps;
  sim.sync =
      args.sync == "free" ? capture::SyncMode::kFreeRunning : capture::SyncMode::kHardwareTrigger;
  sim.drop_probability = args.drop_probability;
  sim.seed = args.seed;
  sim.real_time = !args.fast;
  return simulators::MakeSimulatedCaptureCameras(rig, sim);
}

capture::CaptureSessionConfig SessionConfig(const CaptureArgs& args, const calib::Rig& rig,
                                            std::string rig_text) {
  capture::CaptureSessionConfig config;
  config.take_dir = args.out;
  for (const auto& camera : rig.cameras) {
    capture::RecordedCamera recorded;
    recorded.id = camera.id;
    recorded.format = {camera.model.width_px(), camera.model.height_px(),
                       capture::PixelFormat::kGrey8, camera.model.width_px()};
    config.session.cameras.push_back(recorded);
  }
  config.session.nominal_rate_hz = args.fps;
  config.session.sync =
      args.sync == "free" ? capture::SyncMode::kFreeRunning : capture::SyncMode::kHardwareTrigger;
  config.session.rig_snapshot = std::move(rig_text);
  config.set_timeout_s = args.set_timeout_ms * 1e-3;
  config.simulated_time = args.fast;
  config.record_frames = args.frames;
  config.real_cameras = IsHardware(args.source);
  config.exposure_us = args.exposure_us;
  return config;
}

// What the session says once stopped; the exit status.
int Report(const capture::CaptureSession& session, const CaptureArgs& args, const Status& closed,
           double elapsed_s, const calib::Rig& rig) {
  const capture::CaptureSessionStats stats = session.Statistics();
  if (!args.quiet)
    std::cerr << (isatty(STDERR_FILENO) != 0 ? "\r" : "") << StatusLine(stats, elapsed_s) << "\n";
  if (args.frames) {
    std::cerr << fmt::format(
        "{}: {} raw frames recorded, {} left out (encoder behind), {} could not be written\n",
        kCommand, stats.frames_written, stats.frames_skipped, stats.frames_failed);
    if (!stats.frames_error.empty())
      std::cerr << kCommand << ": error: " << stats.frames_error << "\n";
  }
  for (const std::string& note : session.notes()) Warn(note);
  const capture::PipelineStats& pipeline = stats.pipeline;
  for (std::size_t c = 0; c < pipeline.cameras.size(); ++c) {
    if (!pipeline.cameras[c].error.empty() && !pipeline.cameras[c].failed_at_start) {
      std::cerr << kCommand << ": camera " << rig.cameras[c].id << ": " << pipeline.cameras[c].error
                << "\n";
    }
  }
  if (pipeline.sink_errors > 0) {
    std::cerr << fmt::format("{}: {} frame sets could not be recorded: {}\n", kCommand,
                             pipeline.sink_errors, pipeline.sink_error);
  }
  if (!closed.ok()) return Fail(kCommand, closed);
  std::cout << fmt::format(
      "recorded {} frame sets ({} partial) from {} cameras in {:.1f} s to {}{}\n",
      stats.sets_recorded, pipeline.sync.partial_sets, rig.cameras.size(), elapsed_s, args.out,
      g_interrupted.load() ? " (interrupted)" : "");
  return pipeline.sink_errors > 0 ? kExitError : kExitOk;
}

void ReportFailedCameras(const capture::PipelineStats& at_start, const calib::Rig& rig) {
  int failed = 0;
  for (std::size_t c = 0; c < at_start.cameras.size(); ++c) {
    if (!at_start.cameras[c].failed_at_start) continue;
    ++failed;
    std::cerr << kCommand << ": camera " << rig.cameras[c].id
              << " failed at start: " << at_start.cameras[c].error << "\n";
  }
  if (failed > 0) {
    std::cerr << fmt::format("{}: the take goes on with {} of {} cameras\n", kCommand,
                             at_start.cameras.size() - static_cast<std::size_t>(failed),
                             at_start.cameras.size());
  }
}

int RunCapture(const CaptureArgs& args) {
  const bool replay = args.source.rfind("replay:", 0) == 0;
  const std::string replay_dir = replay ? args.source.substr(7) : "";
  if (replay && !std::filesystem::is_directory(replay_dir)) {
    return Fail(kCommand,
                NotFoundError("--source replay:DIR: no take folder '" + replay_dir + "'"));
  }
  auto rig = LoadRig(args, replay_dir);
  if (!rig.ok()) return Fail(kCommand, rig.status());
  auto rig_text = calib::FormatRig(*rig);
  if (!rig_text.ok()) return Fail(kCommand, rig_text.status());
  auto cameras = MakeCameras(args, replay_dir, *rig);
  if (!cameras.ok()) return Fail(kCommand, cameras.status());

  capture::CaptureSession session(std::move(cameras).value());
  const Status configured =
      session.Configure(SessionConfig(args, *rig, std::move(rig_text).value()));
  for (const auto& warnings : session.camera_warnings()) {
    for (const std::string& warning : warnings) Warn(warning);
  }
  if (!configured.ok()) return Fail(kCommand, configured);
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  const auto started = std::chrono::steady_clock::now();
  if (Status s = session.Start(); !s.ok()) return Fail(kCommand, s);
  ReportFailedCameras(session.Statistics().pipeline, *rig);
  std::cerr << fmt::format("capturing {} cameras at {:g} fps ({} sync, {}) into {}; Ctrl-C stops\n",
                           rig->cameras.size(), args.fps, args.sync,
                           args.fast ? "as fast as possible" : "real time", args.out);
  const bool tty = isatty(STDERR_FILENO) != 0;
  auto last_status = started;
  while (!g_interrupted.load() && !session.Wait(std::chrono::milliseconds(20))) {
    const auto now = std::chrono::steady_clock::now();
    // Real cameras stream until told to stop: --duration of wall time.
    if (IsHardware(args.source) && now - started >= std::chrono::duration<double>(args.duration_s))
      break;
    // A take of a fixed length in frames (QTM's capture period in frames).
    if (args.max_sets > 0 && session.Statistics().pipeline.sets >= args.max_sets) break;
    if (!args.quiet && now - last_status >= std::chrono::milliseconds(tty ? 250 : 1000)) {
      last_status = now;
      const double elapsed_s = std::chrono::duration<double>(now - started).count();
      std::cerr << (tty ? "\r" : "") << StatusLine(session.Statistics(), elapsed_s)
                << (tty ? "" : "\n") << std::flush;
    }
  }
  const Status closed = session.Stop();
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return Report(session, args, closed, elapsed_s, *rig);
}

}  // namespace

void AddCaptureCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<CaptureArgs>();
  CLI::App* cmd = app.add_subcommand(
      "capture",
      "Run a capture session: every camera's frames through marker detection and frame-set "
      "synchronisation, the 2-D detections recorded to a take folder (session.txt, rig.yaml, "
      "detections.bin). Ctrl-C stops cleanly with everything flushed.");
  auto* rig = cmd->add_option("--rig", args->rig_path,
                              "rig file (YAML); a replay uses the take's rig.yaml by default")
                  ->check(InputFile());
  auto* default_rig =
      cmd->add_flag("--default-rig", args->default_rig, "the built-in six-camera rig");
  rig->excludes(default_rig);
  cmd->add_option("--source", args->source,
                  "where frames come from: sim (the simulator filming --scene), replay:DIR "
                  "(the frames of a take folder: mocap simulate's, or mocap capture --frames'), "
                  "or real cameras named by the rig's camera ids: v4l2, ps3eye, or auto (each "
                  "camera by the kind its id names)")
      ->check([](const std::string& value) {
        return value == "sim" || IsHardware(value) ||
                       (value.rfind("replay:", 0) == 0 && value.size() > 7)
                   ? std::string()
                   : std::string("expected sim, replay:DIR, v4l2, ps3eye or auto");
      })
      ->capture_default_str();
  cmd->add_flag("--frames", args->frames,
                "also record the raw frames (PNG; frames the encoder cannot keep up with are "
                "left out and counted)");
  cmd->add_option("--scene", args->scene, "simulated scene: wand, lframe or performer")
      ->check(CLI::IsMember({"wand", "lframe", "performer"}))
      ->capture_default_str();
  cmd->add_option("--duration", args->duration_s, "seconds to capture")
      ->check(CLI::Range(0.01, 86400.0))
      ->capture_default_str();
  cmd->add_option("--sets", args->max_sets,
                  "stop once this many frame sets are recorded (a take's length in frames; "
                  "--duration still ends it first)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--fps", args->fps, "frame rate, Hz")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  cmd->add_option("--sync", args->sync, "hardware (triggered) or free (free-running cameras)")
      ->check(CLI::IsMember({"hardware", "free"}))
      ->capture_default_str();
  cmd->add_option("--drop-prob", args->drop_probability, "simulated frame drop probability")
      ->check(CLI::Range(0.0, 0.9))
      ->capture_default_str();
  cmd->add_option("--set-timeout-ms", args->set_timeout_ms,
                  "how long a frame set waits for a late camera past its expected arrival, ms "
                  "(frames later than that are rejected and counted)")
      ->check(CLI::Range(0.1, 2000.0))
      ->capture_default_str();
  cmd->add_option("--exposure-us", args->exposure_us,
                  "real cameras: manual exposure in microseconds (0: the camera's own)")
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_option("--gain", args->gain,
                  "real cameras: sensor gain (V4L2: device units; PS3 Eye: 0-63); -1 leaves it")
      ->check(CLI::Range(-1, 100000));
  cmd->add_option("--ps3eye-format", args->ps3eye_format,
                  "PS3 Eye output: raw (Bayer, half the USB bandwidth) or yuyv")
      ->check(CLI::IsMember({"raw", "yuyv"}))
      ->capture_default_str();
  cmd->add_flag("--fast", args->fast,
                "simulator: deliver frames as fast as possible, not in real time");
  cmd->add_flag("--quiet", args->quiet, "no live status line");
  cmd->add_option("--seed", args->seed, "simulator random seed")->capture_default_str();
  cmd->add_option("--out", args->out, "take folder to create (must not exist or be empty)")
      ->required();
  cmd->callback([args, exit_code, rig, default_rig] {
    const bool replay = args->source.rfind("replay:", 0) == 0;  // has its own rig.yaml
    if (IsHardware(args->source) && (args->fast || args->drop_probability > 0.0)) {
      std::cerr
          << "mocap capture: error: --fast and --drop-prob are for the simulator, not --source "
          << args->source << "\n";
      *exit_code = kExitUsage;
      return;
    }
    if (IsHardware(args->source) && rig->count() == 0) {
      std::cerr << "mocap capture: error: --source " << args->source
                << " needs --rig RIG.yaml naming the cameras by id (`mocap cameras rig` makes "
                   "one)\n";
      *exit_code = kExitUsage;
      return;
    }
    if (rig->count() == 0 && default_rig->count() == 0 && !replay) {
      std::cerr << "mocap capture: error: give --rig RIG.yaml or --default-rig\n";
      *exit_code = kExitUsage;
      return;
    }
    *exit_code = RunCapture(*args);
  });
}

}  // namespace mocap::apps
