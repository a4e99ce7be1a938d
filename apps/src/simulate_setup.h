// `mocap simulate`'s arguments turned into what the simulator takes: the
// rig, the simulation and write options, the scene, and the disk check.
#pragma once

#include "mocap/calib/rig.h"
#include "mocap/core/status.h"
#include "mocap/simulators/frame_source.h"
#include "mocap/simulators/scene_setup.h"
#include "mocap/simulators/take_writer.h"
#include "simulate_options.h"

namespace mocap::apps {

// --rig's file, else the built-in rig of --cameras at --resolution.
Result<calib::Rig> LoadRig(const SimulateArgs& args);
Result<simulators::SimulationOptions> SimulationOptionsOf(const SimulateArgs& args);
// The scene, with the take's seed and command line in its truth (a
// --motion file is read here, its warnings on stderr).
Result<simulators::Scene> MakeScene(const SimulateArgs& args);
// Refuses frames (estimate_bytes) that would not fit on the disk of --out,
// or (unless --frames was given) that would take over 4 GB.
Status CheckFramesFit(const SimulateArgs& args, double estimate_bytes);
simulators::TakeWriteOptions WriteOptionsOf(const SimulateArgs& args);

}  // namespace mocap::apps
