#include "reconstruct_command.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/calib/rig.h"
#include "mocap/core/file_io.h"
#include "mocap/core/htr.h"
#include "mocap/reconstruct/evaluation.h"
#include "mocap/reconstruct/marker_files.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/reconstruction.h"
#include "mocap/simulators/take_reader.h"
#include "take_detections.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

struct ReconstructArgs {
  std::string take;
  std::string rig;
  std::string marker_set;
  std::string out_htr;
  std::string trc;
  std::string c3d;
  double gate_mm = 8.0;
  double lowpass_hz = 10.0;
  int max_gap_frames = 24;
  bool no_fill = false;
  bool no_skew_compensation = false;
  bool no_skeleton = false;
  bool json = false;
};

// The set instants of a take in seconds from its start, and its rate.
Result<double> TakeRateHz(const TakeDetections& detections) {
  if (detections.frame_rate_hz > 0.0) return detections.frame_rate_hz;
  // No nominal rate recorded: the median spacing of the set instants.
  std::vector<double> periods;
  for (std::size_t i = 1; i < detections.sets.size(); ++i) {
    const auto& a = detections.sets[i - 1];
    const auto& b = detections.sets[i];
    const double dt = std::chrono::duration<double>(b.time - a.time).count();
    if (b.index > a.index && dt > 0) periods.push_back(dt / static_cast<double>(b.index - a.index));
  }
  if (periods.empty())
    return InvalidArgumentError(detections.source + ": cannot tell the frame rate");
  std::nth_element(periods.begin(), periods.begin() + static_cast<long>(periods.size() / 2),
                   periods.end());
  return 1.0 / periods[periods.size() / 2];
}

nlohmann::json SummaryJson(const reconstruct::ReconstructionSummary& s) {
  nlohmann::json j = {{"frames", s.frames},
                      {"points", s.points},
                      {"labelled_points", s.labelled_points},
                      {"unlabelled_points", s.unlabelled_points},
                      {"single_ray_points", s.single_ray_points},
                      {"relabelled_points", s.relabelled_points},
                      {"tracks", s.tracks},
                      {"labels_withdrawn", s.labelling.labels_withdrawn},
                      {"initial_labelling_frame", s.labelling.initial_labelling_frame},
                      {"filled_rigid", s.gap_fill.filled_rigid},
                      {"filled_spline", s.gap_fill.filled_spline},
                      {"gaps_left", s.gap_fill.gaps_left},
                      {"seconds", s.seconds}};
  if (s.skeleton) {
    j["skeleton"] = {{"frames_solved", s.skeleton->frames_solved},
                     {"frames_missing", s.skeleton->frames_missing},
                     {"marker_rms_mm", 1e3 * s.skeleton->marker_rms_m},
                     {"marker_max_mm", 1e3 * s.skeleton->marker_max_m},
                     {"markers_rejected", s.skeleton->markers_rejected}};
  }
  return j;
}

int RunReconstruct(const ReconstructArgs& args) {
  const std::string cmd = "mocap reconstruct";
  const fs::path take(args.take);
  if (!fs::is_directory(take))
    return Fail(cmd, NotFoundError("--take: no folder '" + args.take + "'"));
  fs::path rig_path = args.rig;
  if (rig_path.empty()) {
    rig_path = take / "rig.yaml";
    if (!fs::exists(rig_path)) {
      return Fail(
          cmd, NotFoundError(args.take + " has no calibration (rig.yaml): pass --rig RIG.yaml "
                                         "from `mocap calibrate wand` + `mocap calibrate floor`"));
    }
    std::cerr << "mocap reconstruct: note: using the take's own rig " << rig_path.string() << "\n";
  }
  fs::path set_path = args.marker_set;
  if (set_path.empty()) set_path = take / "markerset.yaml";
  // The take and the files read are never written over (a mistyped
  // --c3d TAKE/detections.bin destroyed the only copy of a capture).
  {
    OutputRules rules;
    rules.inputs = {rig_path, set_path};
    rules.input_folders = {take};
    for (const auto& [option, path, ext] :
         {std::tuple{"-o", &args.out_htr, ".htr"}, std::tuple{"--trc", &args.trc, ".trc"},
          std::tuple{"--c3d", &args.c3d, ".c3d"}}) {
      if (path->empty()) continue;
      rules.extensions = {ext};
      if (Status s = CheckOutputPath(*path, rules, option); !s.ok()) return Fail(cmd, s);
    }
  }
  auto rig = calib::ReadRig(rig_path);
  if (!rig.ok()) return Fail(cmd, rig.status());
  if (!fs::exists(set_path)) {
    return Fail(cmd, NotFoundError("no marker set: pass --markerset SET.yaml (" +
                                   set_path.string() + " does not exist)"));
  }
  auto set = reconstruct::ReadMarkerSet(set_path);
  if (!set.ok()) return Fail(cmd, set.status());

  auto detections = LoadTakeDetections(take);
  if (!detections.ok()) return Fail(cmd, detections.status());
  PrintTakeWarnings(*detections, "mocap reconstruct");
  std::vector<CameraId> rig_ids;
  for (const auto& camera : rig.value().cameras) rig_ids.push_back(camera.id);
  auto frames = ToBlobFrames(detections.value(), rig_ids);
  if (!frames.ok()) return Fail(cmd, frames.status().WithContext(rig_path.string()));
  auto rate = TakeRateHz(detections.value());
  if (!rate.ok()) return Fail(cmd, rate.status());
  std::vector<double> times_s;
  for (const auto& s : detections.value().sets) {
    times_s.push_back(std::chrono::duration<double>(s.time - detections.value().origin).count());
  }

  reconstruct::ReconstructionOptions options;
  options.tracker.triangulation.ray_gate_m = args.gate_mm * 1e-3;
  options.lowpass_cutoff_hz = args.lowpass_hz;
  options.gap_fill.max_gap_frames = args.max_gap_frames;
  options.fill_gaps = !args.no_fill;
  options.tracker.compensate_time_offsets = !args.no_skew_compensation;
  options.solve_skeleton = !args.no_skeleton && !args.out_htr.empty();
  auto result = reconstruct::ReconstructTake(rig.value(), set.value(), frames.value(), times_s,
                                             rate.value(), options);
  if (!result.ok()) return Fail(cmd, result.status());
  const reconstruct::ReconstructionResult& r = result.value();
  if (r.summary.labelled_points == 0) {
    return Fail(cmd, FailedPreconditionError(fmt::format(
                         "no marker could be labelled with {} ({} points triangulated): the marker "
                         "set does not fit the data",
                         set_path.string(), r.summary.points)));
  }
  // A set that fits only in part still labels something: say so, since the
  // outputs then lack markers or leave the performer's markers out.
  if (r.summary.points > 0 && r.summary.unlabelled_points > r.summary.points / 4) {
    std::cerr << fmt::format(
        "mocap reconstruct: warning: {:.0f}% of the triangulated points match no marker of {}: "
        "the performer wears markers the set lacks, or the set does not fit\n",
        100.0 * static_cast<double>(r.summary.unlabelled_points) /
            static_cast<double>(r.summary.points),
        set_path.string());
  }
  std::vector<std::string> never_seen;
  for (int m = 0; m < r.trajectories.num_markers(); ++m) {
    bool seen = false;
    for (int f = 0; f < r.trajectories.num_frames && !seen; ++f)
      seen = r.trajectories.Present(f, m);
    if (!seen) never_seen.push_back(r.trajectories.marker_names[static_cast<std::size_t>(m)]);
  }
  if (!never_seen.empty()) {
    std::cerr << fmt::format(
        "mocap reconstruct: warning: {} of {} markers of {} were never labelled: {}\n",
        never_seen.size(), r.trajectories.num_markers(), set_path.string(),
        fmt::join(never_seen, ", "));
  }
  if (!args.out_htr.empty()) {
    if (!r.motion) return Fail(cmd, InternalError("no skeleton was solved"));
    if (Status s = WriteHtr(*r.motion, args.out_htr); !s.ok()) return Fail(cmd, s);
  }
  if (!args.trc.empty()) {
    if (Status s = reconstruct::WriteTrc(r.trajectories, args.trc); !s.ok()) return Fail(cmd, s);
  }
  if (!args.c3d.empty()) {
    if (Status s = reconstruct::WriteC3d(r.trajectories, args.c3d); !s.ok()) return Fail(cmd, s);
  }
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

nlohmann::json EvaluationJson(const reconstruct::ReconstructionEvaluation& e) {
  nlohmann::json j = {{"frame_offset", e.frame_offset},
                      {"visible_samples", e.visible_samples},
                      {"reconstructed_samples", e.reconstructed_samples},
                      {"reconstructed_percent", e.reconstructed_percent()},
                      {"measured_samples", e.measured},
                      {"single_ray_samples", e.single_ray},
                      {"correctly_labelled", e.correctly_labelled},
                      {"labelled_correct_percent", e.labelled_correct_percent()},
                      {"ghosts", e.ghosts},
                      {"rms_error_mm", e.rms_error_mm},
                      {"p95_error_mm", e.p95_error_mm},
                      {"max_error_mm", e.max_error_mm},
                      {"single_ray_rms_mm", e.single_ray_rms_mm},
                      {"filled_samples", e.filled},
                      {"filled_rms_mm", e.filled_rms_mm}};
  nlohmann::json angles = nlohmann::json::array();
  for (const auto& a : e.joint_angles) {
    angles.push_back({{"segment", a.segment},
                      {"frames", a.frames},
                      {"rms_deg", a.rms_deg},
                      {"max_deg", a.max_deg}});
  }
  j["joint_angles"] = angles;
  return j;
}

int RunEvaluate(const EvaluateArgs& args) {
  const std::string cmd = "mocap evaluate reconstruction";
  fs::path markers_path = args.result;
  fs::path motion_path = args.motion;
  const bool result_is_htr = fs::path(args.result).extension() == ".htr";
  if (result_is_htr) {
    motion_path = args.result;
    markers_path.clear();
    for (const char* ext : {".c3d", ".trc"}) {
      fs::path candidate = fs::path(args.result).replace_extension(ext);
      if (fs::exists(candidate)) {
        markers_path = candidate;
        break;
      }
    }
    if (markers_path.empty()) {
      return Fail(cmd,
                  NotFoundError("no marker file beside " + args.result +
                                " (same name, .c3d or .trc): pass the marker file as --result"));
    }
  } else if (motion_path.empty()) {
    fs::path candidate = fs::path(args.result).replace_extension(".htr");
    if (fs::exists(candidate)) motion_path = candidate;
  }
  auto markers = reconstruct::ReadMarkerFile(markers_path);
  if (!markers.ok()) return Fail(cmd, markers.status());
  for (const std::string& warning : markers->warnings) {
    std::cerr << cmd << ": warning: " << warning << "\n";
  }
  std::optional<Motion> motion;
  if (!motion_path.empty()) {
    auto loaded = ReadHtr(motion_path);
    if (!loaded.ok()) return Fail(cmd, loaded.status());
    motion = std::move(loaded.value().motion);
  }
  auto truth = ReadMarkerTruth(args.take);
  if (!truth.ok()) return Fail(cmd, truth.status());
  std::optional<Motion> true_motion;
  if (motion && fs::exists(fs::path(args.take) / "motion.htr")) {
    auto loaded = ReadHtr(fs::path(args.take) / "motion.htr");
    if (!loaded.ok()) return Fail(cmd, loaded.status());
    true_motion = std::move(loaded.value().motion);
  }
  auto eval = reconstruct::EvaluateReconstruction(*truth, markers.value().trajectories,
                                                  true_motion ? &*motion : nullptr,
                                                  true_motion ? &*true_motion : nullptr);
  if (!eval.ok()) return Fail(cmd, eval.status());
  const reconstruct::ReconstructionEvaluation& e = eval.value();
  if (args.json) {
    nlohmann::json j = EvaluationJson(e);
    j["take"] = args.take;
    j["markers"] = markers_path.string();
    j["motion"] = motion_path.string();
    PrintJson(j, "mocap");
    return 0;
  }
  std::cout << fmt::format(
      "{} against the truth of {} (result row 0 = truth frame {}):\n"
      "  3-D error (2+ rays): RMS {:.3f} mm, 95% {:.3f} mm, max {:.3f} mm over {} samples\n"
      "  reconstructed: {:.3f}% of {} marker samples seen by 2+ cameras\n"
      "  labels correct: {:.3f}% of {} reconstructed samples; ghosts: {}\n"
      "  single-ray samples: {} (RMS {:.3f} mm); gap-filled: {} (RMS {:.3f} mm)\n",
      markers_path.string(), args.take, e.frame_offset, e.rms_error_mm, e.p95_error_mm,
      e.max_error_mm, e.measured - e.single_ray, e.reconstructed_percent(), e.visible_samples,
      e.labelled_correct_percent(), e.measured, e.ghosts, e.single_ray, e.single_ray_rms_mm,
      e.filled, e.filled_rms_mm);
  if (!e.joint_angles.empty()) {
    std::cout << "  joint angles (solved vs true, deg):\n";
    for (const auto& a : e.joint_angles) {
      std::cout << fmt::format("    {:<16} RMS {:6.2f}  max {:6.2f}  ({} frames)\n", a.segment,
                               a.rms_deg, a.max_deg, a.frames);
    }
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
