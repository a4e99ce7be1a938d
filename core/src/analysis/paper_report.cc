#include "mocap/core/analysis/paper_report.h"

#include <cstdio>
#include <vector>

#include "mocap/core/analysis/evaluation.h"
#include "mocap/core/analysis/listing.h"

namespace mocap::analysis {
namespace {

void AppendTable1(const MotionLibrary& library, PaperReport* report) {
  std::string& md = report->markdown;
  md +=
      "## Table 1: clustering\n\nPurity: share of labelled segments that carry their "
      "cluster's majority exercise label (the paper judged errors by eye).\n\n";
  md += "| part | N_S segments | N_C clusters | impure clusters | purity % | threshold |\n";
  md += "|---|---|---|---|---|---|\n";
  for (const ClusteringRow& r : ClusteringTable(library)) {
    char line[256];
    std::snprintf(line, sizeof(line), "| %s | %d | %d | %d | %.1f | %.4g |\n",
                  std::string(BodyPartName(r.part)).c_str(), r.segments, r.clusters, r.impure,
                  100 * r.purity, r.threshold);
    md += line;
    report->json["table1"].push_back({{"part", std::string(BodyPartName(r.part))},
                                      {"segments", r.segments},
                                      {"clusters", r.clusters},
                                      {"impure", r.impure},
                                      {"purity", r.purity},
                                      {"threshold", r.threshold}});
  }
}

Status AppendTable2(const MotionLibrary& library, const MotionTrajectories& test,
                    PaperReport* report) {
  MOCAP_ASSIGN_OR_RETURN(const std::vector<IndexingRow> rows, IndexingTable(library, test));
  std::string& md = report->markdown;
  md += "\n## Table 2: automatic indexing of the held-out motion\n\n";
  md += "R_B (trained): R_B over the segments whose exercise the library has as a reference.\n\n";
  md +=
      "| part | N_Seg | N_A | R_A % | N_B | R_B % | R_B (trained) % "
      "|\n|---|---|---|---|---|---|---|\n";
  for (const IndexingRow& r : rows) {
    char line[256];
    std::snprintf(line, sizeof(line), "| %s | %d | %d | %.1f | %d | %.1f | %.1f |\n",
                  std::string(BodyPartName(r.part)).c_str(), r.segments, r.known_before,
                  r.rate_before(), r.known_after, r.rate_after(), r.rate_after_trained());
    md += line;
    report->json["table2"].push_back({{"part", std::string(BodyPartName(r.part))},
                                      {"n_seg", r.segments},
                                      {"n_a", r.known_before},
                                      {"r_a", r.rate_before()},
                                      {"n_b", r.known_after},
                                      {"r_b", r.rate_after()},
                                      {"r_b_trained", r.rate_after_trained()}});
  }
  return Status::Ok();
}

// One row of the recognition table; the nearest-reference result is kept
// for the symbol-table plot.
Status AppendRecognitionRow(const MotionLibrary& library, const MotionTrajectories& test,
                            const std::vector<std::string>& names, RecognitionMethod method,
                            PaperReport* report) {
  MOCAP_ASSIGN_OR_RETURN(SymbolTable table, library.Index(test));
  RecognitionOptions options;
  options.method = method;
  MOCAP_ASSIGN_OR_RETURN(Recognition result, Recognize(library, std::move(table), test.num_frames,
                                                       test.frame_rate_hz, options));
  const RecognitionScores scores = ScoreRecognition(result, test.labels, names, test.num_frames);
  char line[160];
  std::snprintf(line, sizeof(line), "| %s | %.1f | %.1f | %.1f |\n",
                std::string(RecognitionMethodName(method)).c_str(), 100 * scores.all_frames,
                100 * scores.known_exercises, 100 * scores.open_set);
  report->markdown += line;
  report->json["recognition"][std::string(RecognitionMethodName(method))] = {
      {"all_frames", scores.all_frames},
      {"known_exercises", scores.known_exercises},
      {"open_set", scores.open_set},
      {"labelled_frames", scores.labelled_frames},
      {"known_frames", scores.known_frames}};
  if (method == RecognitionMethod::kNearestReference) report->recognition = std::move(result);
  return Status::Ok();
}

Status AppendRecognition(const MotionLibrary& library, const MotionTrajectories& test,
                         PaperReport* report) {
  if (test.labels.empty()) return Status::Ok();
  const std::vector<std::string> names = ReferenceNames(library);
  if (names.empty()) {
    report->markdown +=
        "\n## Recognition\n\nThe library has no labelled motions: nothing to recognise "
        "against.\n";
    return Status::Ok();
  }
  report->markdown +=
      "\n## Recognition (per-frame accuracy against the labels)\n\n"
      "All frames: every labelled frame. Known exercises: frames whose exercise the "
      "library has as a reference. Open set: all frames, where a frame of an exercise the "
      "library lacks counts as right when labelled unknown.\n\n"
      "| method | all frames % | known exercises % | open set % |\n|---|---|---|---|\n";
  for (RecognitionMethod method :
       {RecognitionMethod::kLiteral, RecognitionMethod::kWindowedLikelihood,
        RecognitionMethod::kNearestReference}) {
    MOCAP_RETURN_IF_ERROR(AppendRecognitionRow(library, test, names, method, report));
  }
  return Status::Ok();
}

}  // namespace

Result<PaperReport> BuildPaperReport(const MotionLibrary& library, const MotionTrajectories& test,
                                     std::string_view db_name, std::string_view test_name) {
  PaperReport report;
  report.json["db"] = std::string(db_name);
  report.json["test"] = std::string(test_name);
  std::string& md = report.markdown;
  md = "# The paper's experiments on our data\n\n";
  md += "Library: `" + std::string(db_name) + "` (" + std::to_string(library.motions().size()) +
        " motions); held-out motion: `" + std::string(test_name) + "` (" +
        std::to_string(test.num_frames) + " frames).\n\n";
  AppendTable1(library, &report);
  MOCAP_RETURN_IF_ERROR(AppendTable2(library, test, &report));
  MOCAP_RETURN_IF_ERROR(AppendRecognition(library, test, &report));
  MOCAP_ASSIGN_OR_RETURN(report.repaired, library.Index(test));
  RepairTable(library, &report.repaired);
  md += "\n## Plots\n\n![segmented trajectory](" + std::string(kSegmentedTrajectoryPlot) +
        ")\n\n![symbol table](" + std::string(kSymbolTablePlot) + ")\n";
  return report;
}

}  // namespace mocap::analysis
