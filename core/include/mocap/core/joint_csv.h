// Joint trajectories as CSV (`mocap positions`): a header
// frame,time_s,<joint>_x,<joint>_y,<joint>_z,... then one row per frame;
// time in seconds (%.6f), positions in metres (%.9g) in the trajectories'
// frame, an empty cell where a sample is missing.
#pragma once

#include <filesystem>
#include <string>

#include "mocap/core/kinematics.h"
#include "mocap/core/status.h"

namespace mocap {

// Written in pieces through a temporary file: a failure (a full disk) leaves
// neither a partial file nor a damaged previous one.
Status WriteJointTrajectoriesCsv(const JointTrajectories& trajectories,
                                 const std::filesystem::path& path);

// The same text in memory.
std::string FormatJointTrajectoriesCsv(const JointTrajectories& trajectories);

}  // namespace mocap
