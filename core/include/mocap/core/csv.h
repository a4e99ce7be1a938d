// A comma-separated file with a header row, read whole and walked row by
// row, its columns found by header name (so files may add or reorder
// columns). Fields are trimmed; blank lines are skipped. Every error names
// file:line and the column.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/status.h"
#include "mocap/core/text.h"

namespace mocap {

class CsvReader {
 public:
  // The file through ReadInputFile (regular files only); NotFound when it is
  // absent, ParseError when it has no header row.
  static Result<CsvReader> Open(const std::filesystem::path& path);
  static Result<CsvReader> FromText(std::string text, std::string file_name);

  const std::string& file_name() const { return reader_->file_name(); }
  const std::vector<std::string>& header() const { return header_; }
  std::optional<int> FindColumn(std::string_view name) const;
  // ParseError at the header's line naming the missing column.
  Result<int> Column(std::string_view name) const;

  // Moves to the next non-blank row; false at the end of the file.
  bool Next();
  int line_number() const { return reader_->line_number(); }
  const std::vector<std::string_view>& row() const { return row_; }
  // The current row's field in `column`; ParseError when the row is short.
  Result<std::string_view> Field(int column) const;
  // Whole-field numbers (text::ParseDouble, finite; text::ParseInt).
  Result<double> Double(int column) const;
  Result<long long> Int(int column) const;
  // "file:line: what" at the current row.
  Status Error(std::string_view what) const { return reader_->Error(what); }

 private:
  CsvReader() = default;
  std::string ColumnName(int column) const;

  std::unique_ptr<std::string> text_;  // owned here so the line views stay valid on move
  std::unique_ptr<text::LineReader> reader_;
  int header_line_ = 0;
  std::vector<std::string> header_;
  std::vector<std::string_view> row_;
};

}  // namespace mocap
