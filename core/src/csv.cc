#include "mocap/core/csv.h"

#include <algorithm>
#include <fstream>
#include <sstream>

#include "mocap/core/file_io.h"
#include "mocap/core/text.h"

namespace mocap {

Result<CsvReader> CsvReader::Open(const std::filesystem::path& path) {
  MOCAP_RETURN_IF_ERROR(CheckInputFile(path));
  auto in = std::make_unique<std::ifstream>(path, std::ios::binary);
  if (!*in) return IoError(path.string() + ": cannot open");
  return FromStream(std::move(in), path.string());
}

Result<CsvReader> CsvReader::FromText(std::string text, std::string file_name) {
  return FromStream(std::make_unique<std::istringstream>(std::move(text)), std::move(file_name));
}

Result<CsvReader> CsvReader::FromStream(std::unique_ptr<std::istream> in, std::string file_name) {
  CsvReader csv;
  csv.state_ = std::make_unique<State>();
  csv.state_->in = std::move(in);
  csv.state_->file_name = std::move(file_name);
  if (!csv.Next()) return ParseError(csv.file_name(), 1, "empty file: no header row");
  csv.header_line_ = csv.line_number();
  for (std::string_view name : csv.row()) csv.header_.emplace_back(name);
  return csv;
}

std::optional<int> CsvReader::FindColumn(std::string_view name) const {
  const auto it = std::find(header_.begin(), header_.end(), name);
  if (it == header_.end()) return std::nullopt;
  return static_cast<int>(it - header_.begin());
}

Result<int> CsvReader::Column(std::string_view name) const {
  if (auto column = FindColumn(name)) return *column;
  return ParseError(file_name(), header_line_, "the header has no column " + text::Quote(name));
}

// The next line into state_->line without its end (LF, CRLF or a lone CR);
// false at the end of the input.
bool CsvReader::ReadLine() {
  std::streambuf* in = state_->in->rdbuf();
  std::string& line = state_->line;
  line.clear();
  using Traits = std::streambuf::traits_type;
  int c = in->sbumpc();
  if (c == Traits::eof()) return false;
  while (c != Traits::eof() && c != '\n' && c != '\r') {
    line.push_back(static_cast<char>(c));
    c = in->sbumpc();
  }
  if (c == '\r' && in->sgetc() == '\n') in->sbumpc();
  ++state_->line_number;
  return true;
}

bool CsvReader::Next() {
  while (ReadLine()) {
    if (text::Trim(state_->line).empty()) continue;
    state_->row = text::SplitTrimmed(state_->line, ',');
    return true;
  }
  state_->row.clear();
  return false;
}

std::string CsvReader::ColumnName(int column) const {
  return column >= 0 && static_cast<std::size_t>(column) < header_.size()
             ? text::Quote(header_[static_cast<std::size_t>(column)])
             : "#" + std::to_string(column + 1);
}

Result<std::string_view> CsvReader::Field(int column) const {
  if (column < 0 || static_cast<std::size_t>(column) >= row().size()) {
    return Error("no field for column " + ColumnName(column) + " (the row has " +
                 std::to_string(row().size()) + " fields)");
  }
  return row()[static_cast<std::size_t>(column)];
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
