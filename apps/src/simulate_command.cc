#include "simulate_command.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <system_error>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/calib/rig.h"
#include "mocap/core/text.h"
#include "mocap/simulators/calisthenics.h"
#include "mocap/simulators/frame_source.h"
#include "mocap/simulators/performer.h"
#include "mocap/simulators/props.h"
#include "mocap/simulators/take_writer.h"
#include "mocap/simulators/virtual_rig.h"
#include "motion_input.h"
#include "performer_marker_set.h"

namespace mocap::apps {
namespace {

using namespace mocap::simulators;
namespace fs = std::filesystem;

struct SimulateArgs {
  std::string rig_path;
  bool default_rig = false;
  int cameras = 6;
  std::string resolution = "1280x1024";
  std::string scene;
  std::string motion_path;
  MotionInputOptions motion_input;
  std::string routine;
  double height_m = 1.75;
  double seconds = 0.0;  // 0 = the scene's default length
  double fps = 120.0;
  double exposure_us = 500.0;
  std::string sync = "hardware";
  double drop_probability = 0.0;
  double jitter_ms = 0.5;
  std::string noise = "default";
  int reflections = 0;
  bool no_strobes = false;
  int bits = 8;
  int blur_samples = 4;
  std::uint32_t seed = 1;
  std::string out;
  bool frames = true;
  bool frames_explicit = false;  // --frames given: the size check only warns
  int threads = 0;
  bool detections = false;
  double detection_noise_px = 0.1;
  double outlier_fraction = 0.0;
  std::string command_line;
};

constexpr std::string_view kCommand = "mocap simulate";

Result<calib::Rig> LoadRig(const SimulateArgs& args) {
  if (!args.rig_path.empty()) return calib::ReadRig(args.rig_path);
  VirtualRigOptions options;
  options.num_cameras = args.cameras;
  int width = 0;
  int height = 0;
  char x = 0;
  if (std::sscanf(args.resolution.c_str(), "%d%c%d", &width, &x, &height) != 3 || x != 'x') {
    return InvalidArgumentError("--resolution: expected WIDTHxHEIGHT such as 1280x1024, got '" +
                                args.resolution + "'");
  }
  options.width_px = width;
  options.height_px = height;
  return MakeVirtualRig(options);
}

Result<NoiseOptions> ParseNoise(const std::string& text) {
  NoiseOptions noise;
  if (text == "none") {
    noise.enabled = false;
  } else if (text == "low") {
    noise.read_noise_dn = 0.4;
    noise.shot_noise_dn2_per_dn = 0.1;
  } else if (text == "default") {
  } else if (text == "high") {
    noise.black_level_dn = 6.0;
    noise.read_noise_dn = 2.5;
    noise.shot_noise_dn2_per_dn = 0.6;
  } else {
    double read_noise = 0.0;
    if (!text::ParseDouble(text, &read_noise) || !(read_noise >= 0.0) || read_noise > 50.0) {
      return InvalidArgumentError(
          "--noise: expected none, low, default, high or a read noise in "
          "DN between 0 and 50, got '" +
          text + "'");
    }
    noise.read_noise_dn = read_noise;
  }
  return noise;
}

// The first `frames` frames of `motion`.
Motion TruncateMotion(const Motion& motion, int frames) {
  Motion out(motion.skeleton(), frames, motion.frame_rate_hz());
  out.set_up_axis(motion.up_axis());
  for (int f = 0; f < frames; ++f) {
    for (int s = 0; s < motion.num_segments(); ++s) {
      out.set_parent_from_segment(FrameIndex(f), SegmentIndex(s),
                                  motion.parent_from_segment(FrameIndex(f), SegmentIndex(s)));
      out.set_present(FrameIndex(f), SegmentIndex(s),
                      motion.present(FrameIndex(f), SegmentIndex(s)));
    }
  }
  return out;
}

std::vector<analysis::LabelInterval> ClipLabels(const std::vector<analysis::LabelInterval>& labels,
                                                int frames) {
  std::vector<analysis::LabelInterval> out;
  for (auto label : labels) {
    label.frames.end = std::min(label.frames.end, frames);
    if (label.frames.begin < label.frames.end) out.push_back(label);
  }
  return out;
}

// The performer's motion expressed in the rig's world: roots moved by
// world_from_motion, up axis Z.
Motion MotionInWorld(const Motion& motion, const RigidTransform& world_from_motion) {
  Motion out = motion;
  out.set_up_axis(Axis::kZ);
  for (SegmentIndex root : motion.skeleton().Roots()) {
    for (int f = 0; f < motion.num_frames(); ++f) {
      out.set_parent_from_segment(
          FrameIndex(f), root, world_from_motion * motion.parent_from_segment(FrameIndex(f), root));
    }
  }
  return out;
}

int RunSimulate(const SimulateArgs& args) {
  const auto started = std::chrono::steady_clock::now();
  auto rig = LoadRig(args);
  if (!rig.ok()) return Fail(kCommand, rig.status());
  rig.value().provenance["source"] = "simulator";

  SimulationOptions sim;
  sim.timing.sync = args.sync == "free" ? SyncMode::kFreeRunning : SyncMode::kHardwareTrigger;
  sim.timing.frame_rate_hz = args.fps;
  sim.timing.exposure_us = args.exposure_us;
  sim.timing.drop_probability = args.drop_probability;
  sim.timing.delivery_jitter_s = args.jitter_ms * 1e-3;
  sim.timing.seed = args.seed;
  auto noise = ParseNoise(args.noise);
  if (!noise.ok()) return Fail(kCommand, noise.status());
  sim.render.noise = noise.value();
  sim.render.format = args.bits == 8    ? PixelFormat::kGrey8
                      : args.bits == 10 ? PixelFormat::kY10
                                        : PixelFormat::kY16;
  sim.render.motion_blur_samples = args.blur_samples;
  sim.render.static_reflections_per_camera = args.reflections;
  if (args.no_strobes) sim.render.strobe_ring_radius_m = 0.0;
  sim.render.seed = args.seed;
  sim.render_images = args.frames;

  SceneTruth truth;
  truth.seed = args.seed;
  truth.command_line = args.command_line;
  SceneTrack track;
  if (args.scene == "wand" || args.scene == "marker") {
    // The single marker follows the wand's path (its first marker).
    WandOptions wand;
    wand.duration_s = args.seconds > 0 ? args.seconds : 20.0;
    wand.seed = args.seed;
    const bool single = args.scene == "marker";
    auto made = single ? MakeSingleMarkerTrack(wand) : MakeWandTrack(wand);
    if (!made.ok()) return Fail(kCommand, made.status());
    track = std::move(made).value();
    if (single) {
      truth.description = "one marker waved through the volume";
    } else {
      truth.description = "wand waved through the volume";
      truth.wand_marker_positions_m = wand.marker_positions_m;
    }
  } else if (args.scene == "lframe") {
    LFrameOptions lframe;
    lframe.duration_s = args.seconds > 0 ? args.seconds : 1.0;
    auto made = MakeLFrameTrack(lframe);
    if (!made.ok()) return Fail(kCommand, made.status());
    track = std::move(made).value();
    truth.description = "L-frame on the floor";
    truth.world_from_lframe = lframe.world_from_lframe;
    truth.lframe_markers_in_lframe_m = lframe.markers_in_lframe_m;
    truth.lframe_marker_lift_m = lframe.frame_thickness_m + 0.5 * lframe.marker_diameter_m;
  } else {
    Motion motion;
    RigidTransform world_from_motion;
    if (!args.motion_path.empty()) {
      auto loaded = LoadMotionInput(args.motion_path, args.motion_input);
      if (!loaded.ok()) return Fail(kCommand, loaded.status());
      for (const auto& warning : loaded.value().warnings) {
        std::cerr << "mocap simulate: warning: " << args.motion_path << ": " << warning << "\n";
      }
      motion = std::move(loaded.value().motion);
      world_from_motion = CentreMotionInVolume(motion);
      truth.description = "motion file " + args.motion_path;
    } else {
      RoutineOptions routine_options;
      routine_options.frame_rate_hz = std::clamp(args.fps, 120.0, 480.0);
      routine_options.height_m = args.height_m;
      routine_options.seed = args.seed;
      auto routine = MakeCalisthenicsRoutine(routine_options);
      if (!routine.ok()) return Fail(kCommand, routine.status());
      motion = std::move(routine.value().motion);
      truth.labels = std::move(routine.value().labels);
      truth.repetitions = std::move(routine.value().repetitions);
      truth.description = "calisthenics routine";
    }
    if (args.seconds > 0) {
      const int frames =
          std::min(motion.num_frames(),
                   static_cast<int>(std::ceil(args.seconds * motion.frame_rate_hz())) + 1);
      motion = TruncateMotion(motion, frames);
      truth.labels = ClipLabels(truth.labels, frames);
      truth.repetitions = ClipLabels(truth.repetitions, frames);
    }
    auto performer = MakePerformer(motion.skeleton(), motion.up_axis());
    if (!performer.ok()) {
      return Fail(kCommand, performer.status().WithContext(
                                args.motion_path.empty() ? "performer" : args.motion_path));
    }
    // The marker-set model reconstruction labels with and solves the
    // skeleton of (the subject as the simulator dressed it).
    auto marker_set =
        reconstruct::FormatMarkerSet(MarkerSetOfPerformer(performer.value(), motion.up_axis()));
    if (!marker_set.ok()) return Fail(kCommand, marker_set.status());
    truth.extra_files.emplace_back("markerset.yaml", std::move(marker_set).value());
    auto made = MakePerformerTrack(performer.value(), motion, world_from_motion);
    if (!made.ok()) return Fail(kCommand, made.status());
    track = std::move(made).value();
    truth.motion = MotionInWorld(motion, world_from_motion);
  }
  sim.duration_s = args.seconds > 0 ? std::min(args.seconds, track.duration_s()) : 0.0;
  if (args.seconds > 0 && args.seconds > track.duration_s() + 1e-9) {
    std::cerr << fmt::format("mocap simulate: note: the {} scene lasts {:.2f} s; filming that\n",
                             track.kind, track.duration_s());
  }

  auto source = SimulatedFrameSource::Create(std::move(rig).value(), std::move(track), sim);
  if (!source.ok()) return Fail(kCommand, source.status());
  const SimulatedFrameSource& frames = *source.value();
  std::cout << fmt::format(
      "simulating {} with {} cameras: {:.2f} s at {:g} fps ({} sync), {} frames{}\n",
      frames.scene().kind, frames.rig().cameras.size(), frames.duration_s(), args.fps, args.sync,
      frames.frames_total(), args.frames ? " with images" : ", truth only");
  if (args.frames) {
    // Noisy IR frames hardly compress (about 2.3 bits per pixel at the
    // default noise, measured): check the size before filming, not after
    // the disk is full.
    std::uintmax_t pixels = 0;
    for (const auto& camera : frames.rig().cameras) {
      pixels += static_cast<std::uintmax_t>(camera.model.width_px()) * camera.model.height_px();
    }
    const double bytes_per_pixel =
        (sim.render.noise.enabled ? 0.3 : 0.01) * (args.bits == 8 ? 1.0 : 1.8);
    const double estimate_bytes =
        static_cast<double>(frames.frames_total()) * static_cast<double>(pixels) /
        static_cast<double>(frames.rig().cameras.size()) * bytes_per_pixel;
    std::error_code ec;
    const fs::path parent = fs::absolute(fs::path(args.out), ec).parent_path();
    const fs::space_info space = fs::space(parent, ec);
    if (!ec && estimate_bytes > 0.9 * static_cast<double>(space.available)) {
      return Fail(
          kCommand,
          FailedPreconditionError(fmt::format(
              "the frames would take about {:.1f} GB but {} has {:.1f} GB free; use --no-frames "
              "(timing and 2-D truth only) or fewer --seconds",
              estimate_bytes / 1e9, parent.string(), static_cast<double>(space.available) / 1e9)));
    }
    if (estimate_bytes > 4e9 && !args.frames_explicit) {
      return Fail(
          kCommand,
          FailedPreconditionError(fmt::format(
              "the frames would take about {:.1f} GB; pass --frames to write them anyway, or "
              "--no-frames for timing and 2-D truth only",
              estimate_bytes / 1e9)));
    }
  }
  TakeWriteOptions write;
  write.write_frames = args.frames;
  write.threads = args.threads;
  write.detections.write = args.detections;
  write.detections.noise_px = args.detection_noise_px;
  write.detections.outlier_fraction = args.outlier_fraction;
  write.detections.seed = args.seed;
  auto summary = WriteSimulatedTake(args.out, frames, truth, write);
  if (!summary.ok()) return Fail(kCommand, summary.status());
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const TakeSummary& s = summary.value();
  std::cout << fmt::format(
      "wrote {}: {} frames ({} dropped), {} 2-D observations, {} images ({:.1f} MB){} in {:.1f} "
      "s\n",
      args.out, s.frames, s.dropped, s.observations, s.images_written,
      static_cast<double>(s.image_bytes) / 1e6,
      args.detections ? fmt::format(", {} detections ({} outliers)", s.detections, s.outliers) : "",
      elapsed_s);
  return 0;
}

}  // namespace

void AddSimulateCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Film a virtual scene (wand, L-frame or performer) with a virtual IR camera rig and write "
      "a take folder: rig.yaml, frames.csv (timing), truth_2d.csv (per-camera 2-D truth), "
      "markers.csv (3-D truth), frames/ (PNG images), wand.yaml or lframe.yaml (the prop's "
      "geometry), optionally detections.csv (simulated 2-D detections), and for a performer "
      "motion.htr and labels.csv. Deterministic for a given --seed. See "
      "docs/formats.md#simulated-take-folder.");
  auto* rig = cmd->add_option("--rig", args->rig_path, "rig file (YAML, as calibration writes it)")
                  ->check(InputFile());
  auto* default_rig =
      cmd->add_flag("--default-rig", args->default_rig,
                    "use the built-in rig: cameras on a 4.5 m circle, 2.8 m high, around a "
                    "4 x 4 x 2.5 m volume");
  rig->excludes(default_rig);
  cmd->add_option("--cameras", args->cameras, "cameras of the built-in rig")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option(
         "--resolution", args->resolution,
         "image size of the built-in rig's cameras, pixels (1280x1024, 640x480, 320x240, ...)")
      ->capture_default_str();
  cmd->add_option("--scene", args->scene,
                  "what is filmed: wand, marker (one waved marker, for `calibrate points`), lframe "
                  "or performer")
      ->required()
      ->check(CLI::IsMember({"wand", "marker", "lframe", "performer"}));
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
  cmd->add_option("--out", args->out, "take folder to create (must not exist or be empty)")
      ->required();
  auto* frames_flag =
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
  // Range checks with messages that say what the value means.
  const auto in_range = [](const char* what, double lo, double hi) {
    return CLI::Validator(
        [what, lo, hi](std::string& text) -> std::string {
          double v = 0.0;
          if (!text::ParseDouble(text, &v) || !(v >= lo && v <= hi)) {
            return fmt::format("{} must be between {:g} and {:g}, got '{}'", what, lo, hi, text);
          }
          return "";
        },
        fmt::format("{:g}-{:g}", lo, hi));
  };
  cmd->add_option("--detection-noise-px", args->detection_noise_px,
                  "with --detections: standard deviation of the detection noise per axis, pixels")
      ->check(in_range("the detection noise (pixels)", 0.0, 10.0))
      ->needs(detections)
      ->capture_default_str();
  cmd->add_option("--outlier-fraction", args->outlier_fraction,
                  "with --detections: share of detections that are outliers (half moved 3-30 px, "
                  "half replaced by a spurious blob anywhere in the image)")
      ->check(in_range("the outlier fraction (a share of the detections)", 0.0, 1.0))
      ->needs(detections)
      ->capture_default_str();
  cmd->callback([args, exit_code, cmd, default_rig, rig, frames_flag] {
    args->frames_explicit = frames_flag->count() > 0 && args->frames;
    if (rig->count() == 0 && default_rig->count() == 0) {
      std::cerr << "mocap simulate: error: give --rig RIG.yaml or --default-rig\n";
      *exit_code = 2;
      return;
    }
    if (args->scene != "performer" && (!args->motion_path.empty() || !args->routine.empty())) {
      std::cerr
          << "mocap simulate: error: --motion and --routine apply to --scene performer only\n";
      *exit_code = 2;
      return;
    }
    // The options as given, so the take records how it was made.
    args->command_line = "mocap simulate";
    for (const CLI::Option* option : cmd->get_options()) {
      if (option->count() == 0 || option->get_name() == "--help") continue;
      const bool is_flag = option->get_items_expected_max() == 0;
      if (is_flag) {
        const bool off = !option->results().empty() && option->results().back() == "false";
        // --frames is negatable: write what was typed.
        args->command_line +=
            off ? " --no-" + option->get_name().substr(2) : " " + option->get_name();
        continue;
      }
      args->command_line += " " + option->get_name();
      for (const std::string& value : option->results()) args->command_line += " " + value;
    }
    *exit_code = RunSimulate(*args);
  });
}

}  // namespace mocap::apps
