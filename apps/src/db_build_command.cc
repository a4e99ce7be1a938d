#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "analysis_commands.h"
#include "analysis_io.h"
#include "cli_args.h"
#include "cli_output.h"
#include "mocap/core/analysis/listing.h"
#include "mocap/core/analysis/motion_database.h"
#include "mocap/core/analysis/recognition.h"

namespace mocap::apps {
namespace {

using namespace mocap::analysis;  // NOLINT: command wiring reads better unqualified

constexpr std::string_view kCommand = "mocap";

struct BuildArgs {
  std::string db;
  std::vector<std::string> inputs;
  AnalysisInputOptions input;
  std::vector<std::string> labels;      // per input, in order
  std::vector<std::string> labels_csv;  // per input, in order
  std::string label_names;
  int frames_per_label = 12;
  std::optional<double> threshold;
  double quantile = 0.9;
  std::string clustering = "paper";
  double merge = 0.0;
  bool literal = false;
  bool normalize = false;
  bool json = false;
};

Status CheckBuildArgs(const BuildArgs& a) {
  const auto per_input = [&](const std::vector<std::string>& given, const char* flag,
                             const char* hint) {
    return given.empty() || given.size() == a.inputs.size()
               ? Status::Ok()
               : InvalidArgumentError(std::string(flag) + " given " + std::to_string(given.size()) +
                                      " times for " + std::to_string(a.inputs.size()) + " inputs" +
                                      hint);
  };
  MOCAP_RETURN_IF_ERROR(per_input(a.labels, "--labels", " (give one per input, in order)"));
  MOCAP_RETURN_IF_ERROR(per_input(a.labels_csv, "--labels-csv", ""));
  if (!a.labels.empty() && !a.labels_csv.empty()) {
    return InvalidArgumentError("give --labels or --labels-csv, not both");
  }
  if ((!a.labels.empty() || !a.labels_csv.empty()) && a.input.cut()) {
    return InvalidArgumentError(
        "--start-frame/--end-frame cannot be combined with labels (labels cover whole files)");
  }
  if (!a.labels.empty() && a.label_names.empty()) {
    return InvalidArgumentError("--labels needs --label-names FILE");
  }
  return Status::Ok();
}

// Appends the inputs, labelled, to `motions`.
Status ReadInputs(const BuildArgs& a, std::vector<MotionTrajectories>* motions) {
  for (std::size_t i = 0; i < a.inputs.size(); ++i) {
    std::cerr << "mocap: reading " << a.inputs[i] << "\n";
    MOCAP_ASSIGN_OR_RETURN(MotionTrajectories t, LoadAnalysisInput(a.inputs[i], a.input));
    MOCAP_RETURN_IF_ERROR(ReadMotionLabels(a.labels.empty() ? "" : a.labels[i], a.label_names,
                                           a.frames_per_label,
                                           a.labels_csv.empty() ? "" : a.labels_csv[i], &t));
    motions->push_back(std::move(t));
  }
  return Status::Ok();
}

LibraryOptions OptionsOf(const BuildArgs& a) {
  LibraryOptions options = a.literal ? LiteralLibraryOptions() : DefaultLibraryOptions();
  options.threshold = a.threshold;
  options.threshold_quantile = a.quantile;
  options.clustering =
      a.clustering == "leader" ? ClusteringMethod::kLeader : ClusteringMethod::kPaper;
  options.merge_factor = a.merge;
  if (a.normalize) options.dtw.normalize_by_length = true;
  options.progress = [](const std::string& line) { std::cerr << "mocap: " << line << "\n"; };
  return options;
}

int RunDbBuild(const BuildArgs& a) {
  if (Status s = CheckBuildArgs(a); !s.ok()) return Fail(kCommand, s);
  auto motions = LoadDatabaseMotions(a.db);
  if (!motions.ok()) return Fail(kCommand, motions.status());
  const std::size_t existing = motions->size();
  if (Status s = ReadInputs(a, &*motions); !s.ok()) return Fail(kCommand, s);
  if (motions->empty()) return Fail(kCommand, InvalidArgumentError("no motions: give INPUT files"));
  auto library = MotionLibrary::Build(std::move(*motions), OptionsOf(a));
  if (!library.ok()) return Fail(kCommand, library.status());
  const Status saved = SaveMotionLibrary(a.db, *library);
  if (!saved.ok()) return Fail(kCommand, saved.WithContext("database unchanged"));
  const std::size_t total = library->motions().size();
  const std::size_t added = total - existing;
  if (a.json) {
    nlohmann::json j{{"db", a.db}, {"motions", total}, {"added", added}};
    j["references"] = ReferenceNames(*library);
    if (!library->parts().empty()) j["parts"] = PartModelsJson(*library);
    PrintJson(j, "mocap");
    return 0;
  }
  PrintOut("%s: %zu motions (%zu added), references: %zu\n%s", a.db.c_str(), total, added,
           ReferenceNames(*library).size(), PartModelsText(*library).c_str());
  return 0;
}

}  // namespace

void AddDbCommand(CLI::App& app, int* exit_code) {
  CLI::App* db = app.add_subcommand("db", "Motion database (SQLite) of primitives and references");
  db->require_subcommand(1);
  auto a = std::make_shared<BuildArgs>();
  auto threshold = std::make_shared<double>(0.0);
  CLI::App* cmd =
      db->add_subcommand("build",
                         "Add motions (with optional exercise labels) to the database and rebuild "
                         "primitives, transition graphs and reference motions over all it holds");
  cmd->add_option("--db", a->db, "database file (created when absent)")->required();
  cmd->add_option("inputs", a->inputs, "motion files (.htr, .bvh, .amc with --skeleton)")
      ->check(InputFile());
  AddAnalysisInputOptions(cmd, &a->input);
  cmd->add_option("--labels", a->labels,
                  "per input, in order: labels in the CMU mocap6 format (one integer per "
                  "--frames-per-label frames)")
      ->check(InputFile());
  cmd->add_option("--label-names", a->label_names, "names file for --labels (line k = label k)")
      ->check(InputFile());
  cmd->add_option("--frames-per-label", a->frames_per_label, "frames per label in --labels")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--labels-csv", a->labels_csv,
                  "per input, in order: CSV start_frame,end_frame,name (end inclusive)")
      ->check(InputFile());
  cmd->add_option("--threshold", *threshold,
                  "DTW threshold for every part (default: chosen per part from the data)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--quantile", a->quantile,
                  "quantile of nearest-neighbour DTW distances that sets the threshold")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--clustering", a->clustering, "paper (Fig. 6) or leader")
      ->capture_default_str()
      ->check(CLI::IsMember({"paper", "leader"}));
  cmd->add_option("--merge", a->merge,
                  "hierarchical merging of clusters up to MERGE x threshold (0: off)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--literal", a->literal,
                "the paper's literal algorithms (no smoothing or tolerance, raw DTW)");
  cmd->add_flag("--normalize", a->normalize, "length-normalised DTW");
  cmd->add_flag("--json", a->json, "machine-readable summary");
  cmd->callback([=] {
    if (*threshold > 0) a->threshold = *threshold;
    *exit_code = RunDbBuild(*a);
  });
}

}  // namespace mocap::apps
