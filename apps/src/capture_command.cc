#include "capture_command.h"
#include "cli_args.h"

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

#include <fmt/format.h>

#include "camera_sources.h"
#include "mocap/calib/rig.h"
#include "mocap/capture/frame_recorder.h"
#include "mocap/capture/pipeline.h"
#include "mocap/capture/replay_source.h"
#include "mocap/capture/recording.h"
#include "mocap/simulators/calisthenics.h"
#include "mocap/simulators/performer.h"
#include "mocap/simulators/props.h"
#include "mocap/simulators/simulated_camera.h"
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

int Fail(const Status& status) {
  std::cerr << "mocap capture: error: " << status.ToString() << "\n";
  return 1;
}

// The simulated scene the virtual cameras film.
Result<simulators::SceneTrack> SimScene(const CaptureArgs& args) {
  using namespace simulators;
  if (args.scene == "wand") {
    WandOptions wand;
    wand.duration_s = args.duration_s;
    wand.seed = args.seed;
    return MakeWandTrack(wand);
  }
  if (args.scene == "lframe") {
    LFrameOptions lframe;
    lframe.duration_s = args.duration_s;
    return MakeLFrameTrack(lframe);
  }
  RoutineOptions routine_options;
  routine_options.seed = args.seed;
  MOCAP_ASSIGN_OR_RETURN(Routine routine, MakeCalisthenicsRoutine(routine_options));
  MOCAP_ASSIGN_OR_RETURN(Performer performer,
                         MakePerformer(routine.motion.skeleton(), routine.motion.up_axis()));
  return MakePerformerTrack(performer, routine.motion, RigidTransform());
}

std::string StatusLine(const capture::PipelineStats& stats, double elapsed_s,
                       const capture::RecordingWriter& writer) {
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
  line += fmt::format(" | lat {:.2f}/{:.2f} ms | {:.1f} MB", stats.latency_median_us / 1e3,
                      stats.latency_p99_us / 1e3, static_cast<double>(writer.written_bytes()) / 1e6);
  return line;
}

// The rig: a file, the take's own (replay), or the built-in one.
Result<calib::Rig> LoadRig(const CaptureArgs& args, const std::string& replay_dir) {
  if (!args.rig_path.empty()) return calib::ReadRig(args.rig_path);
  if (!replay_dir.empty()) return calib::ReadRig(std::filesystem::path(replay_dir) / "rig.yaml");
  return simulators::MakeVirtualRig();
}

int RunCapture(const CaptureArgs& args) {
  const bool replay = args.source.rfind("replay:", 0) == 0;
  const std::string replay_dir = replay ? args.source.substr(7) : "";
  if (replay && !std::filesystem::is_directory(replay_dir)) {
    return Fail(NotFoundError("--source replay:DIR: no take folder '" + replay_dir + "'"));
  }
  auto loaded_rig = LoadRig(args, replay_dir);
  if (!loaded_rig.ok()) return Fail(loaded_rig.status());
  calib::Rig rig = std::move(loaded_rig).value();
  auto rig_text = calib::FormatRig(rig);
  if (!rig_text.ok()) return Fail(rig_text.status());

  std::vector<std::unique_ptr<capture::FrameSource>> cameras;
  const bool hardware = IsHardware(args.source);
  HardwareCameras hw;
  if (hardware) {
    HardwareOptions hw_options;
    hw_options.source = args.source;
    hw_options.gain = args.gain;
    hw_options.ps3eye_format = args.ps3eye_format;
    auto made = MakeHardwareCameras(rig, hw_options);
    if (!made.ok()) return Fail(made.status());
    hw = std::move(made).value();
    for (const std::string& warning : hw.warnings) std::cerr << "mocap capture: warning: " << warning << "\n";
    cameras = std::move(hw.sources);
  } else if (replay) {
    auto listed = capture::ListReplayCameras(replay_dir);
    if (!listed.ok()) return Fail(listed.status());
    for (const CameraId& id : listed.value()) {
      if (rig.Find(id) == nullptr) {
        return Fail(InvalidArgumentError("camera " + id.str() + " of " + replay_dir +
                                         " is not in the rig"));
      }
    }
    // Session order is the rig's, as when the take was captured.
    std::vector<CameraId> ids;
    for (const auto& camera : rig.cameras) {
      if (std::find(listed.value().begin(), listed.value().end(), camera.id) != listed.value().end()) {
        ids.push_back(camera.id);
      }
    }
    auto epoch = std::make_shared<capture::SharedEpoch>();
    for (std::size_t c = 0; c < ids.size(); ++c) {
      cameras.push_back(std::make_unique<capture::ReplayFrameSource>(
          replay_dir, ids[c], static_cast<int>(c), epoch,
          args.fast ? capture::ReplayPacing::kAsFastAsPossible : capture::ReplayPacing::kRealTime));
    }
    // The rig's cameras in the order the take has them.
    calib::Rig ordered = rig;
    ordered.cameras.clear();
    for (const CameraId& id : ids) ordered.cameras.push_back(*rig.Find(id));
    rig = std::move(ordered);
  } else {
    auto track = SimScene(args);
    if (!track.ok()) return Fail(track.status());
    simulators::SimulationOptions sim;
    sim.timing.frame_rate_hz = args.fps;
    sim.timing.sync = args.sync == "free" ? simulators::SyncMode::kFreeRunning
                                          : simulators::SyncMode::kHardwareTrigger;
    sim.timing.drop_probability = args.drop_probability;
    sim.timing.seed = args.seed;
    sim.render.seed = args.seed;
    sim.duration_s = std::min(args.duration_s, track.value().duration_s());
    auto take = simulators::SimulatedFrameSource::Create(rig, std::move(track).value(), sim);
    if (!take.ok()) return Fail(take.status());
    std::shared_ptr<const simulators::SimulatedFrameSource> shared_take(std::move(take).value());
    auto sim_cameras = simulators::MakeSimulatedCameras(
        shared_take, args.fast ? simulators::Pacing::kAsFastAsPossible : simulators::Pacing::kRealTime);
    if (!sim_cameras.ok()) return Fail(sim_cameras.status());
    for (auto& camera : sim_cameras.value()) cameras.push_back(std::move(camera));
  }

  capture::SessionInfo session;
  for (const auto& camera : rig.cameras) {
    capture::RecordedCamera recorded;
    recorded.id = camera.id;
    recorded.format = {camera.model.width_px(), camera.model.height_px(),
                       capture::PixelFormat::kGrey8, camera.model.width_px()};
    session.cameras.push_back(recorded);
  }
  session.nominal_rate_hz = args.fps;
  session.sync = args.sync == "free" ? capture::SyncMode::kFreeRunning
                                     : capture::SyncMode::kHardwareTrigger;
  session.start = HostClock::now();
  session.rig_snapshot = rig_text.value();
  auto writer = capture::RecordingWriter::Create(args.out, session);
  if (!writer.ok()) return Fail(writer.status());
  capture::RecordingWriter& recording = *writer.value();

  std::unique_ptr<capture::FrameRecorder> frames;
  if (args.frames) {
    std::vector<CameraId> ids;
    std::size_t max_bytes = 0;
    for (const auto& camera : rig.cameras) {
      ids.push_back(camera.id);
      max_bytes = std::max(max_bytes, static_cast<std::size_t>(camera.model.width_px()) *
                                          static_cast<std::size_t>(camera.model.height_px()) * 2);
    }
    // Live: frames the encoder cannot keep up with are left out; --fast
    // sources wait for it instead, so every frame is kept.
    auto recorder = capture::FrameRecorder::Create(args.out, ids, max_bytes, 32, args.fast);
    if (!recorder.ok()) return Fail(recorder.status());
    frames = std::move(recorder).value();
  }

  capture::PipelineOptions options;
  options.sync.frame_rate_hz = args.fps;
  options.sync.set_timeout_s = args.set_timeout_ms * 1e-3;
  options.simulated_time = args.fast;
  if (frames) {
    capture::FrameRecorder* recorder = frames.get();
    const HostTime zero = session.start;
    options.frame_tap = [recorder, zero](const capture::Frame& frame,
                                         const capture::FrameDetections& detections) {
      recorder->Offer(frame, zero, static_cast<int>(detections.blobs.size()));
    };
  }
  options.sync.mode = args.sync == "free" ? capture::SyncMode::kFreeRunning
                                          : capture::SyncMode::kHardwareTrigger;
  if (hardware) {
    // A camera that is missing or fails is recorded and the take goes on.
    options.continue_without_failed_cameras = true;
    options.exposure_us = args.exposure_us;
    for (const auto& camera : rig.cameras) {
      options.camera_formats.push_back(
          {camera.model.width_px(), camera.model.height_px(), capture::PixelFormat::kGrey8, 0});
    }
  }
  std::vector<std::vector<std::string>> warnings;  // per camera, the driver's
  // What cameras.json says of each camera, filled in as the take goes.
  auto report = [&](const capture::PipelineStats* stats) {
    std::vector<CameraReportEntry> entries;
    for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
      CameraReportEntry entry;
      entry.id = rig.cameras[c].id.str();
      entry.kind = hardware ? hw.cameras[c].kind : replay ? "replay" : "sim";
      entry.device = hardware ? hw.cameras[c].device : "";
      if (stats != nullptr && c < stats->cameras.size()) {
        entry.stats = stats->cameras[c];
        if (c < stats->sync.cameras.size()) {
          const capture::CameraSyncStats& sync = stats->sync.cameras[c];
          // Gaps in the counter: frames lost on the bus, in the driver, or
          // dropped by the pipeline (queue_drops, a part of these).
          entry.dropped = sync.dropped;
          entry.rejected = sync.late + sync.held_out + sync.displaced;
          entry.sync = sync;
        }
      }
      if (c < warnings.size()) entry.warnings = warnings[c];
      entries.push_back(std::move(entry));
    }
    const Status written = WriteCameraReport(args.out, entries);
    if (!written.ok()) std::cerr << "mocap capture: error: " << written.ToString() << "\n";
  };
  // The sink runs on the pipeline's set thread only.
  auto pipeline = capture::CapturePipeline::Create(
      std::move(cameras), options,
      [&recording](const capture::FrameSet& set) { return recording.Append(set); });
  if (!pipeline.ok()) {
    (void)recording.Close();
    report(nullptr);
    return Fail(pipeline.status());
  }
  if (hardware) {
    // The sources live as long as the pipeline: read what their drivers
    // adjusted now.
    for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
      warnings.push_back(DriverWarnings(hw.cameras[c]));
      for (const std::string& warning : warnings.back()) {
        std::cerr << "mocap capture: warning: " << warning << "\n";
      }
    }
  }

  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  const bool tty = isatty(STDERR_FILENO) != 0;
  const auto started = std::chrono::steady_clock::now();
  if (Status s = (*pipeline)->Start(); !s.ok()) {
    const capture::PipelineStats failed = (*pipeline)->Stats();
    (void)recording.Close();
    report(&failed);
    return Fail(s);
  }
  {
    const capture::PipelineStats at_start = (*pipeline)->Stats();
    int failed = 0;
    for (std::size_t c = 0; c < at_start.cameras.size(); ++c) {
      if (!at_start.cameras[c].failed_at_start) continue;
      ++failed;
      std::cerr << "mocap capture: camera " << rig.cameras[c].id << " failed at start: "
                << at_start.cameras[c].error << "\n";
    }
    if (failed > 0) {
      std::cerr << fmt::format("mocap capture: the take goes on with {} of {} cameras\n",
                               at_start.cameras.size() - static_cast<std::size_t>(failed),
                               at_start.cameras.size());
    }
  }
  std::cerr << fmt::format("capturing {} cameras at {:g} fps ({} sync, {}) into {}; Ctrl-C stops\n",
                           rig.cameras.size(), args.fps, args.sync,
                           args.fast ? "as fast as possible" : "real time", args.out);
  auto last_status = started;
  while (!g_interrupted.load() && !(*pipeline)->finished()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const auto now = std::chrono::steady_clock::now();
    // Real cameras stream until told to stop: --duration of wall time.
    if (hardware && now - started >= std::chrono::duration<double>(args.duration_s)) break;
    // A take of a fixed length in frames (QTM's capture period in frames).
    if (args.max_sets > 0 && (*pipeline)->Stats().sets >= args.max_sets) break;
    if (!args.quiet && now - last_status >= std::chrono::milliseconds(tty ? 250 : 1000)) {
      last_status = now;
      const double elapsed_s = std::chrono::duration<double>(now - started).count();
      std::cerr << (tty ? "\r" : "") << StatusLine((*pipeline)->Stats(), elapsed_s, recording)
                << (tty ? "" : "\n") << std::flush;
    }
  }
  (*pipeline)->Stop();
  const capture::PipelineStats stats = (*pipeline)->Stats();
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (!args.quiet) std::cerr << (tty ? "\r" : "") << StatusLine(stats, elapsed_s, recording) << "\n";
  const Status closed = recording.Close();
  if (frames) {
    const Status frames_closed = frames->Close();
    std::cerr << fmt::format("mocap capture: {} raw frames recorded, {} left out (encoder behind), "
                             "{} could not be written\n",
                             frames->written(), frames->skipped(), frames->failed());
    if (!frames_closed.ok()) std::cerr << "mocap capture: error: " << frames_closed.ToString() << "\n";
  }
  report(&stats);
  for (std::size_t c = 0; c < stats.cameras.size(); ++c) {
    if (!stats.cameras[c].error.empty() && !stats.cameras[c].failed_at_start) {
      std::cerr << "mocap capture: camera " << rig.cameras[c].id << ": " << stats.cameras[c].error
                << "\n";
    }
  }
  if (stats.sink_errors > 0) {
    std::cerr << "mocap capture: " << stats.sink_errors
              << " frame sets could not be recorded: " << stats.sink_error << "\n";
  }
  if (!closed.ok()) return Fail(closed);
  std::cout << fmt::format("recorded {} frame sets ({} partial) from {} cameras in {:.1f} s to {}{}\n",
                           recording.written_sets(), stats.sync.partial_sets, rig.cameras.size(),
                           elapsed_s, args.out, g_interrupted.load() ? " (interrupted)" : "");
  return stats.sink_errors > 0 ? 1 : 0;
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
  cmd->add_option("--fps", args->fps, "frame rate, Hz")->check(CLI::Range(1.0, 1000.0))->capture_default_str();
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
  cmd->add_flag("--fast", args->fast, "simulator: deliver frames as fast as possible, not in real time");
  cmd->add_flag("--quiet", args->quiet, "no live status line");
  cmd->add_option("--seed", args->seed, "simulator random seed")->capture_default_str();
  cmd->add_option("--out", args->out, "take folder to create (must not exist or be empty)")->required();
  cmd->callback([args, exit_code, rig, default_rig] {
    const bool replay = args->source.rfind("replay:", 0) == 0;  // has its own rig.yaml
    if (IsHardware(args->source) && (args->fast || args->drop_probability > 0.0)) {
      std::cerr << "mocap capture: error: --fast and --drop-prob are for the simulator, not --source "
                << args->source << "\n";
      *exit_code = 2;
      return;
    }
    if (IsHardware(args->source) && rig->count() == 0) {
      std::cerr << "mocap capture: error: --source " << args->source
                << " needs --rig RIG.yaml naming the cameras by id (`mocap cameras rig` makes "
                   "one)\n";
      *exit_code = 2;
      return;
    }
    if (rig->count() == 0 && default_rig->count() == 0 && !replay) {
      std::cerr << "mocap capture: error: give --rig RIG.yaml or --default-rig\n";
      *exit_code = 2;
      return;
    }
    *exit_code = RunCapture(*args);
  });
}

}  // namespace mocap::apps
