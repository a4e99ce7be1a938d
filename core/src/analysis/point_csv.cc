#include "mocap/core/analysis/point_csv.h"

#include <cctype>
#include <string>
#include <vector>

#include "mocap/core/file_io.h"
#include "mocap/core/text.h"

namespace mocap::analysis {
namespace {

// "nan", "inf", "-Infinity": numbers, but not finite ones (said apart from
// "not a number").
bool IsNonFiniteWord(std::string_view field) {
  if (!field.empty() && (field.front() == '+' || field.front() == '-')) field.remove_prefix(1);
  return text::EqualsIgnoreCase(field, "nan") || text::EqualsIgnoreCase(field, "inf") ||
         text::EqualsIgnoreCase(field, "infinity");
}

}  // namespace

Result<PointSequence> ParsePointCsv(std::string_view text_in, std::string_view file_name) {
  text::LineReader lines(text_in, std::string(file_name));
  std::vector<double> values;
  Eigen::Index columns = 0;
  int columns_line = 0;
  bool first_line = true;
  std::string_view line;
  while (lines.Next(&line)) {
    if (text::Trim(line).empty()) continue;
    const std::vector<std::string_view> fields = text::SplitTrimmed(line, ',');
    if (first_line) {
      first_line = false;
      double ignored = 0.0;
      if (std::isalpha(static_cast<unsigned char>(text::Trim(line).front())) &&
          !text::ParseDouble(fields[0], &ignored) && !IsNonFiniteWord(fields[0])) {
        continue;  // header
      }
    }
    if (columns == 0) {
      columns = static_cast<Eigen::Index>(fields.size());
      columns_line = lines.line_number();
    } else if (static_cast<Eigen::Index>(fields.size()) != columns) {
      return lines.Error(std::to_string(fields.size()) +
                         (fields.size() == 1 ? " column" : " columns") + ", expected " +
                         std::to_string(columns) + " as on line " + std::to_string(columns_line));
    }
    for (std::size_t c = 0; c < fields.size(); ++c) {
      double value = 0.0;
      if (!text::ParseDouble(fields[c], &value)) {
        return lines.Error("column " + std::to_string(c + 1) + ": '" + std::string(fields[c]) +
                           "' is not a " +
                           (IsNonFiniteWord(fields[c]) ? "finite number" : "number"));
      }
      values.push_back(value);
    }
  }
  if (values.empty()) return ParseError(file_name, 0, "no points (the file has no data rows)");
  const Eigen::Index rows = static_cast<Eigen::Index>(values.size()) / columns;
  return PointSequence(Eigen::Map<const PointSequence>(values.data(), rows, columns));
}

Result<PointSequence> ReadPointCsv(const std::filesystem::path& path) {
  MOCAP_ASSIGN_OR_RETURN(const std::string bytes, ReadInputFile(path));
  return ParsePointCsv(bytes, path.string());
}

}  // namespace mocap::analysis
