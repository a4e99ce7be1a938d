#include "simulate_options.h"

#include <fmt/format.h>

#include "cli_args.h"
#include "mocap/core/text.h"

namespace mocap::apps {
namespace {

void AddRigOptions(CLI::App* cmd, SimulateArgs* args, SimulateOptionHandles* handles) {
  handles->rig =
      cmd->add_option("--rig", args->rig_path, "rig file (YAML, as calibration writes it)")
          ->check(InputFile());
  handles->default_rig =
      cmd->add_flag("--default-rig", args->default_rig,
                    "use the built-in rig: cameras on a 4.5 m circle, 2.8 m high, around a "
                    "4 x 4 x 2.5 m volume");
  handles->rig->excludes(handles->default_rig);
  cmd->add_option("--cameras", args->cameras, "cameras of the built-in rig")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option(
         "--resolution", args->resolution,
         "image size of the built-in rig's cameras, pixels (1280x1024, 640x480, 320x240, ...)")
      ->capture_default_str();
}

void AddSceneOptions(CLI::App* cmd, SimulateArgs* args) {
  cmd->add_option("--scene", args->scene,
                  "what is filmed: wand, marker (one waved marker, for `calibrate points`), "
                  "lframe, props (three drones flying, for rigid-body tracking), props-twins "
                  "(the drones and two near-identical ones) or performer")
      ->required()
      ->check(CLI::IsMember({"wand", "marker", "lframe", "props", "props-twins", "performer"}));
  auto* motion = cmd->add_option("--motion", args->motion_path,
                                 "performer: drive it with this motion (.htr, .bvh, .amc with "
                                 "--skeleton); it is stood upright and centred in the volume")
                     ->check(InputFile());
  AddMotionInputOptions(cmd, &args->motion_input);
  auto* routine = cmd->add_option("--routine", args->routine,
                                  "performer: built-in routine (default: calisthenics, with "
                                  "exact exercise labels)")
                      ->check(CLI::IsMember({"calisthenics"}));
  motion->excludes(routine);
  cmd->add_option("--height", args->height_m, "performer height for the routine, metres")
      ->check(CLI::Range(1.0, 2.3))
      ->capture_default_str();
  cmd->add_option(
         "--seconds", args->seconds,
         "seconds to film (default: wand and marker 20, lframe 1, performer the whole motion)")
      ->check(CLI::PositiveNumber);
}

void AddTimingOptions(CLI::App* cmd, SimulateArgs* args) {
  cmd->add_option("--fps", args->fps, "camera frame rate, Hz")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  cmd->add_option("--exposure-us", args->exposure_us, "exposure time, microseconds")
      ->check(CLI::Range(10.0, 100000.0))
      ->capture_default_str();
  cmd->add_option("--sync", args->sync,
                  "hardware: all cameras triggered together; free: each camera free-running at "
                  "its own phase and slightly different rate")
      ->check(CLI::IsMember({"hardware", "free"}))
      ->capture_default_str();
  cmd->add_option("--drop-prob", args->drop_probability,
                  "probability that a frame is dropped (per frame, independent)")
      ->check(CLI::Range(0.0, 0.9))
      ->capture_default_str();
  cmd->add_option("--jitter-ms", args->jitter_ms,
                  "standard deviation of the delivery latency, milliseconds")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
}

void AddRenderOptions(CLI::App* cmd, SimulateArgs* args) {
  cmd->add_option("--noise", args->noise,
                  "sensor noise: none, low, default, high, or a read noise in DN (8-bit scale)")
      ->capture_default_str();
  cmd->add_option("--reflections", args->reflections,
                  "static reflections (bright spots that do not move) per camera")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
  cmd->add_flag("--no-strobes", args->no_strobes,
                "do not show other cameras' IR strobes in the images");
  cmd->add_option("--bits", args->bits, "pixel depth: 8 (GREY), 10 (Y10) or 16 (Y16)")
      ->check(CLI::IsMember({8, 10, 16}))
      ->capture_default_str();
  cmd->add_option("--blur-samples", args->blur_samples,
                  "instants sampled across the exposure for motion blur (1 = none)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "random seed (noise, clocks, drops, routine, wand path)")
      ->capture_default_str();
}

// A range check with a message that says what the value means.
CLI::Validator InRange(const char* what, double lo, double hi) {
  return CLI::Validator(
      [what, lo, hi](std::string& text) -> std::string {
        double v = 0.0;
        if (!text::ParseDouble(text, &v) || !(v >= lo && v <= hi)) {
          return fmt::format("{} must be between {:g} and {:g}, got '{}'", what, lo, hi, text);
        }
        return "";
      },
      fmt::format("{:g}-{:g}", lo, hi));
}

void AddOutputOptions(CLI::App* cmd, SimulateArgs* args, SimulateOptionHandles* handles) {
  cmd->add_option("--out", args->out, "take folder to create (must not exist or be empty)")
      ->required();
  handles->frames =
      cmd->add_flag("--frames,!--no-frames", args->frames,
                    "write the rendered frames as PNG (default; about 0.4 MB per 1280x1024 "
                    "frame at the default noise, so takes over 4 GB need an explicit "
                    "--frames), or only timing and 2-D truth");
  cmd->add_option("--threads", args->threads, "rendering threads (default: all cores)")
      ->check(CLI::Range(0, 256));
  auto* detections = cmd->add_flag(
      "--detections", args->detections,
      "also write detections.csv: simulated marker detections (each visible marker's true centre "
      "plus noise) in the 2-D detection CSV (as `mocap calibrate wand --detections` reads)");
  cmd->add_option("--detection-noise-px", args->detection_noise_px,
                  "with --detections: standard deviation of the detection noise per axis, pixels")
      ->check(InRange("the detection noise (pixels)", 0.0, 10.0))
      ->needs(detections)
      ->capture_default_str();
  cmd->add_option("--outlier-fraction", args->outlier_fraction,
                  "with --detections: share of detections that are outliers (half moved 3-30 px, "
                  "half replaced by a spurious blob anywhere in the image)")
      ->check(InRange("the outlier fraction (a share of the detections)", 0.0, 1.0))
      ->needs(detections)
      ->capture_default_str();
}

}  // namespace

SimulateOptionHandles AddSimulateOptions(CLI::App* cmd, SimulateArgs* args) {
  SimulateOptionHandles handles;
  AddRigOptions(cmd, args, &handles);
  AddSceneOptions(cmd, args);
  AddTimingOptions(cmd, args);
  AddRenderOptions(cmd, args);
  AddOutputOptions(cmd, args, &handles);
  return handles;
}

}  // namespace mocap::apps
