#include "reconstruct_command.h"

#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli_output.h"
#include "evaluate_command.h"
#include "mocap/calib/rig.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/reconstruction.h"
#include "reconstruct_json.h"
#include "reconstruct_rigid_bodies.h"
#include "reconstruct_steps.h"
#include "take_detections.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kCommand = "mocap reconstruct";

struct Inputs {
  fs::path rig_path, set_path, bodies_path;
  calib::Rig rig;
  std::optional<reconstruct::MarkerSet> set;
  std::optional<reconstruct::RigidBodySet> bodies;
};

// The rig, and the performer's marker set or rigid bodies or both: one of
// them is needed.
Result<Inputs> ReadInputs(const ReconstructArgs& args) {
  Inputs in;
  MOCAP_RETURN_IF_ERROR(ResolveInputs(args, &in.rig_path, &in.set_path));
  MOCAP_ASSIGN_OR_RETURN(in.rig, calib::ReadRig(in.rig_path));
  MOCAP_ASSIGN_OR_RETURN(in.bodies, LoadRigidBodies(args, &in.bodies_path));
  const bool explicit_set = !args.marker_set.empty();
  if (explicit_set || fs::exists(in.set_path)) {
    MOCAP_ASSIGN_OR_RETURN(in.set, reconstruct::ReadMarkerSet(in.set_path));
  } else if (!in.bodies) {
    return NotFoundError("no marker set: pass --markerset SET.yaml (" + in.set_path.string() +
                         " does not exist), or --rigid-bodies BODIES.yaml");
  }
  if (!in.set && !args.out_htr.empty()) {
    return FailedPreconditionError("-o " + args.out_htr +
                                   ": a skeleton needs the performer's marker set (--markerset)");
  }
  return in;
}

// The performer's markers and the bodies' in one file.
Result<reconstruct::ReconstructionResult> Merge(std::optional<reconstruct::ReconstructionResult> r,
                                                const std::optional<RigidBodyRun>& bodies) {
  if (!r) {
    reconstruct::ReconstructionResult only;
    only.trajectories = bodies->take.markers;
    return only;
  }
  if (!bodies) return std::move(*r);
  reconstruct::MarkerTrajectories body_markers = bodies->take.markers;
  body_markers.first_frame_number = r->trajectories.first_frame_number;
  body_markers.first_time_s = r->trajectories.first_time_s;
  MOCAP_ASSIGN_OR_RETURN(r->trajectories,
                         reconstruct::AppendMarkers(r->trajectories, body_markers));
  return std::move(*r);
}

void Report(const ReconstructArgs& args, const Inputs& in,
            const simulators::TakeDetections& detections, std::size_t sets, double rate,
            const std::optional<reconstruct::ReconstructionResult>& r,
            const std::optional<RigidBodyRun>& bodies) {
  if (args.json) {
    nlohmann::json j = r ? SummaryJson(r->summary) : nlohmann::json::object();
    j["take"] = args.take;
    j["detections"] = detections.source;
    j["recording_warnings"] = detections.warnings;
    j["rig"] = in.rig_path.string();
    j["marker_set"] = in.set ? in.set_path.string() : "";
    j["frame_rate_hz"] = rate;
    j["outputs"] = {
        {"htr", args.out_htr}, {"trc", args.trc}, {"c3d", args.c3d}, {"poses", args.poses_csv}};
    if (bodies) j["rigid_bodies"] = RigidBodyJson(*bodies, in.bodies_path);
    PrintJson(j, "mocap");
    return;
  }
  std::cout << fmt::format("reconstructed {} ({} frame sets at {:g} Hz", args.take, sets, rate);
  if (in.set)
    std::cout << fmt::format(", {} markers in {}", in.set->num_markers(), in.set_path.string());
  std::cout << ")\n";
  if (r) std::cout << r->summary.Report() << "\n";
  if (bodies) std::cout << RigidBodyText(*bodies, in.bodies_path);
}

int RunReconstruct(const ReconstructArgs& args) {
  auto in = ReadInputs(args);
  if (!in.ok()) return Fail(kCommand, in.status());
  auto detections = LoadTakeDetections(args.take);
  if (!detections.ok()) return Fail(kCommand, detections.status());
  PrintTakeWarnings(*detections, "mocap reconstruct");
  std::vector<CameraId> rig_ids;
  for (const auto& camera : in->rig.cameras) rig_ids.push_back(camera.id);
  auto frames = ToBlobFrames(detections.value(), rig_ids);
  if (!frames.ok()) return Fail(kCommand, frames.status().WithContext(in->rig_path.string()));
  auto rate = simulators::TakeRateHz(detections.value());
  if (!rate.ok()) return Fail(kCommand, rate.status());
  const std::vector<double> times = simulators::SetTimesS(*detections);
  std::optional<reconstruct::ReconstructionResult> performer;
  if (in->set) {
    auto result =
        reconstruct::ReconstructTake(in->rig, *in->set, *frames, times, *rate, OptionsOf(args));
    if (!result.ok()) return Fail(kCommand, result.status());
    if (Status s = CheckLabelling(*result, in->set_path); !s.ok()) return Fail(kCommand, s);
    performer = std::move(*result);
  }
  std::optional<RigidBodyRun> bodies;
  if (in->bodies) {
    auto run = TrackTakeRigidBodies(in->rig, *in->bodies, *frames, times, *rate, args);
    if (!run.ok()) return Fail(kCommand, run.status().WithContext(in->bodies_path.string()));
    bodies = std::move(*run);
  }
  Report(args, *in, *detections, frames->size(), *rate, performer, bodies);
  auto merged = Merge(performer, bodies);
  if (!merged.ok()) return Fail(kCommand, merged.status());
  if (Status s = WriteOutputs(args, *merged); !s.ok()) return Fail(kCommand, s);
  return 0;
}

}  // namespace

void AddReconstructCommands(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ReconstructArgs>();
  CLI::App* cmd = app.add_subcommand(
      "reconstruct",
      "2-D detections of a take to labelled 3-D markers and a solved skeleton (HTR, TRC, C3D)");
  cmd->add_option("--take", args->take, "take folder (capture or simulated)")->required();
  cmd->add_option("--rig", args->rig, "calibrated rig file (default: the take's rig.yaml)");
  cmd->add_option("--markerset", args->marker_set,
                  "marker-set model (default: the take's markerset.yaml)");
  cmd->add_option("-o,--out", args->out_htr, "solved skeleton, HTR");
  cmd->add_option("--trc", args->trc, "labelled markers, TRC");
  cmd->add_option("--c3d", args->c3d, "labelled markers, C3D");
  cmd->add_option("--rigid-bodies", args->rigid_bodies,
                  "rigid bodies to track (default: the take's rigidbodies.yaml, if any)");
  cmd->add_option("--poses", args->poses_csv,
                  "the rigid bodies' poses, CSV (docs/rigid-bodies.md)");
  cmd->add_option("--body-lowpass-hz", args->body_lowpass_hz,
                  "the rigid bodies' zero-phase low-pass cut-off, Hz (0 = the real-time poses)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--gate-mm", args->gate_mm, "ray residual gate, mm")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 100.0));
  cmd->add_option("--lowpass-hz", args->lowpass_hz, "zero-phase low-pass cut-off, Hz (0 = off)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--max-gap-frames", args->max_gap_frames, "longest gap filled, frames")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000));
  cmd->add_flag("--no-fill", args->no_fill, "leave gaps unfilled");
  cmd->add_flag("--no-skew-compensation", args->no_skew_compensation,
                "free-running cameras: triangulate rays as if exposed at the frame set's instant");
  cmd->add_flag("--no-skeleton", args->no_skeleton, "markers only");
  cmd->add_flag("--json", args->json, "machine-readable summary");
  cmd->callback([args, exit_code] {
    if (args->out_htr.empty() && args->trc.empty() && args->c3d.empty() &&
        args->poses_csv.empty()) {
      *exit_code =
          Fail("mocap reconstruct", InvalidArgumentError("nothing to write: give -o "
                                                         "OUT.htr, --trc, --c3d or --poses"));
      return;
    }
    *exit_code = RunReconstruct(*args);
  });
  AddEvaluateCommand(app, exit_code);
}

}  // namespace mocap::apps
