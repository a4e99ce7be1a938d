#include "analysis_commands.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "analysis_io.h"
#include "cli_args.h"
#include "cli_output.h"
#include "mocap/core/analysis/labels.h"
#include "mocap/core/analysis/motion_database.h"
#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/analysis/recognition.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;
using namespace mocap::analysis;  // NOLINT: command wiring reads better unqualified

constexpr std::string_view kCommand = "mocap";

// --- db build -----------------------------------------------------------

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

int RunDbBuild(const BuildArgs& a) {
  if (!a.labels.empty() && a.labels.size() != a.inputs.size()) {
    return Fail(kCommand, InvalidArgumentError("--labels given " + std::to_string(a.labels.size()) +
                                               " times for " + std::to_string(a.inputs.size()) +
                                               " inputs (give one per input, in order)"));
  }
  if (!a.labels_csv.empty() && a.labels_csv.size() != a.inputs.size()) {
    return Fail(kCommand,
                InvalidArgumentError("--labels-csv given " + std::to_string(a.labels_csv.size()) +
                                     " times for " + std::to_string(a.inputs.size()) + " inputs"));
  }
  if (!a.labels.empty() && !a.labels_csv.empty()) {
    return Fail(kCommand, InvalidArgumentError("give --labels or --labels-csv, not both"));
  }
  if ((!a.labels.empty() || !a.labels_csv.empty()) && a.input.cut()) {
    return Fail(
        kCommand,
        InvalidArgumentError(
            "--start-frame/--end-frame cannot be combined with labels (labels cover whole files)"));
  }
  if (!a.labels.empty() && a.label_names.empty()) {
    return Fail(kCommand, InvalidArgumentError("--labels needs --label-names FILE"));
  }
  auto motions = LoadDatabaseMotions(a.db);
  if (!motions.ok()) return Fail(kCommand, motions.status());
  const std::size_t existing = motions->size();
  for (std::size_t i = 0; i < a.inputs.size(); ++i) {
    std::cerr << "mocap: reading " << a.inputs[i] << "\n";
    auto t = LoadAnalysisInput(a.inputs[i], a.input);
    if (!t.ok()) return Fail(kCommand, t.status());
    if (!a.labels.empty()) {
      auto labels = ReadFrameLabels(a.labels[i], a.label_names, a.frames_per_label, t->num_frames);
      if (!labels.ok()) return Fail(kCommand, labels.status());
      t->labels = std::move(*labels);
    } else if (!a.labels_csv.empty()) {
      auto labels = ReadLabelCsv(a.labels_csv[i], t->num_frames);
      if (!labels.ok()) return Fail(kCommand, labels.status());
      t->labels = std::move(*labels);
    }
    motions->push_back(std::move(*t));
  }
  if (motions->empty()) return Fail(kCommand, InvalidArgumentError("no motions: give INPUT files"));
  LibraryOptions options = a.literal ? LiteralLibraryOptions() : DefaultLibraryOptions();
  options.threshold = a.threshold;
  options.threshold_quantile = a.quantile;
  options.clustering =
      a.clustering == "leader" ? ClusteringMethod::kLeader : ClusteringMethod::kPaper;
  options.merge_factor = a.merge;
  if (a.normalize) options.dtw.normalize_by_length = true;
  options.progress = [](const std::string& line) { std::cerr << "mocap: " << line << "\n"; };
  auto library = MotionLibrary::Build(std::move(*motions), options);
  if (!library.ok()) return Fail(kCommand, library.status());
  const Status saved = SaveMotionLibrary(a.db, *library);
  if (!saved.ok()) return Fail(kCommand, saved.WithContext("database unchanged"));
  nlohmann::json j;
  j["db"] = a.db;
  j["motions"] = library->motions().size();
  j["added"] = library->motions().size() - existing;
  j["references"] = ReferenceNames(*library);
  for (const PartModel& p : library->parts()) {
    j["parts"].push_back({{"part", std::string(BodyPartName(p.part))},
                          {"segments", p.segments.size()},
                          {"primitives", p.num_symbols},
                          {"threshold", p.threshold},
                          {"transitions", p.transitions.size()}});
  }
  if (a.json) {
    PrintJson(j, "mocap");
  } else {
    PrintOut("%s: %zu motions (%zu added), references: %zu\n", a.db.c_str(),
             library->motions().size(), library->motions().size() - existing,
             j["references"].size());
    for (const auto& p : j["parts"]) {
      PrintOut("  %-12s %5d segments %4d primitives  T=%.4g\n",
               p["part"].get<std::string>().c_str(), p["segments"].get<int>(),
               p["primitives"].get<int>(), p["threshold"].get<double>());
    }
  }
  return 0;
}

// --- index ----------------------------------------------------------------

nlohmann::json SequenceJson(const SymbolSequence& s, int offset) {
  nlohmann::json symbols = nlohmann::json::array();
  for (std::size_t k = 0; k < s.symbols.size(); ++k) {
    symbols.push_back({{"begin_frame", s.segments[k].begin + offset},
                       {"end_frame", s.segments[k].end - 1 + offset},
                       {"symbol", s.symbols[k] == kUnknownSymbol ? nlohmann::json("?")
                                                                 : nlohmann::json(s.symbols[k])}});
  }
  return symbols;
}

std::string SequenceText(const SymbolSequence& s) {
  std::string out;
  for (int symbol : s.symbols) {
    out += (out.empty() ? "" : " ") +
           (symbol == kUnknownSymbol ? std::string("?") : std::to_string(symbol));
  }
  return out;
}

int RunIndex(const std::string& db, const std::string& input, const AnalysisInputOptions& in,
             bool json) {
  auto library = LoadMotionLibrary(db);
  if (!library.ok()) return Fail(kCommand, library.status());
  auto motion = LoadAnalysisInput(input, in, library->options().trajectory_frame);
  if (!motion.ok()) return Fail(kCommand, motion.status());
  auto table = library->Index(*motion);
  if (!table.ok()) return Fail(kCommand, table.status());
  nlohmann::json j;
  j["input"] = input;
  j["frames"] = motion->num_frames;
  j["start_frame"] = in.start_frame;
  for (SymbolSequence& sequence : table->parts) {
    const PartModel* model = library->FindPart(sequence.part);
    const int unknown_before = sequence.CountUnknown();
    SymbolSequence repaired = sequence;
    RepairWithTransitions(*model, &repaired);
    const int n = static_cast<int>(sequence.symbols.size());
    if (json) {
      j["parts"].push_back({{"part", std::string(BodyPartName(sequence.part))},
                            {"segments", n},
                            {"unknown_before_repair", unknown_before},
                            {"unknown_after_repair", repaired.CountUnknown()},
                            {"before", SequenceJson(sequence, in.start_frame)},
                            {"after", SequenceJson(repaired, in.start_frame)}});
    } else {
      PrintOut("%-12s %4d segments, unknown %d -> %d after repair\n  before: %s\n  after:  %s\n",
               std::string(BodyPartName(sequence.part)).c_str(), n, unknown_before,
               repaired.CountUnknown(), SequenceText(sequence).c_str(),
               SequenceText(repaired).c_str());
    }
  }
  if (json) PrintJson(j, "mocap");
  return 0;
}

// --- recognize --------------------------------------------------------------

Result<std::vector<BodyPart>> ParseParts(const std::string& list) {
  std::vector<BodyPart> parts;
  std::size_t start = 0;
  while (start <= list.size() && !list.empty()) {
    const std::size_t comma = list.find(',', start);
    const std::string name =
        list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    auto part = ParseBodyPart(name);
    if (!part) {
      std::string valid;
      for (int i = 0; i < kNumBodyParts; ++i) {
        valid += (i ? ", " : "") + std::string(BodyPartName(static_cast<BodyPart>(i)));
      }
      return InvalidArgumentError("unknown body part '" + name + "' (valid: " + valid + ")");
    }
    parts.push_back(*part);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return parts;
}

int RunRecognize(const std::string& db, const std::string& input, const AnalysisInputOptions& in,
                 const std::string& parts_list, const std::string& method, bool json) {
  auto library = LoadMotionLibrary(db);
  if (!library.ok()) return Fail(kCommand, library.status());
  auto motion = LoadAnalysisInput(input, in, library->options().trajectory_frame);
  if (!motion.ok()) return Fail(kCommand, motion.status());
  RecognitionOptions options;
  auto parts = ParseParts(parts_list);
  if (!parts.ok()) return Fail(kCommand, parts.status());
  options.parts = *parts;
  options.method = method == "literal"   ? RecognitionMethod::kLiteral
                   : method == "symbols" ? RecognitionMethod::kWindowedLikelihood
                                         : RecognitionMethod::kNearestReference;
  auto table = library->Index(*motion);
  if (!table.ok()) return Fail(kCommand, table.status());
  auto result =
      Recognize(*library, std::move(*table), motion->num_frames, motion->frame_rate_hz, options);
  if (!result.ok()) return Fail(kCommand, result.status());
  if (json) {
    nlohmann::json j;
    const int o = in.start_frame;  // frames as in the source file
    j["input"] = input;
    j["frames"] = motion->num_frames;
    j["method"] = std::string(RecognitionMethodName(options.method));
    j["intervals"] = nlohmann::json::array();
    for (const RecognizedInterval& i : result->intervals) {
      j["intervals"].push_back({{"start_frame", i.frames.begin + o},
                                {"end_frame", i.frames.end - 1 + o},
                                {"label", i.label}});
    }
    j["boundaries"] = nlohmann::json::array();
    for (const FrameRange& b : result->boundaries) {
      j["boundaries"].push_back({{"start_frame", b.begin + o}, {"end_frame", b.end - 1 + o}});
    }
    PrintJson(j, "mocap");
    return 0;
  }
  const int o = in.start_frame;
  for (const RecognizedInterval& i : result->intervals) {
    PrintOut("%6d-%-6d %7.2f-%-7.2f s  %s\n", i.frames.begin + o, i.frames.end - 1 + o,
             (i.frames.begin + o) / motion->frame_rate_hz,
             (i.frames.end + o) / motion->frame_rate_hz, i.label.c_str());
  }
  PrintOut("%zu motion boundaries (unknown symbols left in %s)\n", result->boundaries.size(),
           options.parts.size() == 1 ? "the part" : ">= 2 parts");
  return 0;
}

// --- search ---------------------------------------------------------------

int RunSearch(const std::string& db, const std::string& input, const AnalysisInputOptions& in,
              int top, bool json) {
  auto library = LoadMotionLibrary(db);
  if (!library.ok()) return Fail(kCommand, library.status());
  auto query = LoadAnalysisInput(input, in, library->options().trajectory_frame);
  if (!query.ok()) return Fail(kCommand, query.status());
  auto table = library->Index(*query);
  if (!table.ok()) return Fail(kCommand, table.status());
  for (SymbolSequence& s : table->parts) RepairWithTransitions(*library->FindPart(s.part), &s);
  auto hits = Search(*library, *table, query->num_frames, top);
  if (!hits.ok()) return Fail(kCommand, hits.status());
  nlohmann::json j = nlohmann::json::array();
  int rank = 1;
  for (const SearchHit& h : *hits) {
    const MotionTrajectories& m = library->motions()[h.motion];
    const std::vector<std::string> labels = LabelPerFrame(m.labels, m.num_frames);
    const std::string label = labels.empty() ? "" : labels[(h.frames.begin + h.frames.end - 1) / 2];
    if (json) {
      j.push_back({{"rank", rank},
                   {"motion", m.name},
                   {"source", m.source},
                   {"start_frame", h.frames.begin},
                   {"end_frame", h.frames.end - 1},
                   {"start_s", h.frames.begin / m.frame_rate_hz},
                   {"end_s", h.frames.end / m.frame_rate_hz},
                   {"score", h.score},
                   {"label", label}});
    } else {
      PrintOut("%2d. %-10s frames %6d-%-6d (%.2f-%.2f s) score %.3f %s\n", rank, m.name.c_str(),
               h.frames.begin, h.frames.end - 1, h.frames.begin / m.frame_rate_hz,
               h.frames.end / m.frame_rate_hz, h.score, label.c_str());
    }
    ++rank;
  }
  if (json) PrintJson(nlohmann::json{{"query", input}, {"hits", j}}, "mocap search");
  return 0;
}

}  // namespace

void AddAnalysisCommands(CLI::App& app, int* exit_code) {
  CLI::App* db = app.add_subcommand("db", "Motion database (SQLite) of primitives and references");
  db->require_subcommand(1);
  {
    auto a = std::make_shared<BuildArgs>();
    auto threshold = std::make_shared<double>(0.0);
    CLI::App* cmd = db->add_subcommand(
        "build",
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
  {
    auto db_path = std::make_shared<std::string>();
    auto input = std::make_shared<std::string>();
    auto in = std::make_shared<AnalysisInputOptions>();
    auto json = std::make_shared<bool>(false);
    CLI::App* cmd = app.add_subcommand(
        "index", "Symbol table of a motion (per body part), before and after repair");
    cmd->add_option("--db", *db_path, "motion database")->required();
    cmd->add_option("input", *input, "motion file")->required()->check(InputFile());
    AddAnalysisInputOptions(cmd, in.get());
    cmd->add_flag("--json", *json, "machine-readable output");
    cmd->callback([=] { *exit_code = RunIndex(*db_path, *input, *in, *json); });
  }
  {
    auto db_path = std::make_shared<std::string>();
    auto input = std::make_shared<std::string>();
    auto in = std::make_shared<AnalysisInputOptions>();
    auto parts = std::make_shared<std::string>();
    auto method = std::make_shared<std::string>("nearest");
    auto json = std::make_shared<bool>(false);
    CLI::App* cmd = app.add_subcommand(
        "recognize", "Label every frame of a motion with a reference motion name or unknown");
    cmd->add_option("--db", *db_path, "motion database")->required();
    cmd->add_option("input", *input, "motion file")->required()->check(InputFile());
    AddAnalysisInputOptions(cmd, in.get());
    cmd->add_option("--parts", *parts, "comma-separated body parts (default: all in the database)");
    cmd->add_option("--method", *method,
                    "nearest (default: DTW to each reference's segments), symbols (windowed "
                    "symbol likelihood) or literal (the Fig. 12 symbol vote)")
        ->check(CLI::IsMember({"nearest", "symbols", "literal"}));
    cmd->add_flag("--json", *json, "machine-readable output");
    cmd->callback(
        [=] { *exit_code = RunRecognize(*db_path, *input, *in, *parts, *method, *json); });
  }
  {
    auto db_path = std::make_shared<std::string>();
    auto input = std::make_shared<std::string>();
    auto in = std::make_shared<AnalysisInputOptions>();
    auto top = std::make_shared<int>(5);
    auto json = std::make_shared<bool>(false);
    CLI::App* cmd =
        app.add_subcommand("search", "Find takes and time spans similar to a query clip");
    cmd->add_option("--db", *db_path, "motion database")->required();
    cmd->add_option("query", *input, "query motion file")->required()->check(InputFile());
    AddAnalysisInputOptions(cmd, in.get());
    cmd->add_option("--top", *top, "number of hits")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    cmd->add_flag("--json", *json, "machine-readable output");
    cmd->callback([=] { *exit_code = RunSearch(*db_path, *input, *in, *top, *json); });
  }
}

}  // namespace mocap::apps
