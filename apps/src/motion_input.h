// Reading a motion file named on the command line, with the options every
// command that reads motions shares (--skeleton, --bvh-unit, --amc-rate).
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "mocap/core/motion_file.h"

namespace mocap::apps {

struct MotionInputOptions {
  std::string skeleton;    // ASF for an AMC
  std::string bvh_unit;    // BVH length unit override
  double amc_rate_hz = 0;  // AMC frame rate; 0 = the reader's default
};

void AddMotionInputOptions(CLI::App* cmd, MotionInputOptions* options);
Result<LoadedMotion> LoadMotionInput(const std::string& path, const MotionInputOptions& options);

}  // namespace mocap::apps
