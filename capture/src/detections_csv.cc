// The detections CSV: one row per blob (or per frame without blobs).
#include <algorithm>
#include <array>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <unordered_map>
#include <utility>

#include "mocap/capture/recording.h"
#include "mocap/core/csv.h"
#include "mocap/core/file_io.h"
#include "mocap/core/text.h"
#include "recording_internal.h"

namespace mocap::capture {
namespace {

namespace fs = std::filesystem;
using std::chrono::nanoseconds;
using namespace recording_internal;
using text::Quote;
using text::Trim;

// Nanoseconds as exact decimal seconds ("-12.000000500").
void AppendNsAsSeconds(std::string& out, std::int64_t ns) {
  const std::uint64_t magnitude =
      ns < 0 ? static_cast<std::uint64_t>(-(ns + 1)) + 1 : static_cast<std::uint64_t>(ns);
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%s%llu.%09llu", ns < 0 ? "-" : "",
                static_cast<unsigned long long>(magnitude / 1000000000u),
                static_cast<unsigned long long>(magnitude % 1000000000u));
  out += buffer;
}

// Decimal seconds to nanoseconds: exactly for plain decimals with up to nine
// fraction digits (what we write), rounded for anything else a number can be.
bool ParseSecondsAsNs(std::string_view field, std::int64_t* ns) {
  std::string_view s = field;
  bool negative = false;
  if (!s.empty() && (s.front() == '-' || s.front() == '+')) {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  const std::size_t dot = s.find('.');
  const std::string_view whole = s.substr(0, dot);
  const std::string_view fraction = dot == std::string_view::npos ? "" : s.substr(dot + 1);
  const auto all_digits = [](std::string_view t) {
    return std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (!whole.empty() && whole.size() <= 10 && fraction.size() <= 9 && all_digits(whole) &&
      all_digits(fraction)) {
    std::int64_t w = 0;
    for (char c : whole) w = w * 10 + (c - '0');
    std::int64_t f = 0;
    for (std::size_t i = 0; i < 9; ++i) f = f * 10 + (i < fraction.size() ? fraction[i] - '0' : 0);
    std::int64_t magnitude = 0;
    if (__builtin_mul_overflow(w, std::int64_t{1000000000}, &magnitude) ||
        __builtin_add_overflow(magnitude, f, &magnitude)) {
      return false;
    }
    *ns = negative ? -magnitude : magnitude;
    return true;
  }
  double seconds = 0.0;
  if (!text::ParseDouble(field, &seconds)) return false;
  const double value_ns = std::round(seconds * 1e9);
  if (!(std::fabs(value_ns) < 9.2e18)) return false;
  *ns = static_cast<std::int64_t>(value_ns);
  return true;
}

// Sums of many int64 without overflow.
__extension__ using Int128 = __int128;

enum CsvColumn {
  kColFrame,
  kColCamera,
  kColX,
  kColY,
  kColArea,
  kColRoundness,
  kColPeak,
  kColSum,
  kColSequence,
  kColExposure,
  kColArrival,
  kColSkew,
  kColSetTime,
  kColumnCount
};
constexpr std::array<std::string_view, kColumnCount> kColumnNames = {
    "frame",          "camera", "x_px",      "y_px",     "area_px",
    "roundness",      "peak",   "sum",       "sequence", "exposure_sensor_s",
    "arrival_host_s", "skew_s", "set_host_s"};
constexpr int kRequiredColumns = kColSkew;  // all before skew_s are required

// Per frame being assembled from CSV rows: where each slot and the set time
// came from, for the messages on disagreement.
struct PendingSet {
  FrameSet set;
  std::vector<int> slot_line;  // 0: no row yet
  int time_line = 0;
  std::int64_t time_ns = 0;  // relative to the origin
};

// The header's column positions.
struct CsvHeader {
  std::array<int, kColumnCount> field_of = MakeAbsentColumns();  // column -> field, -1: absent
  std::size_t field_count = 0;

  static constexpr std::array<int, kColumnCount> MakeAbsentColumns() {
    std::array<int, kColumnCount> absent{};
    absent.fill(-1);
    return absent;
  }
  bool Has(CsvColumn column) const { return field_of[static_cast<std::size_t>(column)] >= 0; }
};

// One line's fields, and its messages (file:line).
struct CsvLine {
  std::string_view file_name;
  int line_number = 0;
  const std::vector<std::string_view>& fields;
  const CsvHeader& header;

  Status Error(std::string_view what) const { return ParseError(file_name, line_number, what); }
  std::string_view Field(CsvColumn column) const {
    return fields[static_cast<std::size_t>(header.field_of[static_cast<std::size_t>(column)])];
  }
  Status ColumnError(CsvColumn column, std::string_view what) const {
    return Error("column " + std::string(kColumnNames[static_cast<std::size_t>(column)]) + ": " +
                 std::string(what) + ", got " + Quote(Field(column)));
  }
};

// One row's values, parsed and checked on their own.
struct CsvRow {
  std::int64_t frame = 0;
  std::size_t camera = 0;
  bool has_blob = false;
  Blob blob;
  std::int64_t sequence = 0;
  std::int64_t exposure_ns = 0;
  std::int64_t arrival_host_ns = 0;
  double skew_s = 0.0;
  bool has_set_time = false;
  std::int64_t set_ns = 0;  // relative to the origin
};

Status ParseCsvHeader(const CsvLine& line, CsvHeader* header) {
  for (std::size_t f = 0; f < line.fields.size(); ++f) {
    const auto* it = std::find(kColumnNames.begin(), kColumnNames.end(), line.fields[f]);
    if (it == kColumnNames.end()) {
      return line.Error("unknown column " + Quote(line.fields[f]) + " in the header");
    }
    const auto column = static_cast<std::size_t>(it - kColumnNames.begin());
    if (header->field_of[column] >= 0) {
      return line.Error("column " + Quote(line.fields[f]) + " appears twice");
    }
    header->field_of[column] = static_cast<int>(f);
  }
  for (int c = 0; c < kRequiredColumns; ++c) {
    if (header->field_of[static_cast<std::size_t>(c)] < 0) {
      return line.Error("header lacks column '" +
                        std::string(kColumnNames[static_cast<std::size_t>(c)]) + "'");
    }
  }
  header->field_count = line.fields.size();
  return Status::Ok();
}

// Blob columns: all empty (a frame without blobs) or all numbers.
Status ParseCsvBlob(const CsvLine& line, CsvRow* row) {
  bool blob_empty = false;
  for (CsvColumn c : {kColX, kColY, kColArea, kColRoundness, kColPeak, kColSum}) {
    (line.Field(c).empty() ? blob_empty : row->has_blob) = true;
  }
  if (!row->has_blob) return Status::Ok();
  Blob& blob = row->blob;
  double x = 0.0;
  double y = 0.0;
  if (!text::ParseDouble(line.Field(kColX), &x))
    return line.ColumnError(kColX, "expected a number");
  if (!text::ParseDouble(line.Field(kColY), &y))
    return line.ColumnError(kColY, "expected a number");
  blob.centroid_px = Eigen::Vector2d(x, y);
  const std::pair<CsvColumn, float*> floats[] = {{kColArea, &blob.area_px},
                                                 {kColRoundness, &blob.roundness},
                                                 {kColPeak, &blob.peak},
                                                 {kColSum, &blob.sum}};
  for (const auto& [column, value] : floats) {
    if (!text::ParseFloat(line.Field(column), value)) {
      return line.ColumnError(column, "expected a number within float range");
    }
  }
  if (blob_empty) {
    return line.Error("the blob columns x_px..sum must be all numbers or all empty");
  }
  return Status::Ok();
}

// sequence, exposure, arrival, skew and set time.
Status ParseCsvTiming(const CsvLine& line, std::int64_t origin_ns, CsvRow* row) {
  std::int64_t arrival_ns = 0;
  if (!ParseI64(line.Field(kColSequence), &row->sequence)) {
    return line.ColumnError(kColSequence, "expected an integer");
  }
  if (!ParseSecondsAsNs(line.Field(kColExposure), &row->exposure_ns)) {
    return line.ColumnError(kColExposure, "expected seconds");
  }
  if (!ParseSecondsAsNs(line.Field(kColArrival), &arrival_ns) ||
      !AddNs(origin_ns, arrival_ns, &row->arrival_host_ns)) {
    return line.ColumnError(kColArrival, "expected seconds");
  }
  if (line.header.Has(kColSkew) && !text::ParseDouble(line.Field(kColSkew), &row->skew_s)) {
    return line.ColumnError(kColSkew, "expected a number");
  }
  row->has_set_time = line.header.Has(kColSetTime);
  std::int64_t set_host_ns = 0;
  if (row->has_set_time && (!ParseSecondsAsNs(line.Field(kColSetTime), &row->set_ns) ||
                            !AddNs(origin_ns, row->set_ns, &set_host_ns))) {
    return line.ColumnError(kColSetTime, "expected seconds");
  }
  return Status::Ok();
}

Status ParseCsvRow(const CsvLine& line,
                   const std::unordered_map<std::string_view, int>& camera_index,
                   std::int64_t origin_ns, CsvRow* row) {
  if (line.fields.size() != line.header.field_count) {
    return line.Error(std::to_string(line.fields.size()) + " fields, the header has " +
                      std::to_string(line.header.field_count));
  }
  if (!ParseI64(line.Field(kColFrame), &row->frame) || row->frame < 0) {
    return line.ColumnError(kColFrame, "expected a frame index >= 0");
  }
  const auto camera_it = camera_index.find(line.Field(kColCamera));
  if (camera_it == camera_index.end()) {
    return line.ColumnError(kColCamera, "not a camera of the session");
  }
  row->camera = static_cast<std::size_t>(camera_it->second);
  MOCAP_RETURN_IF_ERROR(ParseCsvBlob(line, row));
  return ParseCsvTiming(line, origin_ns, row);
}

// Adds the row to its frame's set; rows of one frame (and camera) must agree.
Status AddCsvRow(const CsvLine& line, const CsvRow& row, std::size_t camera_count,
                 std::map<std::int64_t, PendingSet>& pending) {
  auto [it, inserted] = pending.try_emplace(row.frame);
  PendingSet& p = it->second;
  if (inserted) {
    p.set.index = row.frame;
    p.set.cameras.resize(camera_count);
    for (std::size_t c = 0; c < camera_count; ++c) {
      p.set.cameras[c].detections.camera = static_cast<int>(c);
    }
    p.slot_line.assign(camera_count, 0);
  }
  if (row.has_set_time) {
    if (p.time_line == 0) {
      p.time_line = line.line_number;
      p.time_ns = row.set_ns;
    } else if (p.time_ns != row.set_ns) {
      return line.ColumnError(
          kColSetTime, "differs from line " + std::to_string(p.time_line) + " of the same frame");
    }
  }
  CameraSlot& slot = p.set.cameras[row.camera];
  FrameDetections& d = slot.detections;
  const SensorTime exposure_start{nanoseconds(row.exposure_ns)};
  const HostTime arrival = HostFromNs(row.arrival_host_ns);
  if (!slot.present) {
    slot.present = true;
    slot.skew_s = row.skew_s;
    d.sequence = row.sequence;
    d.exposure_start = exposure_start;
    d.arrival = arrival;
    p.slot_line[row.camera] = line.line_number;
  } else {
    const std::string other =
        "differs from line " + std::to_string(p.slot_line[row.camera]) + " (same frame and camera)";
    if (d.sequence != row.sequence) return line.ColumnError(kColSequence, other);
    if (d.exposure_start != exposure_start) return line.ColumnError(kColExposure, other);
    if (d.arrival != arrival) return line.ColumnError(kColArrival, other);
    if (slot.skew_s != row.skew_s) return line.ColumnError(kColSkew, other);
  }
  if (row.has_blob) d.blobs.push_back(row.blob);
  return Status::Ok();
}

// The sets in frame order, each with its time (given, or the mean arrival).
Result<std::vector<FrameSet>> FinishPendingSets(std::map<std::int64_t, PendingSet>& pending,
                                                std::int64_t origin_ns,
                                                std::string_view file_name) {
  std::vector<FrameSet> sets;
  sets.reserve(pending.size());
  for (auto& [frame, p] : pending) {
    std::int64_t time_ns = p.time_ns;
    if (p.time_line == 0) {
      // No set times given: the mean arrival of the set's cameras.
      Int128 sum = 0;
      int n = 0;
      for (const CameraSlot& slot : p.set.cameras) {
        if (!slot.present) continue;
        sum += HostNs(slot.detections.arrival) - origin_ns;
        ++n;
      }
      time_ns = static_cast<std::int64_t>(sum / std::max(n, 1));
    }
    std::int64_t host_ns = 0;
    if (!AddNs(origin_ns, time_ns, &host_ns)) {
      return ParseError(file_name, p.time_line, "set time out of range");
    }
    p.set.time = HostFromNs(host_ns);
    sets.push_back(std::move(p.set));
  }
  return sets;
}

}  // namespace

std::string FormatDetectionsCsv(std::span<const FrameSet> sets, std::span<const CameraId> cameras,
                                HostTime origin) {
  std::string out;
  for (int c = 0; c < kColumnCount; ++c) {
    if (c > 0) out += ',';
    out += kColumnNames[static_cast<std::size_t>(c)];
  }
  out += '\n';
  const std::int64_t origin_ns = HostNs(origin);
  std::string timing;  // the columns after the blob's, the same for all its rows
  for (const FrameSet& set : sets) {
    for (std::size_t c = 0; c < set.cameras.size(); ++c) {
      const CameraSlot& slot = set.cameras[c];
      if (!slot.present) continue;
      MOCAP_CHECK(c < cameras.size(), "FormatDetectionsCsv: frame set " +
                                          std::to_string(set.index) +
                                          " has more slots than cameras");
      const FrameDetections& d = slot.detections;
      timing.clear();
      AppendI64(timing, d.sequence);
      timing += ',';
      AppendNsAsSeconds(timing, d.exposure_start.time_since_epoch().count());
      timing += ',';
      AppendNsAsSeconds(timing, HostNs(d.arrival) - origin_ns);
      timing += ',';
      AppendShortest(timing, slot.skew_s);
      timing += ',';
      AppendNsAsSeconds(timing, HostNs(set.time) - origin_ns);
      timing += '\n';
      const auto row_start = [&] {
        AppendI64(out, set.index);
        out += ',';
        out += cameras[c].str();
        out += ',';
      };
      if (d.blobs.empty()) {
        row_start();
        out += ",,,,,,";
        out += timing;
      }
      for (const Blob& b : d.blobs) {
        row_start();
        AppendShortest(out, b.centroid_px.x());
        out += ',';
        AppendShortest(out, b.centroid_px.y());
        out += ',';
        AppendShortest(out, b.area_px);
        out += ',';
        AppendShortest(out, b.roundness);
        out += ',';
        AppendShortest(out, b.peak);
        out += ',';
        AppendShortest(out, b.sum);
        out += ',';
        out += timing;
      }
    }
  }
  return out;
}

Result<std::vector<FrameSet>> ParseDetectionsCsv(std::string_view text, std::string_view file_name,
                                                 std::span<const CameraId> cameras,
                                                 HostTime origin) {
  std::unordered_map<std::string_view, int> camera_index;
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    camera_index.emplace(cameras[c].str(), static_cast<int>(c));
  }
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 byte-order mark

  CsvHeader header;
  std::map<std::int64_t, PendingSet> pending;
  const std::int64_t origin_ns = HostNs(origin);
  int line_number = 0;
  bool have_header = false;

  for (std::size_t pos = 0; pos < text.size();) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    if (Trim(line).empty()) continue;
    const std::vector<std::string_view> fields = text::SplitTrimmed(line);
    const CsvLine csv_line{file_name, line_number, fields, header};
    if (!have_header) {
      MOCAP_RETURN_IF_ERROR(ParseCsvHeader(csv_line, &header));
      have_header = true;
      continue;
    }
    CsvRow row;
    MOCAP_RETURN_IF_ERROR(ParseCsvRow(csv_line, camera_index, origin_ns, &row));
    MOCAP_RETURN_IF_ERROR(AddCsvRow(csv_line, row, cameras.size(), pending));
  }
  if (!have_header) return ParseError(file_name, 0, "empty: the header line is required");
  return FinishPendingSets(pending, origin_ns, file_name);
}

Status WriteDetectionsCsv(const fs::path& path, std::span<const FrameSet> sets,
                          std::span<const CameraId> cameras, HostTime origin) {
  return WriteFileAtomically(path, FormatDetectionsCsv(sets, cameras, origin));
}

Result<std::vector<FrameSet>> ReadDetectionsCsv(const fs::path& path,
                                                std::span<const CameraId> cameras,
                                                HostTime origin) {
  MOCAP_ASSIGN_OR_RETURN(const std::string text,
                         ReadFileLimited(path, std::numeric_limits<std::int64_t>::max() - 1));
  return ParseDetectionsCsv(text, path.string(), cameras, origin);
}

Result<std::vector<CameraId>> ReadDetectionsCsvCameras(const fs::path& path) {
  MOCAP_ASSIGN_OR_RETURN(CsvReader csv, CsvReader::Open(path));
  MOCAP_ASSIGN_OR_RETURN(const int column, csv.Column(kColumnNames[kColCamera]));
  std::vector<CameraId> ids;
  std::set<std::string, std::less<>> seen;  // copies: a row's views end at Next()
  while (csv.Next()) {
    const auto field = csv.Field(column);
    if (field.ok() && !field->empty() && seen.emplace(*field).second)
      ids.emplace_back(std::string(*field));
  }
  return ids;
}

}  // namespace mocap::capture
