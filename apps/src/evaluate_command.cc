#include "evaluate_command.h"

#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/core/htr.h"
#include "mocap/reconstruct/evaluation.h"
#include "mocap/reconstruct/marker_files.h"
#include "mocap/simulators/take_reader.h"
#include "reconstruct_json.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

struct EvaluateArgs {
  std::string take;
  std::string result;
  std::string motion;
  bool json = false;
};

// The truth of a simulated take, as the evaluation takes it.
Result<reconstruct::MarkerTruth> ReadMarkerTruth(const fs::path& take) {
  MOCAP_ASSIGN_OR_RETURN(simulators::TruthMarkers markers, simulators::ReadTruthMarkers(take));
  MOCAP_ASSIGN_OR_RETURN(const simulators::TakeTiming timing, simulators::ReadTakeTiming(take));
  reconstruct::MarkerTruth truth;
  MOCAP_ASSIGN_OR_RETURN(truth.views, simulators::CountViews(markers, take));
  truth.names = std::move(markers.names);
  truth.frame_times_s = std::move(markers.frame_times_s);
  truth.positions_m = std::move(markers.positions_m);
  truth.exposure_s = timing.exposure_s;
  truth.free_running = timing.sync == capture::SyncMode::kFreeRunning;
  return truth;
}

// The motion of an HTR file; none for an empty path.
Result<std::optional<Motion>> ReadMotionIfAny(const fs::path& path) {
  if (path.empty()) return std::optional<Motion>();
  MOCAP_ASSIGN_OR_RETURN(LoadedMotion loaded, ReadHtr(path));
  return std::optional<Motion>(std::move(loaded.motion));
}

// The marker file and solved motion of --result (and --motion): an .htr
// with its .c3d or .trc beside it, or a marker file with its .htr if any.
Status FindResultFiles(const EvaluateArgs& args, fs::path* markers_path, fs::path* motion_path) {
  *markers_path = args.result;
  *motion_path = args.motion;
  if (fs::path(args.result).extension() == ".htr") {
    *motion_path = args.result;
    markers_path->clear();
    for (const char* ext : {".c3d", ".trc"}) {
      fs::path candidate = fs::path(args.result).replace_extension(ext);
      if (fs::exists(candidate)) {
        *markers_path = candidate;
        break;
      }
    }
    if (markers_path->empty()) {
      return NotFoundError("no marker file beside " + args.result +
                           " (same name, .c3d or .trc): pass the marker file as --result");
    }
  } else if (motion_path->empty()) {
    fs::path candidate = fs::path(args.result).replace_extension(".htr");
    if (fs::exists(candidate)) *motion_path = candidate;
  }
  return Status::Ok();
}

void PrintEvaluation(const reconstruct::ReconstructionEvaluation& e, const fs::path& markers_path,
                     const std::string& take) {
  std::cout << fmt::format(
      "{} against the truth of {} (result row 0 = truth frame {}):\n"
      "  3-D error (2+ rays): RMS {:.3f} mm, 95% {:.3f} mm, max {:.3f} mm over {} samples\n"
      "  reconstructed: {:.3f}% of {} marker samples seen by 2+ cameras\n"
      "  labels correct: {:.3f}% of {} reconstructed samples; ghosts: {}\n"
      "  single-ray samples: {} (RMS {:.3f} mm); gap-filled: {} (RMS {:.3f} mm)\n",
      markers_path.string(), take, e.frame_offset, e.rms_error_mm, e.p95_error_mm, e.max_error_mm,
      e.measured - e.single_ray, e.reconstructed_percent(), e.visible_samples,
      e.labelled_correct_percent(), e.measured, e.ghosts, e.single_ray, e.single_ray_rms_mm,
      e.filled, e.filled_rms_mm);
  if (e.joint_angles.empty()) return;
  std::cout << "  joint angles (solved vs true, deg):\n";
  for (const auto& a : e.joint_angles) {
    std::cout << fmt::format("    {:<16} RMS {:6.2f}  max {:6.2f}  ({} frames)\n", a.segment,
                             a.rms_deg, a.max_deg, a.frames);
  }
}

int RunEvaluate(const EvaluateArgs& args) {
  const std::string cmd = "mocap evaluate reconstruction";
  fs::path markers_path;
  fs::path motion_path;
  if (Status s = FindResultFiles(args, &markers_path, &motion_path); !s.ok()) return Fail(cmd, s);
  auto markers = reconstruct::ReadMarkerFile(markers_path);
  if (!markers.ok()) return Fail(cmd, markers.status());
  for (const std::string& warning : markers->warnings) {
    std::cerr << cmd << ": warning: " << warning << "\n";
  }
  auto motion = ReadMotionIfAny(motion_path);
  if (!motion.ok()) return Fail(cmd, motion.status());
  auto truth = ReadMarkerTruth(args.take);
  if (!truth.ok()) return Fail(cmd, truth.status());
  const fs::path true_path = fs::path(args.take) / "motion.htr";
  auto true_motion = ReadMotionIfAny(*motion && fs::exists(true_path) ? true_path : fs::path());
  if (!true_motion.ok()) return Fail(cmd, true_motion.status());
  auto eval = reconstruct::EvaluateReconstruction(*truth, markers.value().trajectories,
                                                  *true_motion ? &**motion : nullptr,
                                                  *true_motion ? &**true_motion : nullptr);
  if (!eval.ok()) return Fail(cmd, eval.status());
  if (args.json) {
    nlohmann::json j = EvaluationJson(eval.value());
    j["take"] = args.take;
    j["markers"] = markers_path.string();
    j["motion"] = motion_path.string();
    PrintJson(j, "mocap");
    return 0;
  }
  PrintEvaluation(eval.value(), markers_path, args.take);
  return 0;
}

}  // namespace

void AddEvaluateCommand(CLI::App& app, int* exit_code) {
  CLI::App* evaluate =
      app.add_subcommand("evaluate", "measure results against a simulated take's truth");
  evaluate->require_subcommand(1);
  auto eargs = std::make_shared<EvaluateArgs>();
  CLI::App* ecmd = evaluate->add_subcommand(
      "reconstruction", "3-D error, reconstruction rate, labelling and joint angles of a result");
  ecmd->add_option("--take", eargs->take, "simulated take folder (markers.csv, truth_2d.csv)")
      ->required()
      ->check(InputFolder());
  ecmd->add_option(
          "--result", eargs->result,
          "the reconstruction: a .c3d or .trc (with the .htr of the same name if present), "
          "or the .htr (with its .c3d or .trc)")
      ->required()
      ->check(InputFile());
  ecmd->add_option("--motion", eargs->motion, "the solved skeleton, if not beside the markers");
  ecmd->add_flag("--json", eargs->json, "machine-readable output");
  ecmd->callback([eargs, exit_code] { *exit_code = RunEvaluate(*eargs); });
}

}  // namespace mocap::apps
