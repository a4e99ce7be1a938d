#include "dtw_command.h"
#include "cli_output.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "mocap/core/analysis/dtw.h"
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

std::string_view Trim(std::string_view s) {
  const auto space = [](char c) { return c == ' ' || c == '\t'; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> SplitCommas(std::string_view line) {
  std::vector<std::string_view> fields;
  for (std::size_t start = 0;;) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(Trim(line.substr(start, comma - start)));
    if (comma == std::string_view::npos) return fields;
    start = comma + 1;
  }
}

// The whole field as a number (from_chars also reads "nan" and "inf", which
// the caller rejects with a clearer message than "not a number").
std::optional<double> ParseNumber(std::string_view field) {
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  double value = 0.0;
  const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (error != std::errc() || end != field.data() + field.size() || field.empty()) {
    return std::nullopt;
  }
  return value;
}

// Reads one point per row, one column per dimension, commas between values
// (spaces around them allowed). A first line that starts with a letter and
// is not a number ("x,y,z", not "nan,...") is a header and skipped; blank
// lines are skipped. Errors name file:line.
Result<PointSequence> ReadPointCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError("cannot open '" + path + "'");
  std::vector<double> values;
  Eigen::Index columns = 0;
  int columns_line = 0;
  int line_number = 0;
  bool first_line = true;
  for (std::string raw; std::getline(in, raw);) {
    ++line_number;
    std::string_view line = raw;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (Trim(line).empty()) continue;
    const std::vector<std::string_view> fields = SplitCommas(line);
    if (first_line) {
      first_line = false;
      const std::string_view head = Trim(line);
      if (std::isalpha(static_cast<unsigned char>(head.front())) && !ParseNumber(fields[0])) {
        continue;  // header
      }
    }
    if (columns == 0) {
      columns = static_cast<Eigen::Index>(fields.size());
      columns_line = line_number;
    } else if (static_cast<Eigen::Index>(fields.size()) != columns) {
      return ParseError(path, line_number,
                        std::to_string(fields.size()) +
                            (fields.size() == 1 ? " column" : " columns") + ", expected " +
                            std::to_string(columns) + " as on line " +
                            std::to_string(columns_line));
    }
    for (std::size_t c = 0; c < fields.size(); ++c) {
      const std::optional<double> value = ParseNumber(fields[c]);
      const std::string where = "column " + std::to_string(c + 1) + ": ";
      if (!value) {
        return ParseError(path, line_number,
                          where + "'" + std::string(fields[c]) + "' is not a number");
      }
      if (!std::isfinite(*value)) {
        return ParseError(path, line_number,
                          where + "'" + std::string(fields[c]) + "' is not a finite number");
      }
      values.push_back(*value);
    }
  }
  if (in.bad()) return IoError("error reading '" + path + "'");
  if (values.empty()) return ParseError(path, 0, "no points (the file has no data rows)");
  const Eigen::Index rows = static_cast<Eigen::Index>(values.size()) / columns;
  return PointSequence(Eigen::Map<const PointSequence>(values.data(), rows, columns));
}

constexpr std::string_view kCommand = "mocap";

int RunDtw(const DtwArgs& args) {
  if (args.band && *args.band < 0) {
    return Fail(kCommand, InvalidArgumentError("--band must be >= 0, not " + std::to_string(*args.band)));
  }
  auto a = ReadPointCsv(args.a_path);
  if (!a.ok()) return Fail(kCommand, a.status());
  auto b = ReadPointCsv(args.b_path);
  if (!b.ok()) return Fail(kCommand, b.status());
  analysis::DtwOptions options;
  options.sakoe_chiba_radius = args.band;
  options.normalize_by_length = args.normalize;
  options.axis_weights = args.weights;
  const Result<double> distance = analysis::Dtw(*a, *b, options);
  if (!distance.ok()) {
    // axis_weights is what --weights sets.
    return Fail(kCommand, distance.status().WithContext("A = " + args.a_path + ", B = " + args.b_path +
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
