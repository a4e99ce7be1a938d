#include "reconstruct_rigid_bodies.h"

#include <fmt/format.h>

#include <iostream>

#include "mocap/reconstruct/rigid_body.h"
#include "mocap/simulators/rigid_props.h"

namespace mocap::apps {

namespace fs = std::filesystem;

Result<std::optional<reconstruct::RigidBodySet>> LoadRigidBodies(const ReconstructArgs& args,
                                                                 fs::path* file) {
  *file = args.rigid_bodies;
  if (file->empty()) {
    const fs::path own = fs::path(args.take) / "rigidbodies.yaml";
    std::error_code error;
    if (!fs::exists(own, error)) return std::optional<reconstruct::RigidBodySet>();
    *file = own;
  }
  MOCAP_ASSIGN_OR_RETURN(reconstruct::RigidBodySet set, reconstruct::ReadRigidBodies(*file));
  return std::optional<reconstruct::RigidBodySet>(std::move(set));
}

namespace {

// Each truth prop's index in the body set (by name), or -1.
std::vector<int> BodyOfProp(const simulators::RigidPropsTruth& truth,
                            const reconstruct::RigidBodySet& bodies) {
  std::vector<int> out;
  for (const auto& prop : truth.props) out.push_back(bodies.Find(prop.name));
  return out;
}

}  // namespace

Result<RigidBodyRun> TrackTakeRigidBodies(const calib::Rig& rig, reconstruct::RigidBodySet bodies,
                                          std::span<const calib::BlobFrame> frames,
                                          std::span<const double> times_s, double frame_rate_hz,
                                          const ReconstructArgs& args) {
  RigidBodyRun run;
  for (const auto& problem : reconstruct::CheckRigidBodyGeometry(bodies)) {
    run.geometry_problems.push_back(problem.message);
  }
  const fs::path truth_file = fs::path(args.take) / "props_truth.csv";
  std::optional<simulators::RigidPropsTruth> truth;
  std::error_code error;
  if (fs::exists(truth_file, error)) {
    MOCAP_ASSIGN_OR_RETURN(truth, simulators::ReadRigidPropsTruth(truth_file));
  }
  std::optional<reconstruct::RigidBodyEvaluator> live;
  std::vector<int> body_of_prop;
  if (truth) {
    live.emplace(bodies);
    body_of_prop = BodyOfProp(*truth, bodies);
  }
  const std::size_t n = bodies.bodies.size();
  const std::int64_t first = frames.empty() ? 0 : frames.front().frame;
  std::vector<std::vector<std::optional<RigidTransform>>> truth_at;
  std::vector<std::vector<int>> seen_at;
  reconstruct::RigidBodyTakeOptions options;
  options.tracker.triangulation.ray_gate_m = args.gate_mm * 1e-3;
  options.tracker.compensate_time_offsets = !args.no_skew_compensation;
  options.lowpass_cutoff_hz = args.body_lowpass_hz;
  const auto observe = [&](int row, double, std::span<const reconstruct::TrackedPoint> points,
                           std::span<const reconstruct::RigidBodyPose> poses) {
    if (!live) return;
    // Sample k of the truth is frame set k's mid-exposure.
    const std::int64_t sample = first + row;
    const auto r = static_cast<std::size_t>(row);
    if (truth_at.size() <= r) {
      truth_at.resize(r + 1, std::vector<std::optional<RigidTransform>>(n));
      seen_at.resize(r + 1);
    }
    for (std::size_t p = 0; p < body_of_prop.size(); ++p) {
      if (body_of_prop[p] >= 0 && sample < truth->num_samples) {
        truth_at[r][static_cast<std::size_t>(body_of_prop[p])] =
            truth->PoseAtSample(static_cast<int>(sample), static_cast<int>(p));
      }
    }
    seen_at[r] = live->MarkersSeen(points, truth_at[r]);
    live->Add(seen_at[r], poses, truth_at[r]);
  };
  MOCAP_ASSIGN_OR_RETURN(
      run.take, reconstruct::TrackRigidBodiesInTake(rig, std::move(bodies), frames, times_s,
                                                    frame_rate_hz, options, observe));
  if (live) {
    reconstruct::RigidBodyEvaluator offline(run.take.bodies);
    for (std::size_t r = 0; r < truth_at.size(); ++r) {
      offline.Add(seen_at[r], std::span(run.take.poses).subspan(r * n, n), truth_at[r]);
    }
    run.live_accuracy = live->Overall();
    run.accuracy = offline.Overall();
    for (std::size_t b = 0; b < n; ++b) {
      run.per_body.push_back(offline.Body(static_cast<int>(b)));
    }
  }
  if (!args.poses_csv.empty()) {
    MOCAP_RETURN_IF_ERROR(reconstruct::WriteRigidBodyPosesCsv(args.poses_csv, run.take));
  }
  return run;
}

namespace {

nlohmann::json AccuracyJson(const reconstruct::RigidBodyAccuracy& a) {
  return {{"position_rms_mm", a.position_rms_m * 1e3},
          {"orientation_rms_deg", a.orientation_rms_deg},
          {"raw_position_rms_mm", a.raw_position_rms_m * 1e3},
          {"raw_orientation_rms_deg", a.raw_orientation_rms_deg},
          {"frames", a.frames},
          {"frames_seen", a.frames_seen},
          {"frames_seen_tracked", a.frames_seen_tracked},
          {"tracked_share", a.TrackedShare()},
          {"identity_swaps", a.identity_swaps},
          {"wrong_poses", a.wrong_poses}};
}

}  // namespace

nlohmann::json RigidBodyJson(const RigidBodyRun& run, const fs::path& file) {
  nlohmann::json bodies = nlohmann::json::array();
  for (std::size_t b = 0; b < run.take.bodies.bodies.size(); ++b) {
    nlohmann::json body = {{"name", run.take.bodies.bodies[b].name}};
    if (b < run.per_body.size()) body["accuracy"] = AccuracyJson(run.per_body[b]);
    bodies.push_back(body);
  }
  nlohmann::json j = {{"file", file.string()},
                      {"bodies", bodies},
                      {"geometry_problems", run.geometry_problems},
                      {"identifications", run.take.stats.identifications},
                      {"losses", run.take.stats.losses}};
  if (run.accuracy) j["accuracy"] = AccuracyJson(*run.accuracy);
  if (run.live_accuracy) j["live_accuracy"] = AccuracyJson(*run.live_accuracy);
  return j;
}

std::string RigidBodyText(const RigidBodyRun& run, const fs::path& file) {
  std::string out = fmt::format("rigid bodies of {}:\n{}\n", file.string(), run.take.Report());
  for (const std::string& problem : run.geometry_problems) out += "  warning: " + problem + "\n";
  if (run.accuracy) out += "  against the truth: " + run.accuracy->Report() + "\n";
  if (run.live_accuracy) {
    out += "  real-time poses against the truth: " + run.live_accuracy->Report() + "\n";
  }
  return out;
}

}  // namespace mocap::apps
