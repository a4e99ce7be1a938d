#include "report_command.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "analysis_io.h"
#include "cli_args.h"
#include "cli_output.h"
#include "mocap/core/analysis/evaluation.h"
#include "mocap/core/analysis/labels.h"
#include "mocap/core/analysis/motion_database.h"
#include "mocap/core/analysis/recognition.h"
#include "mocap/core/file_io.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;
using namespace mocap::analysis;  // NOLINT: report wiring

struct ReportArgs {
  std::string db;
  std::string test;
  AnalysisInputOptions input;
  std::string test_labels;
  std::string test_labels_csv;
  std::string label_names;
  int frames_per_label = 12;
  std::string out_dir;
  bool json = false;
};

constexpr std::string_view kCommand = "mocap";

cv::Scalar SymbolColour(int symbol) {
  if (symbol == kUnknownSymbol) return {0, 0, 0};
  // Golden-angle hues: neighbouring symbols get distinct colours.
  const double hue = std::fmod(symbol * 137.508, 360.0) / 2.0;
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue, 200, 230));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return {static_cast<double>(c[0]), static_cast<double>(c[1]), static_cast<double>(c[2])};
}

cv::Scalar LabelColour(const std::string& label, const std::vector<std::string>& names) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == label) return SymbolColour(static_cast<int>(i) * 3 + 1);
  }
  return {60, 60, 60};
}

// The paper's Fig. 5: one part's trajectory with its breakpoints and symbols.
bool PlotSegmentedTrajectory(const MotionTrajectories& motion, const SymbolSequence& sequence,
                             int max_frames, const std::string& path) {
  const PointSequence& p = motion.parts[static_cast<int>(sequence.part)];
  const int n = std::min<int>(static_cast<int>(p.rows()), max_frames);
  if (n < 2) return false;
  const int width = 1400, height = 520, left = 60, top = 40, plot_h = 420;
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const double x_scale = static_cast<double>(width - left - 20) / (n - 1);
  const cv::Scalar axis_colours[3] = {{40, 40, 200}, {40, 160, 40}, {200, 80, 40}};
  for (int axis = 0; axis < 3; ++axis) {
    const double lo = p.col(axis).head(n).minCoeff();
    const double hi = p.col(axis).head(n).maxCoeff();
    const double span = std::max(1e-9, hi - lo);
    std::vector<cv::Point> line;
    for (int f = 0; f < n; ++f) {
      line.emplace_back(left + static_cast<int>(f * x_scale),
                        top + plot_h - static_cast<int>((p(f, axis) - lo) / span * plot_h));
    }
    cv::polylines(image, line, false, axis_colours[axis], 2, cv::LINE_AA);
  }
  for (std::size_t k = 0; k < sequence.segments.size(); ++k) {
    const FrameRange& r = sequence.segments[k];
    if (r.begin >= n) break;
    const int x = left + static_cast<int>(r.begin * x_scale);
    cv::line(image, {x, top}, {x, top + plot_h}, {150, 150, 150}, 1);
    const std::string symbol =
        sequence.symbols[k] == kUnknownSymbol ? "?" : std::to_string(sequence.symbols[k]);
    const int mid = left + static_cast<int>((r.begin + std::min(r.end, n)) / 2.0 * x_scale);
    cv::putText(image, symbol, {mid - 6, top - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                SymbolColour(sequence.symbols[k]), 1, cv::LINE_AA);
  }
  cv::putText(image,
              std::string(BodyPartName(sequence.part)) + " of " + motion.name +
                  " (x red, y green, z blue, each scaled to fit; lines: breakpoints; numbers: "
                  "symbols)",
              {left, height - 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  return cv::imwrite(path, image);
}

// The symbol table (Fig. 12): one row per part over time, plus the true and
// recognised labels.
bool PlotSymbolTable(const MotionTrajectories& motion, const SymbolTable& table,
                     const Recognition& recognition, const std::vector<std::string>& names,
                     const std::string& path) {
  const int n = motion.num_frames;
  const int left = 130, row_h = 26, width = 1500;
  const int rows = static_cast<int>(table.parts.size()) + 2;
  cv::Mat image(rows * row_h + 50, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const double x_scale = static_cast<double>(width - left - 10) / n;
  auto band = [&](int row, int begin, int end, const cv::Scalar& colour) {
    cv::rectangle(image, {left + static_cast<int>(begin * x_scale), row * row_h + 4},
                  {left + static_cast<int>(end * x_scale), row * row_h + row_h - 2}, colour,
                  cv::FILLED);
  };
  auto caption = [&](int row, const std::string& text) {
    cv::putText(image, text, {6, row * row_h + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1,
                cv::LINE_AA);
  };
  caption(0, "labels");
  for (const LabelInterval& l : motion.labels)
    band(0, l.frames.begin, l.frames.end, LabelColour(l.name, names));
  caption(1, "recognised");
  for (const RecognizedInterval& i : recognition.intervals) {
    band(1, i.frames.begin, i.frames.end, LabelColour(i.label, names));
  }
  for (std::size_t p = 0; p < table.parts.size(); ++p) {
    const SymbolSequence& s = table.parts[p];
    caption(static_cast<int>(p) + 2, std::string(BodyPartName(s.part)));
    for (std::size_t k = 0; k < s.segments.size(); ++k) {
      band(static_cast<int>(p) + 2, s.segments[k].begin, s.segments[k].end,
           SymbolColour(s.symbols[k]));
    }
  }
  int x = left;
  for (const std::string& name : names) {
    cv::rectangle(image, {x, rows * row_h + 20}, {x + 14, rows * row_h + 34},
                  LabelColour(name, names), cv::FILLED);
    cv::putText(image, name, {x + 18, rows * row_h + 32}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0},
                1, cv::LINE_AA);
    x += 30 + 9 * static_cast<int>(name.size());
  }
  cv::putText(image, "grey: unknown or not a reference; black: unknown symbol",
              {x + 20, rows * row_h + 32}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1,
              cv::LINE_AA);
  return cv::imwrite(path, image);
}

int RunReport(const ReportArgs& a) {
  auto library = LoadMotionLibrary(a.db);
  if (!library.ok()) return Fail(kCommand, library.status());
  if (!a.test_labels.empty() && !a.test_labels_csv.empty()) {
    return Fail(kCommand,
                InvalidArgumentError("give --test-labels or --test-labels-csv, not both"));
  }
  if ((!a.test_labels.empty() || !a.test_labels_csv.empty()) && a.input.cut()) {
    return Fail(kCommand, InvalidArgumentError(
                              "--start-frame/--end-frame cannot be combined with test labels"));
  }
  auto test = LoadAnalysisInput(a.test, a.input, library->options().trajectory_frame);
  if (!test.ok()) return Fail(kCommand, test.status());
  if (!a.test_labels.empty()) {
    if (a.label_names.empty())
      return Fail(kCommand, InvalidArgumentError("--test-labels needs --label-names"));
    auto labels =
        ReadFrameLabels(a.test_labels, a.label_names, a.frames_per_label, test->num_frames);
    if (!labels.ok()) return Fail(kCommand, labels.status());
    test->labels = std::move(*labels);
  } else if (!a.test_labels_csv.empty()) {
    auto labels = ReadLabelCsv(a.test_labels_csv, test->num_frames);
    if (!labels.ok()) return Fail(kCommand, labels.status());
    test->labels = std::move(*labels);
  }
  std::error_code ec;
  fs::create_directories(a.out_dir, ec);
  if (ec) return Fail(kCommand, IoError(a.out_dir + ": " + ec.message()));

  const std::vector<ClusteringRow> table1 = ClusteringTable(*library);
  auto table2 = IndexingTable(*library, *test);
  if (!table2.ok()) return Fail(kCommand, table2.status());
  nlohmann::json j;
  j["db"] = a.db;
  j["test"] = a.test;
  std::string md = "# The paper's experiments on our data\n\n";
  md += "Library: `" + a.db + "` (" + std::to_string(library->motions().size()) +
        " motions); held-out motion: `" + a.test + "` (" + std::to_string(test->num_frames) +
        " frames).\n\n";
  md +=
      "## Table 1: clustering\n\nPurity: share of labelled segments that carry their "
      "cluster's majority exercise label (the paper judged errors by eye).\n\n";
  md += "| part | N_S segments | N_C clusters | impure clusters | purity % | threshold |\n";
  md += "|---|---|---|---|---|---|\n";
  for (const ClusteringRow& r : table1) {
    char line[256];
    std::snprintf(line, sizeof(line), "| %s | %d | %d | %d | %.1f | %.4g |\n",
                  std::string(BodyPartName(r.part)).c_str(), r.segments, r.clusters, r.impure,
                  100 * r.purity, r.threshold);
    md += line;
    j["table1"].push_back({{"part", std::string(BodyPartName(r.part))},
                           {"segments", r.segments},
                           {"clusters", r.clusters},
                           {"impure", r.impure},
                           {"purity", r.purity},
                           {"threshold", r.threshold}});
  }
  md += "\n## Table 2: automatic indexing of the held-out motion\n\n";
  md += "R_B (trained): R_B over the segments whose exercise the library has as a reference.\n\n";
  md +=
      "| part | N_Seg | N_A | R_A % | N_B | R_B % | R_B (trained) % "
      "|\n|---|---|---|---|---|---|---|\n";
  for (const IndexingRow& r : *table2) {
    char line[256];
    std::snprintf(line, sizeof(line), "| %s | %d | %d | %.1f | %d | %.1f | %.1f |\n",
                  std::string(BodyPartName(r.part)).c_str(), r.segments, r.known_before,
                  r.rate_before(), r.known_after, r.rate_after(), r.rate_after_trained());
    md += line;
    j["table2"].push_back({{"part", std::string(BodyPartName(r.part))},
                           {"n_seg", r.segments},
                           {"n_a", r.known_before},
                           {"r_a", r.rate_before()},
                           {"n_b", r.known_after},
                           {"r_b", r.rate_after()},
                           {"r_b_trained", r.rate_after_trained()}});
  }
  const std::vector<std::string> names = ReferenceNames(*library);
  Recognition shown;
  if (!test->labels.empty() && names.empty()) {
    md +=
        "\n## Recognition\n\nThe library has no labelled motions: nothing to recognise "
        "against.\n";
  }
  if (!test->labels.empty() && !names.empty()) {
    md +=
        "\n## Recognition (per-frame accuracy against the labels)\n\n"
        "All frames: every labelled frame. Known exercises: frames whose exercise the "
        "library has as a reference. Open set: all frames, where a frame of an exercise the "
        "library lacks counts as right when labelled unknown.\n\n"
        "| method | all frames % | known exercises % | open set % |\n|---|---|---|---|\n";
    for (RecognitionMethod method :
         {RecognitionMethod::kLiteral, RecognitionMethod::kWindowedLikelihood,
          RecognitionMethod::kNearestReference}) {
      auto table = library->Index(*test);
      if (!table.ok()) return Fail(kCommand, table.status());
      RecognitionOptions options;
      options.method = method;
      auto result =
          Recognize(*library, std::move(*table), test->num_frames, test->frame_rate_hz, options);
      if (!result.ok()) return Fail(kCommand, result.status());
      const RecognitionScores scores =
          ScoreRecognition(*result, test->labels, names, test->num_frames);
      char line[160];
      std::snprintf(line, sizeof(line), "| %s | %.1f | %.1f | %.1f |\n",
                    std::string(RecognitionMethodName(method)).c_str(), 100 * scores.all_frames,
                    100 * scores.known_exercises, 100 * scores.open_set);
      md += line;
      j["recognition"][std::string(RecognitionMethodName(method))] = {
          {"all_frames", scores.all_frames},
          {"known_exercises", scores.known_exercises},
          {"open_set", scores.open_set},
          {"labelled_frames", scores.labelled_frames},
          {"known_frames", scores.known_frames}};
      if (method == RecognitionMethod::kNearestReference) shown = *result;
    }
  }
  auto table = library->Index(*test);
  if (!table.ok()) return Fail(kCommand, table.status());
  for (SymbolSequence& s : table->parts) RepairWithTransitions(*library->FindPart(s.part), &s);
  const std::string fig5 = (fs::path(a.out_dir) / "segmented_trajectory.png").string();
  const std::string symbols = (fs::path(a.out_dir) / "symbol_table.png").string();
  md +=
      "\n## Plots\n\n![segmented trajectory](segmented_trajectory.png)\n\n"
      "![symbol table](symbol_table.png)\n";
  if (!PlotSegmentedTrajectory(*test, table->parts.front(),
                               static_cast<int>(10 * test->frame_rate_hz), fig5) ||
      !PlotSymbolTable(*test, *table, shown, names, symbols)) {
    return Fail(kCommand, IoError(a.out_dir + ": cannot write the plots"));
  }
  for (const auto& [name, text] :
       {std::pair{"report.md", md}, std::pair{"report.json", JsonFileText(j, "mocap report")}}) {
    if (Status s = WriteFileAtomically(fs::path(a.out_dir) / name, text); !s.ok())
      return Fail(kCommand, s);
  }
  if (a.json) {
    PrintJson(j, "mocap report");
  } else {
    std::cout << md;
  }
  return 0;
}

}  // namespace

void AddReportCommand(CLI::App& app, int* exit_code) {
  CLI::App* report = app.add_subcommand("report", "Reports");
  report->require_subcommand(1);
  auto a = std::make_shared<ReportArgs>();
  CLI::App* cmd = report->add_subcommand(
      "paper",
      "The paper's Table 1 and Table 2 and recognition accuracy on our data, as "
      "Markdown plus plots");
  cmd->add_option("--db", a->db, "motion database built with mocap db build")->required();
  cmd->add_option("--test", a->test, "held-out motion to index and recognise")
      ->required()
      ->check(InputFile());
  AddAnalysisInputOptions(cmd, &a->input);
  cmd->add_option("--test-labels", a->test_labels, "labels of the held-out motion (mocap6 format)")
      ->check(InputFile());
  cmd->add_option("--label-names", a->label_names, "names file for --test-labels")
      ->check(InputFile());
  cmd->add_option("--frames-per-label", a->frames_per_label, "frames per label")
      ->capture_default_str();
  cmd->add_option("--test-labels-csv", a->test_labels_csv, "labels as start_frame,end_frame,name")
      ->check(InputFile());
  cmd->add_option("-o,--output", a->out_dir, "output folder")->required();
  cmd->add_flag("--json", a->json, "print the figures as JSON");
  cmd->callback([=] { *exit_code = RunReport(*a); });
}

}  // namespace mocap::apps
