#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "analysis_commands.h"
#include "analysis_io.h"
#include "cli_args.h"
#include "cli_output.h"
#include "mocap/core/analysis/listing.h"
#include "mocap/core/analysis/motion_database.h"

namespace mocap::apps {
namespace {

using namespace mocap::analysis;  // NOLINT: command wiring reads better unqualified

constexpr std::string_view kCommand = "mocap";

int RunIndex(const std::string& db, const std::string& input, const AnalysisInputOptions& in,
             bool json) {
  auto library = LoadMotionLibrary(db);
  if (!library.ok()) return Fail(kCommand, library.status());
  auto motion = LoadAnalysisInput(input, in, library->options().trajectory_frame);
  if (!motion.ok()) return Fail(kCommand, motion.status());
  auto table = library->Index(*motion);
  if (!table.ok()) return Fail(kCommand, table.status());
  SymbolTable repaired = *table;
  RepairTable(*library, &repaired);
  nlohmann::json j{
      {"input", input}, {"frames", motion->num_frames}, {"start_frame", in.start_frame}};
  for (std::size_t p = 0; p < table->parts.size(); ++p) {
    const SymbolSequence& before = table->parts[p];
    const SymbolSequence& after = repaired.parts[p];
    const std::string part(BodyPartName(before.part));
    const int n = static_cast<int>(before.symbols.size());
    if (json) {
      j["parts"].push_back({{"part", part},
                            {"segments", n},
                            {"unknown_before_repair", before.CountUnknown()},
                            {"unknown_after_repair", after.CountUnknown()},
                            {"before", SymbolSequenceJson(before, in.start_frame)},
                            {"after", SymbolSequenceJson(after, in.start_frame)}});
    } else {
      PrintOut("%-12s %4d segments, unknown %d -> %d after repair\n  before: %s\n  after:  %s\n",
               part.c_str(), n, before.CountUnknown(), after.CountUnknown(),
               SymbolSequenceText(before).c_str(), SymbolSequenceText(after).c_str());
    }
  }
  if (json) PrintJson(j, "mocap");
  return 0;
}

}  // namespace

void AddIndexCommand(CLI::App& app, int* exit_code) {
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

}  // namespace mocap::apps
