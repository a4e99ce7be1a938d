#include "simulate_command.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <memory>
#include <string>

#include "cli_output.h"
#include "simulate_options.h"
#include "simulate_setup.h"

namespace mocap::apps {
namespace {

using namespace mocap::simulators;

constexpr std::string_view kCommand = "mocap simulate";

int RunSimulate(const SimulateArgs& args) {
  const auto started = std::chrono::steady_clock::now();
  auto rig = LoadRig(args);
  if (!rig.ok()) return Fail(kCommand, rig.status());
  rig.value().provenance["source"] = "simulator";
  auto sim = SimulationOptionsOf(args);
  if (!sim.ok()) return Fail(kCommand, sim.status());
  auto scene = MakeScene(args);
  if (!scene.ok()) return Fail(kCommand, scene.status());
  const SceneTrack& track = scene->track;
  sim->duration_s = args.seconds > 0 ? std::min(args.seconds, track.duration_s()) : 0.0;
  if (args.seconds > 0 && args.seconds > track.duration_s() + 1e-9) {
    std::cerr << fmt::format("mocap simulate: note: the {} scene lasts {:.2f} s; filming that\n",
                             track.kind, track.duration_s());
  }
  auto source =
      SimulatedFrameSource::Create(std::move(rig).value(), std::move(scene->track), sim.value());
  if (!source.ok()) return Fail(kCommand, source.status());
  const SimulatedFrameSource& frames = *source.value();
  std::cout << fmt::format(
      "simulating {} with {} cameras: {:.2f} s at {:g} fps ({} sync), {} frames{}\n",
      frames.scene().kind, frames.rig().cameras.size(), frames.duration_s(), args.fps, args.sync,
      frames.frames_total(), args.frames ? " with images" : ", truth only");
  if (args.frames) {
    const Status fits = CheckFramesFit(args, EstimateFrameBytes(frames, sim->render));
    if (!fits.ok()) return Fail(kCommand, fits);
  }
  auto summary = WriteSimulatedTake(args.out, frames, scene->truth, WriteOptionsOf(args));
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

// The options as given, so the take records how it was made.
std::string CommandLineOf(const CLI::App& cmd) {
  std::string line = "mocap simulate";
  for (const CLI::Option* option : cmd.get_options()) {
    if (option->count() == 0 || option->get_name() == "--help") continue;
    const bool is_flag = option->get_items_expected_max() == 0;
    if (is_flag) {
      const bool off = !option->results().empty() && option->results().back() == "false";
      // --frames is negatable: write what was typed.
      line += off ? " --no-" + option->get_name().substr(2) : " " + option->get_name();
      continue;
    }
    line += " " + option->get_name();
    for (const std::string& value : option->results()) line += " " + value;
  }
  return line;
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
  const SimulateOptionHandles options = AddSimulateOptions(cmd, args.get());
  cmd->callback([args, exit_code, cmd, options] {
    args->frames_explicit = options.frames->count() > 0 && args->frames;
    if (options.rig->count() == 0 && options.default_rig->count() == 0) {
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
    args->command_line = CommandLineOf(*cmd);
    *exit_code = RunSimulate(*args);
  });
}

}  // namespace mocap::apps
