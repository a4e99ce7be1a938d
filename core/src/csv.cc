#include "mocap/core/csv.h"

#include <algorithm>

#include "mocap/core/file_io.h"

namespace mocap {

Result<CsvReader> CsvReader::Open(const std::filesystem::path& path) {
  MOCAP_ASSIGN_OR_RETURN(std::string text, ReadInputFile(path));
  return FromText(std::move(text), path.string());
}

Result<CsvReader> CsvReader::FromText(std::string text, std::string file_name) {
  CsvReader csv;
  csv.text_ = std::make_unique<std::string>(std::move(text));
  csv.reader_ = std::make_unique<text::LineReader>(*csv.text_, std::move(file_name));
  if (!csv.Next()) return ParseError(csv.file_name(), 1, "empty file: no header row");
  csv.header_line_ = csv.line_number();
  for (std::string_view name : csv.row_) csv.header_.emplace_back(name);
  return csv;
}

std::optional<int> CsvReader::FindColumn(std::string_view name) const {
  const auto it = std::find(header_.begin(), header_.end(), name);
  if (it == header_.end()) return std::nullopt;
  return static_cast<int>(it - header_.begin());
}

Result<int> CsvReader::Column(std::string_view name) const {
  if (auto column = FindColumn(name)) return *column;
  return reader_->ErrorAt(header_line_, "the header has no column " + text::Quote(name));
}

bool CsvReader::Next() {
  std::string_view line;
  while (reader_->Next(&line)) {
    if (text::Trim(line).empty()) continue;
    row_ = text::SplitTrimmed(line, ',');
    return true;
  }
  row_.clear();
  return false;
}

std::string CsvReader::ColumnName(int column) const {
  return column >= 0 && static_cast<std::size_t>(column) < header_.size()
             ? text::Quote(header_[static_cast<std::size_t>(column)])
             : "#" + std::to_string(column + 1);
}

Result<std::string_view> CsvReader::Field(int column) const {
  if (column < 0 || static_cast<std::size_t>(column) >= row_.size()) {
    return Error("no field for column " + ColumnName(column) + " (the row has " +
                 std::to_string(row_.size()) + " fields)");
  }
  return row_[static_cast<std::size_t>(column)];
}

Result<double> CsvReader::Double(int column) const {
  MOCAP_ASSIGN_OR_RETURN(const std::string_view field, Field(column));
  double value = 0.0;
  if (!text::ParseDouble(field, &value)) {
    return Error("column " + ColumnName(column) + ": " + text::Quote(field) + " is not a number");
  }
  return value;
}

Result<long long> CsvReader::Int(int column) const {
  MOCAP_ASSIGN_OR_RETURN(const std::string_view field, Field(column));
  long long value = 0;
  if (!text::ParseInt(field, &value)) {
    return Error("column " + ColumnName(column) + ": " + text::Quote(field) +
                 " is not a whole number");
  }
  return value;
}

}  // namespace mocap
