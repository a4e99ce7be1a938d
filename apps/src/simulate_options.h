// `mocap simulate`'s options: what the command line gives, and their
// declaration in groups (rig, scene, camera timing, rendering, output).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>

#include "motion_input.h"

namespace mocap::apps {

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

// The options the command's callback checks after parsing.
struct SimulateOptionHandles {
  CLI::Option* rig = nullptr;
  CLI::Option* default_rig = nullptr;
  CLI::Option* frames = nullptr;
};

// Declares every option of `cmd`, bound to `args` (which must outlive it).
SimulateOptionHandles AddSimulateOptions(CLI::App* cmd, SimulateArgs* args);

}  // namespace mocap::apps
