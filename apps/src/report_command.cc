#include "report_command.h"

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "analysis_io.h"
#include "cli_args.h"
#include "cli_output.h"
#include "figure_png.h"
#include "mocap/core/analysis/motion_database.h"
#include "mocap/core/analysis/paper_report.h"
#include "mocap/core/analysis/report_figures.h"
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

Status CheckLabelArgs(const ReportArgs& a) {
  if (!a.test_labels.empty() && !a.test_labels_csv.empty()) {
    return InvalidArgumentError("give --test-labels or --test-labels-csv, not both");
  }
  if ((!a.test_labels.empty() || !a.test_labels_csv.empty()) && a.input.cut()) {
    return InvalidArgumentError("--start-frame/--end-frame cannot be combined with test labels");
  }
  return Status::Ok();
}

// The plots, the Markdown and the JSON into the output folder.
Status WriteReport(const std::string& out_dir, const MotionTrajectories& test,
                   const MotionLibrary& library, const PaperReport& report) {
  const std::optional<Figure> fig5 = SegmentedTrajectoryFigure(
      test, report.repaired.parts.front(), static_cast<int>(10 * test.frame_rate_hz));
  const Figure symbols =
      SymbolTableFigure(test, report.repaired, report.recognition, ReferenceNames(library));
  if (!fig5 || !WriteFigurePng(*fig5, (fs::path(out_dir) / kSegmentedTrajectoryPlot).string()) ||
      !WriteFigurePng(symbols, (fs::path(out_dir) / kSymbolTablePlot).string())) {
    return IoError(out_dir + ": cannot write the plots");
  }
  for (const auto& [name, text] :
       {std::pair{"report.md", report.markdown},
        std::pair{"report.json", JsonFileText(report.json, "mocap report")}}) {
    MOCAP_RETURN_IF_ERROR(WriteFileAtomically(fs::path(out_dir) / name, text));
  }
  return Status::Ok();
}

int RunReport(const ReportArgs& a) {
  auto library = LoadMotionLibrary(a.db);
  if (!library.ok()) return Fail(kCommand, library.status());
  if (Status s = CheckLabelArgs(a); !s.ok()) return Fail(kCommand, s);
  auto test = LoadAnalysisInput(a.test, a.input, library->options().trajectory_frame);
  if (!test.ok()) return Fail(kCommand, test.status());
  if (!a.test_labels.empty() && a.label_names.empty()) {
    return Fail(kCommand, InvalidArgumentError("--test-labels needs --label-names"));
  }
  if (Status s = ReadMotionLabels(a.test_labels, a.label_names, a.frames_per_label,
                                  a.test_labels_csv, &*test);
      !s.ok()) {
    return Fail(kCommand, s);
  }
  std::error_code ec;
  fs::create_directories(a.out_dir, ec);
  if (ec) return Fail(kCommand, IoError(a.out_dir + ": " + ec.message()));
  auto report = BuildPaperReport(*library, *test, a.db, a.test);
  if (!report.ok()) return Fail(kCommand, report.status());
  if (Status s = WriteReport(a.out_dir, *test, *library, *report); !s.ok()) {
    return Fail(kCommand, s);
  }
  if (a.json) {
    PrintJson(report->json, "mocap report");
  } else {
    std::cout << report->markdown;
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
