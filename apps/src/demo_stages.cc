// The stages of `mocap demo`, each a `mocap` subcommand as a user would
// type it.
#include <fmt/format.h>

#include <string>
#include <utility>
#include <vector>

#include "demo.h"
#include "mocap/core/analysis/labels.h"
#include "mocap/core/htr.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

// The symbol-sequence method: on this routine the default nearest-reference
// method misses the arm exercises and the trunk twist (54% of frames
// against 97%).
constexpr const char* kRecognitionMethod = "symbols";

std::string Dir(const fs::path& root, const std::string& name) { return (root / name).string(); }

}  // namespace

// Calibration: wand wave, then the L-frame, each filmed through the capture
// pipeline (rendered frames -> marker detection -> sync).
Status RunCalibrationStages(const DemoArgs& args, const fs::path& root, DemoRunner& runner,
                            simulators::DemoFigures* figures) {
  const std::string seed = std::to_string(args.seed);
  figures->wand_seconds = fmt::format("{:g}", args.wand_s);
  figures->lframe_seconds = fmt::format("{:g}", args.lframe_s);
  for (const auto& [scene, seconds] :
       {std::pair{"wand", figures->wand_seconds}, std::pair{"lframe", figures->lframe_seconds}}) {
    const std::string sim = std::string("sim_") + scene;
    const std::string capture = std::string("capture_") + scene;
    MOCAP_RETURN_IF_ERROR(
        runner.Run(sim, std::string("simulator: ") + scene + " props and truth",
                   {"simulate", "--default-rig", "--scene", scene, "--seconds", seconds, "--seed",
                    seed, "--no-frames", "--out", Dir(root, sim)}));
    MOCAP_RETURN_IF_ERROR(runner.Run(
        capture, std::string("capture: ") + seconds + " s " + scene + " through the pipeline",
        {"capture", "--default-rig", "--source", "sim", "--scene", scene, "--duration", seconds,
         "--seed", seed, "--fast", "--quiet", "--out", Dir(root, capture)}));
  }
  MOCAP_ASSIGN_OR_RETURN(figures->wand,
                         runner.JsonStep("calibrate_wand", "calibrate: wand bundle adjustment",
                                         {"calibrate", "wand", "--take", Dir(root, "capture_wand"),
                                          "--wand", Dir(root, "sim_wand") + "/wand.yaml", "--json",
                                          "-o", Dir(root, "rig_wand.yaml")}));
  MOCAP_ASSIGN_OR_RETURN(
      figures->floor, runner.JsonStep("calibrate_floor", "calibrate: floor from the L-frame",
                                      {"calibrate", "floor", "--take", Dir(root, "capture_lframe"),
                                       "--rig", Dir(root, "rig_wand.yaml"), "--lframe",
                                       Dir(root, "sim_lframe") + "/lframe.yaml", "--json", "-o",
                                       Dir(root, "rig.yaml")}));
  MOCAP_ASSIGN_OR_RETURN(
      figures->compare,
      runner.JsonStep("compare_rig", "calibrate: compare with the true rig",
                      {"calibrate", "compare", Dir(root, "rig.yaml"),
                       Dir(root, "sim_wand") + "/rig.yaml", "--align", "none", "--json"}));
  return Status::Ok();
}

// The performer: truth from the simulator, the take from the pipeline, then
// reconstruction with the calibrated rig and its accuracy.
Status RunPerformerStages(const DemoArgs& args, const fs::path& root, DemoRunner& runner,
                          simulators::DemoFigures* figures) {
  const std::string seed = std::to_string(args.seed);
  std::vector<std::string> sim_perf = {"simulate",
                                       "--default-rig",
                                       "--scene",
                                       "performer",
                                       "--seed",
                                       seed,
                                       "--sync",
                                       args.sync,
                                       "--no-frames",
                                       "--out",
                                       Dir(root, "sim_performer")};
  const std::string duration = args.performer_s > 0 ? fmt::format("{:g}", args.performer_s) : "";
  if (!duration.empty()) sim_perf.insert(sim_perf.end(), {"--seconds", duration});
  MOCAP_RETURN_IF_ERROR(runner.Run(
      "sim_performer", "simulator: calisthenics routine truth and marker set", sim_perf));
  MOCAP_ASSIGN_OR_RETURN(
      figures->capture_output,
      runner.Step("capture_performer", "capture: the routine through the pipeline",
                  {"capture", "--default-rig", "--source", "sim", "--scene", "performer",
                   "--duration", duration.empty() ? "1000" : duration, "--seed", seed, "--sync",
                   args.sync, "--fast", "--quiet", "--out", Dir(root, "capture_performer")}));
  MOCAP_ASSIGN_OR_RETURN(
      figures->reconstruction,
      runner.JsonStep(
          "reconstruct", "reconstruct: labelled markers, skeleton (HTR, C3D, TRC)",
          {"reconstruct", "--take", Dir(root, "capture_performer"), "--rig", Dir(root, "rig.yaml"),
           "--markerset", Dir(root, "sim_performer") + "/markerset.yaml", "-o",
           Dir(root, "performer.htr"), "--c3d", Dir(root, "performer.c3d"), "--trc",
           Dir(root, "performer.trc"), "--json"}));
  MOCAP_ASSIGN_OR_RETURN(
      figures->evaluation,
      runner.JsonStep(
          "evaluate", "evaluate: against the simulator's truth",
          {"evaluate", "reconstruction", "--take", Dir(root, "sim_performer"), "--result",
           Dir(root, "performer.c3d"), "--motion", Dir(root, "performer.htr"), "--json"}));
  return Status::Ok();
}

// The analysis core: a library from another performance of the routine
// (another seed: other speeds and amplitudes), then recognition of the
// reconstructed take's exercises and, for comparison, of the true motion's.
Status RunAnalysisStages(const DemoArgs& args, const fs::path& root, DemoRunner& runner,
                         simulators::DemoFigures* figures) {
  const std::string training_seed = std::to_string(args.seed + 1000);
  MOCAP_RETURN_IF_ERROR(
      runner.Run("sim_training", "simulator: a training performance (seed " + training_seed + ")",
                 {"simulate", "--default-rig", "--scene", "performer", "--seed", training_seed,
                  "--no-frames", "--out", Dir(root, "sim_training")}));
  MOCAP_RETURN_IF_ERROR(runner
                            .JsonStep("db_build",
                                      "analysis: motion library from the training performance",
                                      {"db", "build", "--db", Dir(root, "exercises.db"),
                                       Dir(root, "sim_training") + "/motion.htr", "--labels-csv",
                                       Dir(root, "sim_training") + "/labels.csv", "--json"})
                            .status());
  figures->recognition_method = kRecognitionMethod;
  MOCAP_ASSIGN_OR_RETURN(
      figures->recognised,
      runner.JsonStep("recognize", "analysis: recognise the reconstructed exercises",
                      {"recognize", "--db", Dir(root, "exercises.db"), Dir(root, "performer.htr"),
                       "--method", kRecognitionMethod, "--json"}));
  MOCAP_ASSIGN_OR_RETURN(figures->baseline,
                         runner.JsonStep("recognize_truth", "analysis: the same on the true motion",
                                         {"recognize", "--db", Dir(root, "exercises.db"),
                                          Dir(root, "sim_performer") + "/motion.htr", "--method",
                                          kRecognitionMethod, "--json"}));
  MOCAP_ASSIGN_OR_RETURN(const LoadedMotion true_motion,
                         ReadHtr(root / "sim_performer" / "motion.htr"));
  figures->true_frames = true_motion.motion.num_frames();
  MOCAP_ASSIGN_OR_RETURN(
      figures->true_labels,
      analysis::ReadLabelCsv(root / "sim_performer" / "labels.csv", figures->true_frames));
  return Status::Ok();
}

}  // namespace mocap::apps
