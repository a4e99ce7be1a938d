// A comma-separated file with a header row, streamed row by row (a
// simulated take's truth runs to tens of megabytes), its columns found by
// header name (so files may add or reorder
// columns). Fields are trimmed; blank lines are skipped. Every error names
// file:line and the column.
#pragma once

#include <filesystem>
#include <istream>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/status.h"

namespace mocap {

class CsvReader {
 public:
  // The file (regular files only: CheckInputFile); NotFound when it is
  // absent, ParseError when it has no header row. Lines may end in LF, CRLF
  // or a lone CR.
  static Result<CsvReader> Open(const std::filesystem::path& path);
  static Result<CsvReader> FromText(std::string text, std::string file_name);

  const std::string& file_name() const { return state_->file_name; }
  const std::vector<std::string>& header() const { return header_; }
  std::optional<int> FindColumn(std::string_view name) const;
  // ParseError at the header's line naming the missing column.
  Result<int> Column(std::string_view name) const;

  // Moves to the next non-blank row; false at the end of the file. The
  // views of row() and Field() last until the next call.
  bool Next();
  int line_number() const { return state_->line_number; }
  const std::vector<std::string_view>& row() const { return state_->row; }
  // The current row's field in `column`; ParseError when the row is short.
  Result<std::string_view> Field(int column) const;
  // Whole-field numbers (text::ParseDouble, finite; text::ParseInt).
  Result<double> Double(int column) const;
  Result<long long> Int(int column) const;
  // "file:line: what" at the current row.
  Status Error(std::string_view what) const { return ParseError(file_name(), line_number(), what); }

 private:
  // On the heap, so that the row's views into `line` stay valid when the
  // reader moves.
  struct State {
    std::unique_ptr<std::istream> in;
    std::string file_name;
    int line_number = 0;
    std::string line;
    std::vector<std::string_view> row;
  };
  CsvReader() = default;
  static Result<CsvReader> FromStream(std::unique_ptr<std::istream> in, std::string file_name);
  bool ReadLine();
  std::string ColumnName(int column) const;

  std::unique_ptr<State> state_;
  int header_line_ = 0;
  std::vector<std::string> header_;
};

}  // namespace mocap
