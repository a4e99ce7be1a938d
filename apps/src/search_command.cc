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

int RunSearch(const std::string& db, const std::string& input, const AnalysisInputOptions& in,
              int top, bool json) {
  auto library = LoadMotionLibrary(db);
  if (!library.ok()) return Fail(kCommand, library.status());
  auto query = LoadAnalysisInput(input, in, library->options().trajectory_frame);
  if (!query.ok()) return Fail(kCommand, query.status());
  auto table = library->Index(*query);
  if (!table.ok()) return Fail(kCommand, table.status());
  RepairTable(*library, &*table);
  auto hits = Search(*library, *table, query->num_frames, top);
  if (!hits.ok()) return Fail(kCommand, hits.status());
  nlohmann::json j = nlohmann::json::array();
  int rank = 1;
  for (const SearchHit& h : *hits) {
    const MotionTrajectories& m = library->motions()[h.motion];
    const std::string label = SearchHitLabel(*library, h);
    const double start_s = h.frames.begin / m.frame_rate_hz, end_s = h.frames.end / m.frame_rate_hz;
    if (json) {
      j.push_back({{"rank", rank},
                   {"motion", m.name},
                   {"source", m.source},
                   {"start_frame", h.frames.begin},
                   {"end_frame", h.frames.end - 1},
                   {"start_s", start_s},
                   {"end_s", end_s},
                   {"score", h.score},
                   {"label", label}});
    } else {
      PrintOut("%2d. %-10s frames %6d-%-6d (%.2f-%.2f s) score %.3f %s\n", rank, m.name.c_str(),
               h.frames.begin, h.frames.end - 1, start_s, end_s, h.score, label.c_str());
    }
    ++rank;
  }
  if (json) PrintJson(nlohmann::json{{"query", input}, {"hits", j}}, "mocap search");
  return 0;
}

}  // namespace

void AddSearchCommand(CLI::App& app, int* exit_code) {
  auto db_path = std::make_shared<std::string>();
  auto input = std::make_shared<std::string>();
  auto in = std::make_shared<AnalysisInputOptions>();
  auto top = std::make_shared<int>(5);
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand("search", "Find takes and time spans similar to a query clip");
  cmd->add_option("--db", *db_path, "motion database")->required();
  cmd->add_option("query", *input, "query motion file")->required()->check(InputFile());
  AddAnalysisInputOptions(cmd, in.get());
  cmd->add_option("--top", *top, "number of hits")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--json", *json, "machine-readable output");
  cmd->callback([=] { *exit_code = RunSearch(*db_path, *input, *in, *top, *json); });
}

}  // namespace mocap::apps
