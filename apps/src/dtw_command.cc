#include "dtw_command.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cli_output.h"
#include "mocap/core/analysis/dtw.h"
#include "mocap/core/analysis/point_csv.h"
#include "mocap/core/status.h"

namespace mocap::apps {
namespace {

using analysis::PointSequence;

struct DtwArgs {
  std::string a_path;
  std::string b_path;
  std::optional<int> band;
  bool normalize = false;
  std::vector<double> weights;
  bool json = false;
};

constexpr std::string_view kCommand = "mocap";

int RunDtw(const DtwArgs& args) {
  if (args.band && *args.band < 0) {
    return Fail(kCommand,
                InvalidArgumentError("--band must be >= 0, not " + std::to_string(*args.band)));
  }
  auto a = analysis::ReadPointCsv(args.a_path);
  if (!a.ok()) return Fail(kCommand, a.status());
  auto b = analysis::ReadPointCsv(args.b_path);
  if (!b.ok()) return Fail(kCommand, b.status());
  analysis::DtwOptions options;
  options.sakoe_chiba_radius = args.band;
  options.normalize_by_length = args.normalize;
  options.axis_weights = args.weights;
  const Result<double> distance = analysis::Dtw(*a, *b, options);
  if (!distance.ok()) {
    // axis_weights is what --weights sets.
    return Fail(kCommand,
                distance.status().WithContext("A = " + args.a_path + ", B = " + args.b_path +
                                              (args.weights.empty() ? "" : ", --weights")));
  }
  if (args.json) {
    nlohmann::json j;
    // JSON has no infinity: null when the band admits no warping path.
    j["distance"] = std::isfinite(*distance) ? nlohmann::json(*distance) : nlohmann::json(nullptr);
    j["a_points"] = a->rows();
    j["b_points"] = b->rows();
    j["dimensions"] = a->cols();
    j["band"] = args.band ? nlohmann::json(*args.band) : nlohmann::json(nullptr);
    j["normalized"] = args.normalize;
    PrintJson(j, "mocap");
    return 0;
  }
  PrintOut("%.17g\n", *distance);
  return 0;
}

}  // namespace

void AddDtwCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<DtwArgs>();
  CLI::App* cmd = app.add_subcommand(
      "dtw",
      "DTW distance between two point sequences (the paper's formula (2): the sum of "
      "Euclidean point distances along the best warping path). Each CSV file has one "
      "point per row and one column per dimension, commas between values; a first line "
      "starting with a letter is a header.");
  cmd->add_option("a", args->a_path, "sequence A (.csv)")->required();
  cmd->add_option("b", args->b_path, "sequence B (.csv)")->required();
  cmd->add_option("--band", args->band,
                  "Sakoe-Chiba radius N >= 0: only cells with |i - j| <= N (infinite "
                  "distance, printed as inf or JSON null, when the lengths differ by more)");
  cmd->add_flag("--normalize", args->normalize, "divide the distance by the sum of the lengths");
  cmd->add_option("--weights", args->weights,
                  "per-dimension weights w1,w2,... (>= 0): d = sqrt(sum w_k diff_k^2)")
      ->delimiter(',');
  cmd->add_flag("--json", args->json, "machine-readable output");
  cmd->callback([args, exit_code] { *exit_code = RunDtw(*args); });
}

}  // namespace mocap::apps
