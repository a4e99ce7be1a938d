// Reading a motion file named on the command line, with the options every
// command that reads motions shares (--skeleton, --bvh-unit, --amc-rate).
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "mocap/core/file_io.h"
#include "mocap/core/motion_file.h"

namespace mocap::apps {

struct MotionInputOptions {
  std::string skeleton;    // ASF for an AMC
  std::string bvh_unit;    // BVH length unit override
  double amc_rate_hz = 0;  // AMC frame rate; 0 = the reader's default
};

void AddMotionInputOptions(CLI::App* cmd, MotionInputOptions* options);
Result<LoadedMotion> LoadMotionInput(const std::string& path, const MotionInputOptions& options);

// The reader's warnings on stderr, "mocap: warning: ...".
void PrintWarnings(const LoadedMotion& loaded);

// A motion file argument ("input") and the options for reading it.
struct MotionFileArg : MotionInputOptions {
  std::string path;
};

void AddMotionFileArg(CLI::App* cmd, MotionFileArg* in, const char* what);
// What an output of a command reading `in` must not be.
OutputRules InputRules(const MotionFileArg& in, std::vector<std::string> extensions);

}  // namespace mocap::apps
