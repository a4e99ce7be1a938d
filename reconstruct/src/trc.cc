// TRC (Motion Analysis "Track Row Column", the OpenSim marker format).
// Five header lines (PathFileType; the DataRate ... keys; their values;
// Frame#, Time and marker names; X1 Y1 Z1 ...), then one row per frame.
// Coordinates convert between file units and metres by shifting the decimal
// exponent of the text, never by multiplying by an inexact 0.001, so that a
// written file reads back to the same doubles.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <system_error>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "mocap/core/text.h"
#include "mocap/reconstruct/marker_files.h"

namespace mocap::reconstruct {
namespace {

using text::EqualsIgnoreCase;
using text::Quote;
using text::Trim;

// Cells of a header-value or data line: tab-separated (empty cells kept,
// each trimmed of padding) when the line has tabs, else space-separated.
void Cells(std::string_view line, std::vector<std::string_view>* out) {
  out->clear();
  if (line.find('\t') == std::string_view::npos) {
    *out = text::SplitFields(line);
    return;
  }
  std::size_t start = 0;
  while (true) {
    const std::size_t tab = line.find('\t', start);
    out->push_back(Trim(
        line.substr(start, tab == std::string_view::npos ? std::string_view::npos : tab - start)));
    if (tab == std::string_view::npos) break;
    start = tab + 1;
  }
}

// Power of ten from file units to metres, where there is one.
std::optional<int> DecimalShift(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMetre:
      return 0;
    case LengthUnit::kCentimetre:
      return 2;
    case LengthUnit::kMillimetre:
      return 3;
    default:
      return std::nullopt;
  }
}

// A whole-cell decimal number; `shift` divides it by 10^shift exactly (the
// decimal exponent is moved before the conversion to binary).
enum class NumberResult { kOk, kMalformed, kOutOfRange };
NumberResult ParseNumber(std::string_view s, int shift, double* value) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return NumberResult::kMalformed;
  char buffer[96];
  std::string_view text = s;
  if (shift != 0) {
    std::string_view mantissa = s;
    long long exponent = 0;
    const std::size_t e = s.find_first_of("eE");
    if (e != std::string_view::npos) {
      mantissa = s.substr(0, e);
      if (!text::ParseInt(s.substr(e + 1), &exponent)) return NumberResult::kMalformed;
      if (exponent > 100000 || exponent < -100000) return NumberResult::kOutOfRange;
    }
    if (mantissa.size() + 16 > sizeof(buffer)) return NumberResult::kMalformed;
    std::copy(mantissa.begin(), mantissa.end(), buffer);
    char* end = buffer + mantissa.size();
    *end++ = 'e';
    end = std::to_chars(end, buffer + sizeof(buffer), exponent - shift).ptr;
    text = std::string_view(buffer, static_cast<std::size_t>(end - buffer));
  }
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), *value);
  if (ec == std::errc::result_out_of_range) return NumberResult::kOutOfRange;
  if (ec != std::errc() || ptr != text.data() + text.size()) return NumberResult::kMalformed;
  if (!std::isfinite(*value)) return NumberResult::kMalformed;  // "inf", "nan(...)"
  return NumberResult::kOk;
}

bool IsNanCell(std::string_view s) {
  if (!s.empty() && (s.front() == '-' || s.front() == '+')) s.remove_prefix(1);
  return EqualsIgnoreCase(s, "nan");
}

// Gives duplicate names a _<n> suffix; true if any was renamed. The sets
// view the names in place (an element changes only once, before its view
// is taken), so a million names cost no second copy of them.
bool MakeUnique(std::vector<std::string>* names) {
  std::unordered_set<std::string_view> seen;
  std::unordered_map<std::string_view, int> next_suffix;  // keeps many repeats linear
  seen.reserve(names->size());
  bool renamed = false;
  for (std::size_t i = 0; i < names->size(); ++i) {
    std::string& name = (*names)[i];
    if (seen.insert(name).second) continue;
    renamed = true;
    // The first holder of this name is unchanged from here on: view it.
    int& suffix = next_suffix.try_emplace(*seen.find(name), 2).first->second;
    std::string candidate;
    do {
      candidate = name + "_" + std::to_string(suffix++);
    } while (seen.count(candidate) > 0);
    name = std::move(candidate);
    seen.insert(name);
  }
  return renamed;
}

struct Header {
  std::optional<double> data_rate;
  std::optional<double> camera_rate;
  std::optional<long long> num_frames;
  std::optional<long long> num_markers;
  std::optional<long long> orig_start_frame;
  std::string units;
};

class TrcParser {
 public:
  TrcParser(std::string_view text, std::string_view file_name)
      : lines_(text, std::string(file_name)), file_(file_name), file_bytes_(text.size()) {
    // A UTF-8 byte order mark is not part of the first keyword.
    lines_.SkipByteOrderMark();
  }
  Result<LoadedMarkers> Parse();

 private:
  Status Error(std::string_view what) const { return lines_.Error(what); }
  void Warn(int line, const std::string& what) {
    loaded_.warnings.push_back(file_ + (line > 0 ? ":" + std::to_string(line) : "") + ": " + what);
  }
  Status ParseHeader(std::string_view keys, std::string_view values, Header* header);
  // One data row, appended to the trajectories.
  Status ParseRow(std::string_view line);

  // Refuses marker names x rows out of proportion to the rows' bytes,
  // then reserves the samples once. `first_row` is line 5 when it holds data.
  Status ReserveRows(std::string_view first_row);

  // The steps of Parse, in order.
  Status ParseHeaderLines(Header* header);
  Status ApplyRateAndUnits(const Header& header);
  // Returns line 5 when it holds data (else empty).
  Result<std::string_view> ParseMarkerNames(const Header& header);
  Status ParseRows(std::string_view first_row);
  void CheckFrameNumbersAndTimes(const Header& header);

  text::LineReader lines_;
  std::string file_;
  std::size_t file_bytes_;
  LoadedMarkers loaded_;
  std::vector<std::string_view> cells_;
  int num_markers_ = 0;
  int shift_ = 0;
  bool exact_shift_ = true;
  double metres_per_unit_ = 1.0;
  // Cells of the last row read (before trailing empty ones are dropped),
  // and the most of any row before it: a last row shorter than the others
  // may be cut.
  std::size_t last_row_cells_ = 0;
  std::size_t most_row_cells_before_last_ = 0;
};

// Samples (rows x named markers) allowed per byte of rows, plus a floor for
// small files. A row's missing markers can be empty cells (3 bytes each) or,
// at its end, not written at all; 2 per byte admits rows of which only a
// sixth is written while keeping memory (24 bytes a sample) within about 50
// times the file's size.
constexpr std::size_t kSamplesPerRowByte = 2;
constexpr std::size_t kSampleFloor = std::size_t{1} << 16;

Status TrcParser::ParseHeader(std::string_view keys_line, std::string_view values_line, Header* h) {
  const std::vector<std::string_view> keys = text::SplitFields(keys_line);
  std::vector<std::string_view> values;
  Cells(values_line, &values);
  if (keys.empty())
    return ParseError(file_, 2, "expected the DataRate CameraRate NumFrames ... keys");
  for (std::size_t i = 0; i < keys.size() && i < values.size(); ++i) {
    const std::string_view key = keys[i];
    const std::string_view value = values[i];
    double number = 0;
    long long integer = 0;
    const bool is_number = ParseNumber(value, 0, &number) == NumberResult::kOk;
    const bool is_integer = is_number && number == std::floor(number) && std::abs(number) < 1e15;
    if (is_integer) integer = static_cast<long long>(number);
    // The counts are hints (the rows decide): a bad one is said, not fatal.
    auto bad = [&](const char* what) {
      Warn(3, std::string(key) + " " + Quote(value) + " is not " + what + "; ignored");
    };
    if (EqualsIgnoreCase(key, "DataRate")) {
      if (is_number && number > 0) h->data_rate = number;
    } else if (EqualsIgnoreCase(key, "CameraRate")) {
      if (is_number && number > 0) h->camera_rate = number;
    } else if (EqualsIgnoreCase(key, "NumFrames")) {
      if (!is_integer || integer < 0) {
        bad("a frame count");
      } else if (static_cast<unsigned long long>(integer) > file_bytes_ / 4) {
        // A row is at least "1 0" and a line break.
        return ParseError(file_, 3,
                          "NumFrames " + std::to_string(integer) + " is more rows than a file of " +
                              std::to_string(file_bytes_) + " bytes holds (is line 3 right?)");
      } else {
        h->num_frames = integer;
      }
    } else if (EqualsIgnoreCase(key, "NumMarkers")) {
      if (!is_integer || integer < 0) {
        bad("a marker count");
      } else if (static_cast<unsigned long long>(integer) > file_bytes_ / 2) {
        // A name is at least one character and a separator.
        return ParseError(file_, 3,
                          "NumMarkers " + std::to_string(integer) +
                              " is more names than a file of " + std::to_string(file_bytes_) +
                              " bytes holds (is line 3 right?)");
      } else {
        h->num_markers = integer;
      }
    } else if (EqualsIgnoreCase(key, "Units")) {
      h->units = std::string(value);
    } else if (EqualsIgnoreCase(key, "OrigDataStartFrame")) {
      if (is_integer) h->orig_start_frame = integer;
    }
  }
  if (keys.size() > values.size()) {
    Warn(3, "header names " + std::to_string(keys.size()) + " keys but gives " +
                std::to_string(values.size()) + " values");
  }
  return Status::Ok();
}

Status TrcParser::ParseRow(std::string_view line) {
  Cells(line, &cells_);
  most_row_cells_before_last_ = std::max(most_row_cells_before_last_, last_row_cells_);
  last_row_cells_ = cells_.size();
  while (!cells_.empty() && cells_.back().empty()) cells_.pop_back();  // trailing tabs
  MarkerTrajectories& t = loaded_.trajectories;
  if (cells_.size() < 2)
    return Error("expected 'Frame# Time x y z ...', found " + Quote(Trim(line)));
  long long frame_number = 0;
  double frame_value = 0;
  if (ParseNumber(cells_[0], 0, &frame_value) != NumberResult::kOk ||
      frame_value != std::floor(frame_value) || std::abs(frame_value) > 1e15) {
    return Error("frame number " + Quote(cells_[0]) + " is not a whole number");
  }
  frame_number = static_cast<long long>(frame_value);
  if (t.num_frames == 0 && (frame_number < std::numeric_limits<int>::min() ||
                            frame_number > std::numeric_limits<int>::max())) {
    return Error("first frame number " + Quote(cells_[0]) + " is out of range");
  }
  double time_s = std::numeric_limits<double>::quiet_NaN();
  if (!cells_[1].empty() && !IsNanCell(cells_[1]) &&
      ParseNumber(cells_[1], 0, &time_s) != NumberResult::kOk) {
    return Error("time " + Quote(cells_[1]) + " is not a number");
  }
  const std::size_t expected = 2 + 3 * static_cast<std::size_t>(num_markers_);
  if (cells_.size() > expected) {
    return Error(std::to_string(cells_.size() - 2) + " coordinates for the " +
                 std::to_string(num_markers_) + " markers named on line 4 (" +
                 std::to_string(3 * num_markers_) + " expected)");
  }
  // Short rows leave their last markers missing (ReserveRows bounded them).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int m = 0; m < num_markers_; ++m) {
    Eigen::Vector3d p;
    bool present = true;
    for (int k = 0; k < 3; ++k) {
      const std::size_t c = 2 + 3 * static_cast<std::size_t>(m) + static_cast<std::size_t>(k);
      const std::string_view cell = c < cells_.size() ? cells_[c] : std::string_view();
      if (cell.empty() || IsNanCell(cell)) {
        present = false;
        continue;
      }
      double v = 0;
      const NumberResult r = ParseNumber(cell, exact_shift_ ? shift_ : 0, &v);
      if (r != NumberResult::kOk) {
        return Error(std::string("marker ") + t.marker_names[static_cast<std::size_t>(m)] + " " +
                     static_cast<char>('X' + k) + ": " + Quote(cell) +
                     (r == NumberResult::kOutOfRange ? " is out of range" : " is not a number"));
      }
      p[k] = exact_shift_ ? v : v * metres_per_unit_;
    }
    t.positions_m.push_back(present ? p : Eigen::Vector3d::Constant(nan));
  }
  if (t.num_frames == 0) {
    t.first_frame_number = static_cast<int>(frame_number);
  }
  loaded_.frame_times_s.push_back(time_s);
  loaded_.frame_numbers.push_back(frame_number);
  ++t.num_frames;
  return Status::Ok();
}

Status TrcParser::ReserveRows(std::string_view first_row) {
  std::size_t rows = first_row.empty() ? 0 : 1;
  std::size_t row_bytes = first_row.size();
  text::LineReader rest = lines_;
  std::string_view line;
  while (rest.Next(&line)) {
    if (Trim(line).empty()) continue;
    ++rows;
    row_bytes += line.size() + 1;
  }
  const std::size_t names = static_cast<std::size_t>(num_markers_);
  const std::size_t allowed = kSamplesPerRowByte * row_bytes + kSampleFloor;
  if (names > 0 && rows > allowed / names) {
    return ParseError(file_, 4,
                      std::to_string(names) + " marker names for " + std::to_string(rows) +
                          " rows are more samples than the " + std::to_string(row_bytes) +
                          " bytes of rows hold (is line 4 right?)");
  }
  loaded_.trajectories.positions_m.reserve(rows * names);
  loaded_.frame_times_s.reserve(rows);
  loaded_.frame_numbers.reserve(rows);
  return Status::Ok();
}

// Lines 1 to 3: PathFileType, the header keys and their values.
Status TrcParser::ParseHeaderLines(Header* header) {
  std::string_view line1, keys, values;
  if (!lines_.Next(&line1)) return ParseError(file_, 0, "empty file");
  {
    const std::vector<std::string_view> w = text::SplitFields(line1);
    if (w.empty() || !EqualsIgnoreCase(w[0], "PathFileType")) {
      return Error("not a TRC file: line 1 should start with PathFileType, found " +
                   Quote(w.empty() ? std::string_view() : w[0]));
    }
  }
  if (!lines_.Next(&keys)) return Error("file ends before the DataRate ... keys (line 2)");
  if (!lines_.Next(&values)) return Error("file ends before the header values (line 3)");
  return ParseHeader(keys, values, header);
}

Status TrcParser::ApplyRateAndUnits(const Header& header) {
  MarkerTrajectories& t = loaded_.trajectories;
  if (header.data_rate) {
    t.frame_rate_hz = *header.data_rate;
  } else if (header.camera_rate) {
    t.frame_rate_hz = *header.camera_rate;
    Warn(3, "DataRate missing or not positive; CameraRate used");
  } else {
    return ParseError(file_, 3, "no positive DataRate (or CameraRate)");
  }
  LengthUnit unit = LengthUnit::kMillimetre;
  if (header.units.empty()) {
    Warn(3, "no Units; millimetres assumed");
    loaded_.length_unit = "mm";
  } else {
    const std::optional<LengthUnit> parsed = ParseLengthUnit(header.units);
    if (!parsed || *parsed == LengthUnit::kCmuAsf) {
      return ParseError(file_, 3, "unknown Units " + Quote(header.units) + " (mm, cm, m or in)");
    }
    unit = *parsed;
    loaded_.length_unit = header.units;
  }
  const std::optional<int> shift = DecimalShift(unit);
  exact_shift_ = shift.has_value();
  shift_ = shift.value_or(0);
  metres_per_unit_ = MetresPerUnit(unit);
  return Status::Ok();
}

// Line 4, then line 5: X1 Y1 Z1 ...; a file without it starts its rows
// there.
Result<std::string_view> TrcParser::ParseMarkerNames(const Header& header) {
  MarkerTrajectories& t = loaded_.trajectories;
  std::string_view names_line;
  if (!lines_.Next(&names_line)) return Error("file ends before the marker names (line 4)");
  // Names are the non-empty cells after Frame# and Time: real files put
  // one name every three cells, some (OpenSim's own) every two. Counted
  // first, so that names out of proportion to the rows are refused before
  // they are copied.
  std::vector<std::string_view> name_cells;
  Cells(names_line, &name_cells);
  name_cells.erase(name_cells.begin(),
                   name_cells.begin() + std::min<std::ptrdiff_t>(2, std::ssize(name_cells)));
  std::erase_if(name_cells, [](std::string_view cell) { return cell.empty(); });
  if (name_cells.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    return ParseError(file_, 4, "too many marker names");
  }
  num_markers_ = static_cast<int>(name_cells.size());

  std::string_view line;
  std::string_view first_row;
  if (lines_.Next(&line) && !Trim(line).empty()) {
    Cells(line, &cells_);
    double number = 0;
    if (!cells_.empty() && ParseNumber(cells_[0], 0, &number) == NumberResult::kOk)
      first_row = line;
  }
  MOCAP_RETURN_IF_ERROR(ReserveRows(first_row));

  t.marker_names.assign(name_cells.begin(), name_cells.end());
  name_cells = {};
  if (MakeUnique(&t.marker_names)) Warn(4, "marker names repeat; repeats get a _<n> suffix");
  if (header.num_markers && *header.num_markers != num_markers_) {
    Warn(4, "NumMarkers is " + std::to_string(*header.num_markers) + " but line 4 names " +
                std::to_string(num_markers_) + " markers; the names are used");
  }
  if (!first_row.empty()) Warn(5, "no X1 Y1 Z1 line; data starts on line 5");
  return first_row;
}

// The data rows; `first_row` is line 5 when it holds data.
Status TrcParser::ParseRows(std::string_view first_row) {
  const MarkerTrajectories& t = loaded_.trajectories;
  int last_row_line = 0;
  bool last_row_terminated = true;
  if (!first_row.empty()) {
    MOCAP_RETURN_IF_ERROR(ParseRow(first_row));
    last_row_line = lines_.line_number();
    last_row_terminated = lines_.terminated();
  }
  std::string_view line;
  while (lines_.Next(&line)) {
    if (Trim(line).empty()) continue;  // blank line before the data, trailing lines
    MOCAP_RETURN_IF_ERROR(ParseRow(line));
    last_row_line = lines_.line_number();
    last_row_terminated = lines_.terminated();
  }
  // The end of the data: a file cut inside its last row reads as a shorter
  // number or a shorter row, so say where.
  if (last_row_line > 0) {
    const std::size_t promised = 2 + 3 * static_cast<std::size_t>(num_markers_);
    const bool short_row = last_row_cells_ < promised &&
                           (t.num_frames == 1 || last_row_cells_ < most_row_cells_before_last_);
    const std::string holds = std::to_string(last_row_cells_ >= 2 ? last_row_cells_ - 2 : 0) +
                              " of the " + std::to_string(promised - 2) + " values line 4 promises";
    if (!last_row_terminated) {
      Warn(last_row_line,
           "the file ends without a newline inside the data; its last value may be cut" +
               (short_row ? " (the row holds " + holds + ")" : std::string()));
    } else if (short_row) {
      Warn(last_row_line, "the last row holds " + holds +
                              "; a file cut short? Its missing markers are left missing");
    }
  }
  return Status::Ok();
}

// The rows are the truth; say where the header or the columns disagree.
void TrcParser::CheckFrameNumbersAndTimes(const Header& header) {
  MarkerTrajectories& t = loaded_.trajectories;
  if (header.num_frames && *header.num_frames != t.num_frames) {
    Warn(3, "NumFrames is " + std::to_string(*header.num_frames) + " but the file has " +
                std::to_string(t.num_frames) + " rows; the rows are used");
  }
  const std::vector<long long>& numbers = loaded_.frame_numbers;
  for (std::size_t i = 1; i < numbers.size(); ++i) {
    if (numbers[i] != numbers[i - 1] + 1) {
      Warn(0, "Frame# goes from " + std::to_string(numbers[i - 1]) + " to " +
                  std::to_string(numbers[i]) + " at row " + std::to_string(i + 1) +
                  "; rows are taken as consecutive frames");
      break;
    }
  }
  const std::vector<double>& times = loaded_.frame_times_s;
  t.first_time_s = !times.empty() && std::isfinite(times[0])
                       ? times[0]
                       : (t.first_frame_number - 1) / t.frame_rate_hz;
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double expected = t.TimeS(static_cast<int>(i));
    // Writers round the time column (to ms at 60 Hz): allow half a frame.
    if (std::isfinite(times[i]) && std::abs(times[i] - expected) > 0.5 / t.frame_rate_hz) {
      Warn(0, "row " + std::to_string(i + 1) + " has time " + std::to_string(times[i]) +
                  " s where DataRate " + std::to_string(t.frame_rate_hz) + " Hz puts " +
                  std::to_string(expected) + " s; the rows are taken as frames at DataRate");
      break;
    }
  }
}

Result<LoadedMarkers> TrcParser::Parse() {
  loaded_.format = MarkerFileFormat::kTrc;
  MarkerTrajectories& t = loaded_.trajectories;
  t.up_axis = Axis::kY;  // TRC does not say; OpenSim's convention
  Header header;
  MOCAP_RETURN_IF_ERROR(ParseHeaderLines(&header));
  MOCAP_RETURN_IF_ERROR(ApplyRateAndUnits(header));
  MOCAP_ASSIGN_OR_RETURN(const std::string_view first_row, ParseMarkerNames(header));
  MOCAP_RETURN_IF_ERROR(ParseRows(first_row));
  if (t.num_frames == 0) {
    const long long start = header.orig_start_frame.value_or(1);
    t.first_frame_number =
        start >= std::numeric_limits<int>::min() && start <= std::numeric_limits<int>::max()
            ? static_cast<int>(start)
            : 1;
  }
  CheckFrameNumbersAndTimes(header);
  return std::move(loaded_);
}

// Coordinate `metres` written in the unit 10^-shift m, from its shortest
// round-trip decimal: the digits stay, the exponent moves.
void AppendCoordinate(std::string& out, double metres, int shift) {
  char buffer[64];
  if (metres == 0.0) {
    out += std::signbit(metres) ? "-0" : "0";
    return;
  }
  const auto r =
      std::to_chars(buffer, buffer + sizeof(buffer), metres, std::chars_format::scientific);
  const std::string_view sci(buffer, static_cast<std::size_t>(r.ptr - buffer));
  // "-d.ddde-XX": sign, digits, exponent.
  std::size_t i = 0;
  const bool negative = sci[0] == '-';
  if (negative) ++i;
  std::string digits;
  const std::size_t e = sci.find('e');
  for (; i < e; ++i) {
    if (sci[i] != '.') digits += sci[i];
  }
  long long exponent = 0;
  text::ParseInt(sci.substr(e + 1), &exponent);
  exponent += shift;
  if (negative) out += '-';
  const long long n = static_cast<long long>(digits.size());
  if (exponent >= -5 && exponent < 16) {
    const long long point = exponent + 1;  // digits before the decimal point
    if (point <= 0) {
      out += "0.";
      out.append(static_cast<std::size_t>(-point), '0');
      out += digits;
    } else if (point >= n) {
      out += digits;
      out.append(static_cast<std::size_t>(point - n), '0');
    } else {
      out.append(digits, 0, static_cast<std::size_t>(point));
      out += '.';
      out.append(digits, static_cast<std::size_t>(point), std::string::npos);
    }
    return;
  }
  out += digits[0];
  if (n > 1) {
    out += '.';
    out.append(digits, 1, std::string::npos);
  }
  out += 'e';
  out += std::to_string(exponent);
}

void AppendShortest(std::string& out, double value) {
  char buffer[64];
  const auto r = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out.append(buffer, r.ptr);
}

}  // namespace

Result<LoadedMarkers> ParseTrc(std::string_view text, std::string_view file_name) {
  return TrcParser(text, file_name).Parse();
}

Result<std::string> FormatTrc(const MarkerTrajectories& t, const TrcWriteOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateTrajectories(t));
  const std::optional<int> shift = DecimalShift(options.unit);
  if (!shift) {
    return InvalidArgumentError("TRC output units must be mm, cm or m, not " +
                                std::string(LengthUnitName(options.unit)));
  }
  for (const std::string& name : t.marker_names) {
    if (Trim(name) != name || name.find_first_of("\t\r\n") != std::string::npos) {
      return InvalidArgumentError("TRC marker name " + Quote(name) +
                                  " has tabs, line breaks or blanks at its ends");
    }
  }
  if (!std::isfinite(t.first_time_s)) return InvalidArgumentError("TRC first time is not finite");
  const std::size_t frame_count = static_cast<std::size_t>(t.num_frames);
  if ((!options.frame_numbers.empty() && options.frame_numbers.size() != frame_count) ||
      (!options.frame_times_s.empty() && options.frame_times_s.size() != frame_count)) {
    return InvalidArgumentError("TRC Frame# and Time columns must have one entry per frame (" +
                                std::to_string(frame_count) + "), not " +
                                std::to_string(options.frame_numbers.size()) + " and " +
                                std::to_string(options.frame_times_s.size()));
  }
  std::string out;
  const std::size_t m = static_cast<std::size_t>(t.num_markers());
  out.reserve(256 + 16 * m + static_cast<std::size_t>(t.num_frames) * (16 + 30 * m));
  out += "PathFileType\t4\t(X/Y/Z)\t";
  out += options.file_name.empty() ? "markers.trc" : options.file_name;
  out +=
      "\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrig"
      "NumFrames\n";
  const std::string frames = std::to_string(t.num_frames);
  AppendShortest(out, t.frame_rate_hz);
  out += '\t';
  AppendShortest(out, t.frame_rate_hz);
  out += '\t' + frames + '\t' + std::to_string(m) + '\t' +
         std::string(LengthUnitName(options.unit)) + '\t';
  AppendShortest(out, t.frame_rate_hz);
  out += '\t' + std::to_string(t.first_frame_number) + '\t' + frames + "\nFrame#\tTime";
  for (const std::string& name : t.marker_names) out += "\t" + name + "\t\t";
  out += "\n\t";
  for (std::size_t i = 1; i <= m; ++i) {
    const std::string n = std::to_string(i);
    out += "\tX" + n + "\tY" + n + "\tZ" + n;
  }
  out += "\n\n";
  for (int f = 0; f < t.num_frames; ++f) {
    const auto row = static_cast<std::size_t>(f);
    out += std::to_string(options.frame_numbers.empty()
                              ? static_cast<long long>(t.first_frame_number) + f
                              : options.frame_numbers[row]);
    out += '\t';
    // A time that overflows (absurdly low rates) is left empty, which
    // readers take as "not given".
    const double time_s = !options.frame_times_s.empty() ? options.frame_times_s[row]
                          : f == 0                       ? t.first_time_s
                                                         : t.TimeS(f);
    if (std::isfinite(time_s)) AppendShortest(out, time_s);
    for (std::size_t k = 0; k < m; ++k) {
      const Eigen::Vector3d& p = t.At(f, static_cast<int>(k));
      const bool present = p.allFinite();
      for (int c = 0; c < 3; ++c) {
        out += '\t';
        if (present) AppendCoordinate(out, p[c], *shift);  // missing: an empty cell
      }
    }
    out += '\n';
  }
  return out;
}

}  // namespace mocap::reconstruct
