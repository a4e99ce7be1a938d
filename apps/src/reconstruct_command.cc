#include "reconstruct_command.h"

#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli_output.h"
#include "evaluate_command.h"
#include "mocap/calib/rig.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/reconstruction.h"
#include "reconstruct_json.h"
#include "reconstruct_steps.h"
#include "take_detections.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kCommand = "mocap reconstruct";

int RunReconstruct(const ReconstructArgs& args) {
  fs::path rig_path;
  fs::path set_path;
  if (Status s = ResolveInputs(args, &rig_path, &set_path); !s.ok()) return Fail(kCommand, s);
  auto rig = calib::ReadRig(rig_path);
  if (!rig.ok()) return Fail(kCommand, rig.status());
  if (!fs::exists(set_path)) {
    return Fail(kCommand, NotFoundError("no marker set: pass --markerset SET.yaml (" +
                                        set_path.string() + " does not exist)"));
  }
  auto set = reconstruct::ReadMarkerSet(set_path);
  if (!set.ok()) return Fail(kCommand, set.status());
  auto detections = LoadTakeDetections(args.take);
  if (!detections.ok()) return Fail(kCommand, detections.status());
  PrintTakeWarnings(*detections, "mocap reconstruct");
  std::vector<CameraId> rig_ids;
  for (const auto& camera : rig.value().cameras) rig_ids.push_back(camera.id);
  auto frames = ToBlobFrames(detections.value(), rig_ids);
  if (!frames.ok()) return Fail(kCommand, frames.status().WithContext(rig_path.string()));
  auto rate = simulators::TakeRateHz(detections.value());
  if (!rate.ok()) return Fail(kCommand, rate.status());
  auto result = reconstruct::ReconstructTake(rig.value(), set.value(), frames.value(),
                                             simulators::SetTimesS(*detections), rate.value(),
                                             OptionsOf(args));
  if (!result.ok()) return Fail(kCommand, result.status());
  const reconstruct::ReconstructionResult& r = result.value();
  if (Status s = CheckLabelling(r, set_path); !s.ok()) return Fail(kCommand, s);
  if (Status s = WriteOutputs(args, r); !s.ok()) return Fail(kCommand, s);
  if (args.json) {
    nlohmann::json j = SummaryJson(r.summary);
    j["take"] = args.take;
    j["detections"] = detections.value().source;
    j["recording_warnings"] = detections.value().warnings;
    j["rig"] = rig_path.string();
    j["marker_set"] = set_path.string();
    j["frame_rate_hz"] = rate.value();
    j["outputs"] = {{"htr", args.out_htr}, {"trc", args.trc}, {"c3d", args.c3d}};
    PrintJson(j, "mocap");
  } else {
    std::cout << fmt::format("reconstructed {} ({} frame sets at {:g} Hz, {} markers in {})\n",
                             args.take, frames.value().size(), rate.value(),
                             set.value().num_markers(), set_path.string())
              << r.summary.Report() << "\n";
  }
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
    if (args->out_htr.empty() && args->trc.empty() && args->c3d.empty()) {
      *exit_code = Fail("mocap reconstruct",
                        InvalidArgumentError("nothing to write: give -o OUT.htr, --trc or --c3d"));
      return;
    }
    *exit_code = RunReconstruct(*args);
  });
  AddEvaluateCommand(app, exit_code);
}

}  // namespace mocap::apps
