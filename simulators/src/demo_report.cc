#include "mocap/simulators/demo_report.h"

#include <fmt/format.h>

#include <map>

#include "mocap/core/analysis/evaluation.h"

namespace mocap::simulators {
namespace {

std::string LastLine(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  const auto nl = text.rfind('\n');
  return nl == std::string::npos ? text : text.substr(nl + 1);
}

// The rows of calibration and capture.
std::string CalibrationRows(const DemoFigures& f) {
  std::string rows = fmt::format(
      "| calibration (wand, {} s) | reprojection RMS {:.3f} px, mean ray error {:.3f} mm, grade {} "
      "|\n",
      f.wand_seconds, f.wand.value("rms_reprojection_px", 0.0),
      f.wand.value("mean_ray_error_mm", 0.0), f.wand.value("grade", std::string("?")));
  rows += fmt::format(
      "| calibration vs true rig (after the floor) | worst camera centre {:.3f} mm, orientation "
      "{:.4f} deg |\n",
      f.compare.value("worst_centre_error_mm", 0.0), f.compare.value("worst_angle_error_deg", 0.0));
  rows += fmt::format("| floor (L-frame, {} s) | fit RMS {:.3f} mm over {} frames |\n",
                      f.lframe_seconds, f.floor.value("fit_rms_mm", 0.0),
                      f.floor.value("frames_used", 0));
  rows += fmt::format("| capture | {} |\n", LastLine(f.capture_output));
  return rows;
}

// The rows of reconstruction and its accuracy.
std::string ReconstructionRows(const DemoFigures& f) {
  const nlohmann::json& r = f.reconstruction;
  const nlohmann::json& e = f.evaluation;
  std::string rows = fmt::format(
      "| reconstruction | {} frames, {} labelled points, {} unlabelled, {} tracks, {:.1f} s |\n",
      r.value("frames", 0), r.value("labelled_points", 0), r.value("unlabelled_points", 0),
      r.value("tracks", 0), r.value("seconds", 0.0));
  rows += fmt::format("| 3-D marker error | RMS {:.3f} mm (95% {:.3f}, max {:.3f}) |\n",
                      e.value("rms_error_mm", 0.0), e.value("p95_error_mm", 0.0),
                      e.value("max_error_mm", 0.0));
  rows += fmt::format("| reconstructed | {:.3f}% of marker samples seen by 2+ cameras |\n",
                      e.value("reconstructed_percent", 0.0));
  rows += fmt::format("| labelling | {:.3f}% correct, {} ghost markers |\n",
                      e.value("labelled_correct_percent", 0.0), e.value("ghosts", 0));
  if (e.contains("joint_angles")) {
    for (const auto& a : e["joint_angles"]) {
      if (a.value("segment", std::string()) == "all") {
        rows +=
            fmt::format("| skeleton | joint angle RMS {:.2f} deg (max {:.2f}) over all joints |\n",
                        a.value("rms_deg", 0.0), a.value("max_deg", 0.0));
      }
    }
  }
  return rows;
}

// The recognition rows, then the table per exercise.
std::string RecognitionRows(const DemoFigures& f) {
  const analysis::Recognition solved =
      PrintedRecognition(f.recognised, f.evaluation.at("frame_offset").get<int>());
  const analysis::Recognition truth = PrintedRecognition(f.baseline, 0);
  std::string rows = fmt::format(
      "| recognition (solved HTR, `{}` method) | {:.1f}% of exercise frames labelled right |\n",
      f.recognition_method, 100.0 * analysis::FrameAccuracy(solved, f.true_labels, f.true_frames));
  rows += fmt::format("| recognition (true motion) | {:.1f}% |\n\n",
                      100.0 * analysis::FrameAccuracy(truth, f.true_labels, f.true_frames));
  rows += "| exercise | solved % | true motion % |\n|---|---|---|\n";
  const std::map<std::string, double> solved_by_label =
      analysis::FrameAccuracyByLabel(solved, f.true_labels, f.true_frames);
  const std::map<std::string, double> truth_by_label =
      analysis::FrameAccuracyByLabel(truth, f.true_labels, f.true_frames);
  for (const auto& [name, fraction] : solved_by_label) {
    rows += fmt::format("| {} | {:.1f} | {:.1f} |\n", name, 100.0 * fraction,
                        100.0 * truth_by_label.at(name));
  }
  return rows;
}

}  // namespace

analysis::Recognition PrintedRecognition(const nlohmann::json& printed, int offset_frames) {
  analysis::Recognition recognition;
  for (const auto& i : printed.at("intervals")) {
    recognition.intervals.push_back({{i.at("start_frame").get<int>() + offset_frames,
                                      i.at("end_frame").get<int>() + 1 + offset_frames},
                                     i.at("label").get<std::string>()});
  }
  return recognition;
}

std::string DemoReportMarkdown(const DemoFigures& figures) {
  std::string report = "# mocap demo report\n\n";
  report += fmt::format(
      "Simulated six-camera session, seed {}, {} sync; every stage as the `mocap` "
      "command it names (logs in `logs/`).\n\n",
      figures.seed, figures.sync);
  report += "| stage | figure |\n|---|---|\n";
  report += CalibrationRows(figures);
  report += ReconstructionRows(figures);
  report += RecognitionRows(figures);
  report += "\nStage times:\n\n";
  double total = 0.0;
  for (const auto& [what, seconds] : figures.stage_seconds) {
    report += fmt::format("- {}: {:.1f} s\n", what, seconds);
    total += seconds;
  }
  report += fmt::format("- total: {:.1f} s\n", total);
  return report;
}

}  // namespace mocap::simulators
