// `mocap reconstruct`'s rigid bodies: the take's rigidbodies.yaml (or
// --rigid-bodies), the bodies tracked over the take, the poses CSV and,
// for a simulated take with props_truth.csv, the accuracy against it.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/rigid_body_take.h"
#include "reconstruct_steps.h"

namespace mocap::apps {

// The bodies to track: --rigid-bodies, else the take's rigidbodies.yaml,
// else none. `file` is set to where they came from.
Result<std::optional<reconstruct::RigidBodySet>> LoadRigidBodies(const ReconstructArgs& args,
                                                                 std::filesystem::path* file);

struct RigidBodyRun {
  reconstruct::RigidBodyTake take;
  std::vector<std::string> geometry_problems;
  // With the simulator's truth (props_truth.csv in the take): overall and
  // per body, in the set's order (the take's smoothed poses), and the
  // real-time filter's poses overall.
  std::optional<reconstruct::RigidBodyAccuracy> accuracy, live_accuracy;
  std::vector<reconstruct::RigidBodyAccuracy> per_body;
};

Result<RigidBodyRun> TrackTakeRigidBodies(const calib::Rig& rig, reconstruct::RigidBodySet bodies,
                                          std::span<const calib::BlobFrame> frames,
                                          std::span<const double> times_s, double frame_rate_hz,
                                          const ReconstructArgs& args);

nlohmann::json RigidBodyJson(const RigidBodyRun& run, const std::filesystem::path& file);
std::string RigidBodyText(const RigidBodyRun& run, const std::filesystem::path& file);

}  // namespace mocap::apps
