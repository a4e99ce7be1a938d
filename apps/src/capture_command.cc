#include "capture_command.h"

#include <iostream>
#include <memory>
#include <string>

#include "capture_run.h"
#include "cli_args.h"
#include "cli_output.h"

namespace mocap::apps {
namespace {

// Options for real cameras and for the simulator's pace.
void AddDeviceOptions(CLI::App* cmd, CaptureArgs* args) {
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
}

// What the options cannot say alone; kExitOk when the command line is whole.
int CheckCommandLine(const CaptureArgs& args, bool has_rig, bool has_default_rig) {
  const bool replay = args.source.rfind("replay:", 0) == 0;  // has its own rig.yaml
  if (IsHardware(args.source) && (args.fast || args.drop_probability > 0.0)) {
    std::cerr << "mocap capture: error: --fast and --drop-prob are for the simulator, not --source "
              << args.source << "\n";
    return kExitUsage;
  }
  if (IsHardware(args.source) && !has_rig) {
    std::cerr << "mocap capture: error: --source " << args.source
              << " needs --rig RIG.yaml naming the cameras by id (`mocap cameras rig` makes "
                 "one)\n";
    return kExitUsage;
  }
  if (!has_rig && !has_default_rig && !replay) {
    std::cerr << "mocap capture: error: give --rig RIG.yaml or --default-rig\n";
    return kExitUsage;
  }
  return kExitOk;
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
      ->check(CheckSource)
      ->capture_default_str();
  cmd->add_flag("--frames", args->frames,
                "also record the raw frames (PNG; frames the encoder cannot keep up with are "
                "left out and counted)");
  cmd->add_option("--scene", args->scene,
                  "simulated scene: wand, lframe, props (three drones), props-twins (and a "
                  "near-identical pair) or performer")
      ->check(CLI::IsMember({"wand", "lframe", "props", "props-twins", "performer"}))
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
  AddDeviceOptions(cmd, args.get());
  cmd->add_flag("--quiet", args->quiet, "no live status line");
  cmd->add_option("--seed", args->seed, "simulator random seed")->capture_default_str();
  cmd->add_option("--out", args->out, "take folder to create (must not exist or be empty)")
      ->required();
  cmd->callback([args, exit_code, rig, default_rig] {
    *exit_code = CheckCommandLine(*args, rig->count() != 0, default_rig->count() != 0);
    if (*exit_code == kExitOk) *exit_code = RunCapture(*args);
  });
}

}  // namespace mocap::apps
