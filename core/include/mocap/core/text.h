// The text toolkit every reader of outside files uses: lines with any line
// end, trimming, field splitting, whole-field number parsing, and quoting
// of untrusted text for messages. Errors name file:line. CSV files with a
// header: mocap/core/csv.h.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/status.h"

namespace mocap::text {

// Whole file as bytes (no encoding assumed: HDM05 comments are Latin-1).
Result<std::string> ReadFileBytes(const std::filesystem::path& path);

// Iterates the lines of a text, accepting LF, CRLF and lone CR line ends.
class LineReader {
 public:
  LineReader(std::string_view text, std::string file_name)
      : text_(text), file_name_(std::move(file_name)) {}

  // Drops a UTF-8 byte order mark at the start of the text (it is not part
  // of the first line's first word). Only before the first Next.
  void SkipByteOrderMark();
  // Next line without its line end; false at end of text.
  bool Next(std::string_view* line);
  // Line number (1-based) of the line last returned by Next.
  int line_number() const { return line_number_; }
  // Whether the line last returned by Next ended in a line break (false:
  // the text ends inside it, e.g. a file cut short).
  bool terminated() const { return terminated_; }
  const std::string& file_name() const { return file_name_; }
  // A parse error at the current line.
  Status Error(std::string_view what) const;
  Status ErrorAt(int line, std::string_view what) const;

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  int line_number_ = 0;
  bool terminated_ = true;
  std::string file_name_;
};

// Cuts the line at the first `marker` (comment start).
std::string_view StripComment(std::string_view line, char marker);
std::string_view Trim(std::string_view text);
// Fields separated by spaces and tabs (and stray CR).
std::vector<std::string_view> SplitFields(std::string_view line);
// Fields separated by `separator`, each trimmed; "a,,b" has an empty middle
// field and "" one empty field.
std::vector<std::string_view> SplitTrimmed(std::string_view line, char separator = ',');

// Whole-field number parsing: "1.5e3", "-.5", "+2". Rejects partial matches,
// nan and inf.
bool ParseDouble(std::string_view field, double* value);
// The same for a float: also rejects a number outside float range ("1e39").
bool ParseFloat(std::string_view field, float* value);
bool ParseInt(std::string_view field, long long* value);

bool EqualsIgnoreCase(std::string_view a, std::string_view b);
std::string ToLower(std::string_view text);
// `value` with `significant_digits` digits, as printf's %.<digits>g
// ("0.0025", "1.5e-07"): numbers in messages and help texts, where
// std::to_string's fixed six decimals would print a small value as 0.000000.
std::string FormatSignificant(double value, int significant_digits = 9);

// Quotes a field for an error message, shortened and with control bytes
// escaped so that binary garbage cannot mess up a terminal.
std::string Quote(std::string_view field);
// Quotes a word for a POSIX shell command line: in single quotes, each ' as
// '\'' ("it's" -> 'it'\''s'), so the shell passes it on as one word, as is.
std::string ShellQuote(std::string_view word);

}  // namespace mocap::text
