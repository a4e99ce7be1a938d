#include <memory>
#include <nlohmann/json.hpp>
#include <string>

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

struct RecognizeArgs {
  std::string db;
  std::string input;
  AnalysisInputOptions in;
  std::string parts;  // comma-separated body parts; empty: all
  std::string method = "nearest";
  bool json = false;
};

RecognitionMethod MethodOf(const std::string& method) {
  return method == "literal"   ? RecognitionMethod::kLiteral
         : method == "symbols" ? RecognitionMethod::kWindowedLikelihood
                               : RecognitionMethod::kNearestReference;
}

int RunRecognize(const RecognizeArgs& a) {
  auto library = LoadMotionLibrary(a.db);
  if (!library.ok()) return Fail(kCommand, library.status());
  auto motion = LoadAnalysisInput(a.input, a.in, library->options().trajectory_frame);
  if (!motion.ok()) return Fail(kCommand, motion.status());
  RecognitionOptions options;
  auto parts = ParseBodyPartList(a.parts);
  if (!parts.ok()) return Fail(kCommand, parts.status());
  options.parts = *parts;
  options.method = MethodOf(a.method);
  auto table = library->Index(*motion);
  if (!table.ok()) return Fail(kCommand, table.status());
  auto result =
      Recognize(*library, std::move(*table), motion->num_frames, motion->frame_rate_hz, options);
  if (!result.ok()) return Fail(kCommand, result.status());
  const int o = a.in.start_frame;  // frames as in the source file
  if (a.json) {
    nlohmann::json j = RecognitionJson(*result, o);
    j["input"] = a.input;
    j["frames"] = motion->num_frames;
    j["method"] = std::string(RecognitionMethodName(options.method));
    PrintJson(j, "mocap");
    return 0;
  }
  for (const RecognizedInterval& i : result->intervals) {
    PrintOut("%6d-%-6d %7.2f-%-7.2f s  %s\n", i.frames.begin + o, i.frames.end - 1 + o,
             (i.frames.begin + o) / motion->frame_rate_hz,
             (i.frames.end + o) / motion->frame_rate_hz, i.label.c_str());
  }
  PrintOut("%zu motion boundaries (unknown symbols left in %s)\n", result->boundaries.size(),
           options.parts.size() == 1 ? "the part" : ">= 2 parts");
  return 0;
}

}  // namespace

void AddRecognizeCommand(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<RecognizeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "recognize", "Label every frame of a motion with a reference motion name or unknown");
  cmd->add_option("--db", a->db, "motion database")->required();
  cmd->add_option("input", a->input, "motion file")->required()->check(InputFile());
  AddAnalysisInputOptions(cmd, &a->in);
  cmd->add_option("--parts", a->parts, "comma-separated body parts (default: all in the database)");
  cmd->add_option("--method", a->method,
                  "nearest (default: DTW to each reference's segments), symbols (windowed "
                  "symbol likelihood) or literal (the Fig. 12 symbol vote)")
      ->check(CLI::IsMember({"nearest", "symbols", "literal"}));
  cmd->add_flag("--json", a->json, "machine-readable output");
  cmd->callback([=] { *exit_code = RunRecognize(*a); });
}

}  // namespace mocap::apps
