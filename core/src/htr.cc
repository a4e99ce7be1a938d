#include "mocap/core/htr.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <unordered_map>

#include "mocap/core/file_io.h"
#include "mocap/core/text.h"

namespace mocap {
namespace {

using text::EqualsIgnoreCase;
using text::LineReader;
using text::ParseDouble;
using text::ParseInt;
using text::Quote;
using text::SplitFields;

// Motion Analysis writes 9999999 for a missing value; anything this large is
// not a real translation (mm) or angle.
constexpr double kMissingThreshold = 9.0e6;
constexpr double kMissingValue = 9999999.0;

// Seven numbers of a base-position or frame row: Tx Ty Tz Rx Ry Rz and bone
// length (base) or bone scale factor (frame).
struct HtrRow {
  int line = 0;
  double values[7] = {};
  bool missing = false;
};

struct HtrHeader {
  std::optional<long long> num_segments;
  std::optional<long long> num_frames;
  std::optional<double> frame_rate_hz;
  EulerOrder euler_order = EulerOrder::kZYX;
  bool euler_order_seen = false;
  LengthUnit length_unit = LengthUnit::kMillimetre;
  bool units_seen = false;
  bool degrees = true;
  Axis up_axis = Axis::kY;
  Axis bone_axis = Axis::kY;
  double scale_factor = 1.0;
  bool is_gtr = false;
};

std::optional<Axis> ParseAxis(std::string_view text) {
  if (!text.empty() && (text.front() == '+' || text.front() == '-')) {
    text.remove_prefix(1);
  }
  if (EqualsIgnoreCase(text, "x")) return Axis::kX;
  if (EqualsIgnoreCase(text, "y")) return Axis::kY;
  if (EqualsIgnoreCase(text, "z")) return Axis::kZ;
  return std::nullopt;
}

enum class Section { kNone, kHeader, kHierarchy, kBase, kSegment, kEnd };

class HtrParser {
 public:
  HtrParser(std::string_view text, std::string_view file_name, const HtrReadOptions& options)
      : reader_(text, std::string(file_name)), options_(options) {}

  Result<LoadedMotion> Parse();

 private:
  Status HeaderLine(const std::vector<std::string_view>& f);
  // Header keywords: those about the file and its size (nullopt for any
  // other keyword), and those about conventions and units (and unknown ones).
  std::optional<Status> FileHeaderLine(std::string_view key, std::string_view value);
  Status ConventionHeaderLine(std::string_view key, std::string_view value);
  Status HeaderNumber(std::string_view key, std::string_view value, double* out) const;
  Status HeaderCount(std::string_view key, std::string_view value,
                     std::optional<long long>* out) const;
  Status HierarchyLine(const std::vector<std::string_view>& f);
  Status RowLine(const std::vector<std::string_view>& f, bool base, HtrRow* row);
  Status EnterSection(std::string_view name);
  Status ReadLines();
  Status BaseLine(const std::vector<std::string_view>& f);
  Status CheckSectionsAndWarn();
  Result<Skeleton> BuildSkeleton();
  // Hierarchy entries (child, parent) in file order, checked against
  // [BasePosition] and the header.
  Result<std::vector<std::pair<std::string, std::string>>> SkeletonEntries();
  Status AddBaseSegment(const std::pair<std::string, std::string>& entry, Skeleton& skeleton);
  Result<int> CountFrameRows(const Skeleton& skeleton);
  Motion BuildMotion(const Skeleton& skeleton, int num_frames);
  Status Error(std::string_view what) const { return reader_.Error(what); }

  LineReader reader_;
  HtrReadOptions options_;
  HtrHeader header_;
  Section section_ = Section::kNone;
  std::vector<std::string> warnings_;

  // Hierarchy in file order: child -> (parent, line).
  std::vector<std::pair<std::string, std::string>> hierarchy_;
  std::unordered_map<std::string, int> hierarchy_line_;
  std::map<std::string, HtrRow> base_;
  // Frame rows per segment name, in row order.
  std::unordered_map<std::string, std::vector<HtrRow>> frames_;
  std::unordered_map<std::string, int> block_line_;
  std::string current_segment_;
  bool hierarchy_seen_ = false;
  bool base_seen_ = false;
  bool end_seen_ = false;
};

Status HtrParser::EnterSection(std::string_view name) {
  if (EqualsIgnoreCase(name, "Header")) {
    section_ = Section::kHeader;
  } else if (EqualsIgnoreCase(name, "SegmentNames&Hierarchy")) {
    section_ = Section::kHierarchy;
    hierarchy_seen_ = true;
  } else if (EqualsIgnoreCase(name, "BasePosition")) {
    section_ = Section::kBase;
    base_seen_ = true;
  } else if (EqualsIgnoreCase(name, "EndOfFile")) {
    section_ = Section::kEnd;
    end_seen_ = true;
  } else {
    if (!base_seen_) {
      return Error("unexpected section [" + std::string(name) +
                   "] before [BasePosition]; expected [Header], "
                   "[SegmentNames&Hierarchy] or [BasePosition]");
    }
    const std::string segment(name);
    if (base_.count(segment) == 0) {
      return Error("frame block [" + segment +
                   "] names a segment that has no [BasePosition] entry");
    }
    if (block_line_.count(segment) != 0) {
      return Error("second frame block for segment '" + segment + "' (first at line " +
                   std::to_string(block_line_[segment]) + ")");
    }
    block_line_[segment] = reader_.line_number();
    frames_[segment];
    current_segment_ = segment;
    section_ = Section::kSegment;
  }
  return Status::Ok();
}

Status HtrParser::HeaderNumber(std::string_view key, std::string_view value, double* out) const {
  if (!ParseDouble(value, out)) {
    return Error("expected a number after " + std::string(key) + ", got " + Quote(value));
  }
  return Status::Ok();
}

Status HtrParser::HeaderCount(std::string_view key, std::string_view value,
                              std::optional<long long>* out) const {
  long long v = 0;
  if (!ParseInt(value, &v) || v < 0) {
    return Error("expected a non-negative integer after " + std::string(key) + ", got " +
                 Quote(value));
  }
  *out = v;
  return Status::Ok();
}

Status HtrParser::HeaderLine(const std::vector<std::string_view>& f) {
  const std::string_view key = f[0];
  if (f.size() < 2) {
    return Error("header keyword " + Quote(key) + " has no value");
  }
  const std::string_view value = f[1];
  if (std::optional<Status> status = FileHeaderLine(key, value)) return *std::move(status);
  return ConventionHeaderLine(key, value);
}

std::optional<Status> HtrParser::FileHeaderLine(std::string_view key, std::string_view value) {
  if (EqualsIgnoreCase(key, "FileType")) {
    if (EqualsIgnoreCase(value, "gtr")) {
      header_.is_gtr = true;
    } else if (!EqualsIgnoreCase(value, "htr")) {
      return Error("FileType " + Quote(value) + " is not htr or gtr");
    }
  } else if (EqualsIgnoreCase(key, "DataType")) {
    if (EqualsIgnoreCase(value, "HTR2")) {
      return UnsupportedError(reader_.file_name() + ":" + std::to_string(reader_.line_number()) +
                              ": DataType HTR2 (frame-major HTR) is not supported");
    }
    if (!EqualsIgnoreCase(value, "HTRS")) {
      warnings_.push_back("DataType " + std::string(value) + " read as HTRS");
    }
  } else if (EqualsIgnoreCase(key, "FileVersion")) {
    // Only version 1 exists in the wild.
  } else if (EqualsIgnoreCase(key, "NumSegments")) {
    return HeaderCount(key, value, &header_.num_segments);
  } else if (EqualsIgnoreCase(key, "NumFrames")) {
    return HeaderCount(key, value, &header_.num_frames);
  } else if (EqualsIgnoreCase(key, "DataFrameRate")) {
    double rate = 0.0;
    MOCAP_RETURN_IF_ERROR(HeaderNumber(key, value, &rate));
    if (!(rate > 0.0)) return Error("DataFrameRate must be positive, got " + Quote(value));
    header_.frame_rate_hz = rate;
  } else {
    return std::nullopt;
  }
  return Status::Ok();
}

Status HtrParser::ConventionHeaderLine(std::string_view key, std::string_view value) {
  if (EqualsIgnoreCase(key, "EulerRotationOrder")) {
    auto order = ParseEulerOrder(value);
    if (!order) {
      return Error("unknown EulerRotationOrder " + Quote(value) +
                   ", expected one of XYZ XZY YXZ YZX ZXY ZYX");
    }
    header_.euler_order = *order;
    header_.euler_order_seen = true;
  } else if (EqualsIgnoreCase(key, "CalibrationUnits")) {
    auto unit = ParseLengthUnit(value);
    if (!unit || *unit == LengthUnit::kCmuAsf) {
      return Error("unknown CalibrationUnits " + Quote(value) + ", expected mm, cm, m or in");
    }
    header_.length_unit = *unit;
    header_.units_seen = true;
  } else if (EqualsIgnoreCase(key, "RotationUnits")) {
    if (EqualsIgnoreCase(value, "degrees") || EqualsIgnoreCase(value, "deg")) {
      header_.degrees = true;
    } else if (EqualsIgnoreCase(value, "radians") || EqualsIgnoreCase(value, "rad")) {
      header_.degrees = false;
    } else {
      return Error("unknown RotationUnits " + Quote(value) + ", expected Degrees or Radians");
    }
  } else if (EqualsIgnoreCase(key, "GlobalAxisofGravity")) {
    auto axis = ParseAxis(value);
    if (!axis) return Error("GlobalAxisofGravity " + Quote(value) + " is not X, Y or Z");
    header_.up_axis = *axis;
  } else if (EqualsIgnoreCase(key, "BoneLengthAxis")) {
    auto axis = ParseAxis(value);
    if (!axis) return Error("BoneLengthAxis " + Quote(value) + " is not X, Y or Z");
    header_.bone_axis = *axis;
  } else if (EqualsIgnoreCase(key, "ScaleFactor")) {
    MOCAP_RETURN_IF_ERROR(HeaderNumber(key, value, &header_.scale_factor));
    if (header_.scale_factor != 1.0) {
      warnings_.push_back("header ScaleFactor " + std::string(value) +
                          " is recorded but not applied to the data");
    }
  } else {
    warnings_.push_back(reader_.file_name() + ":" + std::to_string(reader_.line_number()) +
                        ": unknown header keyword " + Quote(key) + " ignored");
  }
  return Status::Ok();
}

Status HtrParser::HierarchyLine(const std::vector<std::string_view>& f) {
  if (f.size() != 2) {
    return Error("expected 'child parent' in [SegmentNames&Hierarchy], got " +
                 std::to_string(f.size()) + " fields");
  }
  const std::string child(f[0]);
  const std::string parent(f[1]);
  if (EqualsIgnoreCase(child, "GLOBAL")) return Error("segment may not be named GLOBAL");
  if (child == parent) return Error("segment '" + child + "' is its own parent");
  for (const auto& [c, p] : hierarchy_) {
    if (c != child) continue;
    if (p == parent) {  // some writers repeat lines
      warnings_.push_back(reader_.file_name() + ":" + std::to_string(reader_.line_number()) +
                          ": duplicated hierarchy line for '" + child + "' ignored");
      return Status::Ok();
    }
    return Error("segment '" + child + "' given a second parent '" + parent + "' (first '" + p +
                 "' at line " + std::to_string(hierarchy_line_[child]) + ")");
  }
  hierarchy_.emplace_back(child, parent);
  hierarchy_line_[child] = reader_.line_number();
  return Status::Ok();
}

Status HtrParser::RowLine(const std::vector<std::string_view>& f, bool base, HtrRow* row) {
  const char* what =
      base ? "'name Tx Ty Tz Rx Ry Rz BoneLength'" : "'frame Tx Ty Tz Rx Ry Rz ScaleFactor'";
  if (f.size() != 8) {
    return Error(std::string("expected 8 fields ") + what + ", got " + std::to_string(f.size()));
  }
  if (!base) {
    long long frame_number = 0;
    if (!ParseInt(f[0], &frame_number)) {
      return Error("expected a frame number, got " + Quote(f[0]));
    }
  }
  row->line = reader_.line_number();
  for (int i = 0; i < 7; ++i) {
    if (!ParseDouble(f[i + 1], &row->values[i])) {
      return Error("field " + std::to_string(i + 2) + ": expected a number, got " +
                   Quote(f[i + 1]));
    }
    if (std::abs(row->values[i]) > kMissingThreshold) row->missing = true;
  }
  return Status::Ok();
}

Result<std::vector<std::pair<std::string, std::string>>> HtrParser::SkeletonEntries() {
  // Names in file order: from the hierarchy, or (GTR) from [BasePosition].
  std::vector<std::pair<std::string, std::string>> entries = hierarchy_;
  if (!hierarchy_seen_) {
    if (!header_.is_gtr) {
      return ParseError(reader_.file_name(), 0,
                        "no [SegmentNames&Hierarchy] section (only GTR files may omit it)");
    }
    for (const auto& [name, row] : base_) entries.emplace_back(name, "GLOBAL");
  }
  if (header_.num_segments && *header_.num_segments != static_cast<long long>(entries.size())) {
    return ParseError(reader_.file_name(), 0,
                      "header says NumSegments " + std::to_string(*header_.num_segments) +
                          " but the hierarchy lists " + std::to_string(entries.size()));
  }
  std::set<std::string> names;
  for (const auto& [child, parent] : entries) names.insert(child);
  for (const auto& [name, row] : base_) {
    if (names.count(name) == 0) {
      return ParseError(reader_.file_name(), row.line,
                        "[BasePosition] names unknown segment '" + name + "'");
    }
  }
  for (const auto& [child, parent] : entries) {
    if (!EqualsIgnoreCase(parent, "GLOBAL") && names.count(parent) == 0) {
      return ParseError(reader_.file_name(), hierarchy_line_[child],
                        "parent '" + parent + "' of '" + child + "' is not a segment");
    }
    if (base_.count(child) == 0) {
      return ParseError(reader_.file_name(), hierarchy_line_[child],
                        "segment '" + child + "' has no [BasePosition] entry");
    }
  }
  return entries;
}

// Adds the segment of `entry` (its parent already added) with its base pose.
Status HtrParser::AddBaseSegment(const std::pair<std::string, std::string>& entry,
                                 Skeleton& skeleton) {
  const double m_per_unit = MetresPerUnit(header_.length_unit);
  const double rad_per_unit = header_.degrees ? kPi / 180.0 : 1.0;
  const auto axes = EulerAxes(header_.euler_order);
  const auto& [child, parent] = entry;
  Segment s;
  s.name = child;
  if (!EqualsIgnoreCase(parent, "GLOBAL")) s.parent = *skeleton.Find(parent);
  const HtrRow& b = base_[child];
  if (b.missing) {
    return ParseError(reader_.file_name(), b.line,
                      "base position of '" + child + "' is marked missing");
  }
  Eigen::Vector3d angles;
  for (int k = 0; k < 3; ++k) angles[k] = b.values[3 + axes[k]] * rad_per_unit;
  s.parent_from_segment_base =
      RigidTransform(RotationFromEuler(header_.euler_order, angles),
                     Eigen::Vector3d(b.values[0], b.values[1], b.values[2]) * m_per_unit);
  s.bone_length_m = b.values[6] * m_per_unit;
  auto index = skeleton.AddSegment(std::move(s));
  if (!index.ok()) return index.status();
  return Status::Ok();
}

Result<Skeleton> HtrParser::BuildSkeleton() {
  MOCAP_ASSIGN_OR_RETURN(const auto entries, SkeletonEntries());
  Skeleton skeleton;
  skeleton.set_bone_axis(header_.bone_axis);
  // Parents before children, otherwise in file order: before a segment is
  // added its unadded ancestors are, found with an explicit stack (no
  // recursion, so a long chain cannot overflow the call stack).
  std::unordered_map<std::string, std::size_t> entry_of;
  for (std::size_t i = 0; i < entries.size(); ++i) entry_of[entries[i].first] = i;
  enum class State : unsigned char { kNew, kOnStack, kAdded };
  std::vector<State> state(entries.size(), State::kNew);
  for (std::size_t first = 0; first < entries.size(); ++first) {
    std::vector<std::size_t> stack;
    if (state[first] == State::kNew) stack.push_back(first);
    while (!stack.empty()) {
      const std::size_t j = stack.back();
      const std::string& parent = entries[j].second;
      const bool ready =
          EqualsIgnoreCase(parent, "GLOBAL") || state[entry_of[parent]] == State::kAdded;
      if (ready) {
        MOCAP_RETURN_IF_ERROR(AddBaseSegment(entries[j], skeleton));
        state[j] = State::kAdded;
        stack.pop_back();
        continue;
      }
      const std::size_t p = entry_of[parent];
      if (state[p] == State::kOnStack) {
        return ParseError(reader_.file_name(), hierarchy_line_[entries[j].first],
                          "hierarchy has a cycle through '" + entries[j].first + "'");
      }
      state[j] = State::kOnStack;
      stack.push_back(p);
    }
  }
  return skeleton;
}

Status HtrParser::BaseLine(const std::vector<std::string_view>& f) {
  HtrRow row;
  MOCAP_RETURN_IF_ERROR(RowLine(f, /*base=*/true, &row));
  const std::string name(f[0]);
  if (hierarchy_seen_ && hierarchy_line_.count(name) == 0) {
    return Error("[BasePosition] names unknown segment '" + name + "'");
  }
  if (base_.count(name) != 0) {
    return Error("second [BasePosition] entry for '" + name + "'");
  }
  base_[name] = row;
  return Status::Ok();
}

Status HtrParser::ReadLines() {
  std::string_view line;
  while (reader_.Next(&line)) {
    const std::string_view content = text::Trim(text::StripComment(line, '#'));
    if (content.empty()) continue;
    if (section_ == Section::kEnd) {
      return Error("content after [EndOfFile]: " + Quote(content));
    }
    if (content.front() == '[') {
      if (content.back() != ']' || content.size() < 3) {
        return Error("malformed section header " + Quote(content) + ", expected [Name]");
      }
      MOCAP_RETURN_IF_ERROR(EnterSection(content.substr(1, content.size() - 2)));
      continue;
    }
    const auto fields = SplitFields(content);
    switch (section_) {
      case Section::kNone:
        return Error("expected [Header], got " + Quote(content));
      case Section::kHeader:
        MOCAP_RETURN_IF_ERROR(HeaderLine(fields));
        break;
      case Section::kHierarchy:
        MOCAP_RETURN_IF_ERROR(HierarchyLine(fields));
        break;
      case Section::kBase:
        MOCAP_RETURN_IF_ERROR(BaseLine(fields));
        break;
      case Section::kSegment: {
        HtrRow row;
        MOCAP_RETURN_IF_ERROR(RowLine(fields, /*base=*/false, &row));
        frames_[current_segment_].push_back(row);
        break;
      }
      case Section::kEnd:
        break;
    }
  }
  return Status::Ok();
}

// After the last line: the sections and header entries a file needs, and
// warnings for the defaults assumed.
Status HtrParser::CheckSectionsAndWarn() {
  if (!header_.frame_rate_hz) {
    return ParseError(reader_.file_name(), 0, "header has no DataFrameRate");
  }
  if (!base_seen_) return ParseError(reader_.file_name(), 0, "no [BasePosition] section");
  if (!header_.euler_order_seen) {
    warnings_.push_back("no EulerRotationOrder in header; assumed ZYX");
  }
  if (!header_.units_seen) warnings_.push_back("no CalibrationUnits in header; assumed mm");
  if (!end_seen_) {
    warnings_.push_back("no [EndOfFile]: the file may be truncated");
  }
  return Status::Ok();
}

// Every segment needs a complete block; row counts must agree.
Result<int> HtrParser::CountFrameRows(const Skeleton& skeleton) {
  std::optional<std::size_t> rows;
  if (header_.num_frames) rows = static_cast<std::size_t>(*header_.num_frames);
  for (const Segment& s : skeleton.segments()) {
    auto it = frames_.find(s.name);
    if (it == frames_.end()) {
      return ParseError(reader_.file_name(), reader_.line_number(),
                        "unexpected end of file: no frame block [" + s.name + "]");
    }
    if (!rows) rows = it->second.size();
    if (it->second.size() != *rows) {
      return ParseError(reader_.file_name(), block_line_[s.name],
                        "segment [" + s.name + "] has " + std::to_string(it->second.size()) +
                            " frame rows, expected " + std::to_string(*rows) +
                            (header_.num_frames ? " (NumFrames)" : ""));
    }
  }
  return static_cast<int>(rows.value_or(0));
}

Motion HtrParser::BuildMotion(const Skeleton& skeleton, int num_frames) {
  const double m_per_unit = MetresPerUnit(header_.length_unit);
  const double rad_per_unit = header_.degrees ? kPi / 180.0 : 1.0;
  const auto axes = EulerAxes(header_.euler_order);
  bool scaled_bones = false;
  Motion motion(skeleton, num_frames, *header_.frame_rate_hz);
  motion.set_up_axis(header_.up_axis);
  for (int s = 0; s < skeleton.size(); ++s) {
    const Segment& seg = skeleton.segments()[s];
    const HtrRow& base = base_[seg.name];
    const std::vector<HtrRow>& block = frames_[seg.name];
    const Eigen::Vector3d base_t(base.values[0], base.values[1], base.values[2]);
    for (int f = 0; f < num_frames; ++f) {
      const HtrRow& r = block[f];
      if (r.missing) {
        motion.set_present(FrameIndex(f), SegmentIndex(s), false);
        continue;
      }
      // 1.000001 occurs as rounding noise in real files.
      if (std::abs(r.values[6] - 1.0) > 1e-4) scaled_bones = true;
      Eigen::Vector3d angles;
      for (int k = 0; k < 3; ++k) angles[k] = r.values[3 + axes[k]] * rad_per_unit;
      const Eigen::Quaterniond& base_r = seg.parent_from_segment_base.rotation();
      Eigen::Vector3d frame_t(r.values[0], r.values[1], r.values[2]);
      if (options_.reading == HtrReading::kFrameTranslationAfterBaseRotation) {
        frame_t = base_r * frame_t;
      }
      motion.set_parent_from_segment(
          FrameIndex(f), SegmentIndex(s),
          RigidTransform(base_r * RotationFromEuler(header_.euler_order, angles),
                         (base_t + frame_t) * m_per_unit));
    }
  }
  if (scaled_bones) {
    warnings_.push_back(
        "bone scale factors other than 1 are recorded in the file "
        "but not applied");
  }
  return motion;
}

Result<LoadedMotion> HtrParser::Parse() {
  MOCAP_RETURN_IF_ERROR(ReadLines());
  MOCAP_RETURN_IF_ERROR(CheckSectionsAndWarn());
  MOCAP_ASSIGN_OR_RETURN(Skeleton skeleton, BuildSkeleton());
  MOCAP_ASSIGN_OR_RETURN(const int num_frames, CountFrameRows(skeleton));
  LoadedMotion loaded;
  loaded.format = MotionFormat::kHtr;
  loaded.length_unit = std::string(LengthUnitName(header_.length_unit));
  loaded.angle_unit = header_.degrees ? "degrees" : "radians";
  loaded.motion = BuildMotion(skeleton, num_frames);
  loaded.warnings = std::move(warnings_);
  return loaded;
}

bool WritableName(const std::string& name) {
  if (name.empty() || EqualsIgnoreCase(name, "GLOBAL")) return false;
  for (char c : name) {
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '#' || c == '[' || c == ']') {
      return false;
    }
  }
  return true;
}

void AppendNumber(std::string* out, double value, int decimals) {
  char buffer[64];
  // Avoid "-0.00000000" noise, which reads fine but diffs badly.
  if (std::abs(value) < 0.5 * std::pow(10.0, -decimals)) value = 0.0;
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  *out += buffer;
}

}  // namespace

Result<LoadedMotion> ParseHtr(std::string_view text, std::string_view file_name,
                              const HtrReadOptions& options) {
  return HtrParser(text, file_name, options).Parse();
}

Result<LoadedMotion> ReadHtr(const std::filesystem::path& path, const HtrReadOptions& options) {
  MOCAP_ASSIGN_OR_RETURN(std::string text, text::ReadFileBytes(path));
  return ParseHtr(text, path.string(), options);
}

namespace {

Status CheckHtrWritable(const Motion& motion, const HtrWriteOptions& options) {
  if (!(motion.frame_rate_hz() > 0.0) || !std::isfinite(motion.frame_rate_hz())) {
    return InvalidArgumentError("cannot write HTR: frame rate must be positive");
  }
  if (options.decimals < 0 || options.decimals > 15) {
    return InvalidArgumentError("HTR decimals must be in 0..15");
  }
  for (const Segment& s : motion.skeleton().segments()) {
    if (!WritableName(s.name)) {
      return InvalidArgumentError("cannot write HTR: segment name " + Quote(s.name) +
                                  " is empty, reserved or contains whitespace, '#', '[' or ']'");
    }
  }
  return Status::Ok();
}

// Per segment: does its translation ever leave the base translation? Such
// segments get an identity base rotation so that both HTR readings agree.
std::vector<bool> TranslatingSegments(const Motion& motion) {
  const Skeleton& skeleton = motion.skeleton();
  std::vector<bool> translating(skeleton.size(), false);
  for (int s = 0; s < skeleton.size(); ++s) {
    const Eigen::Vector3d& base_t = skeleton.segments()[s].parent_from_segment_base.translation_m();
    for (int f = 0; f < motion.num_frames() && !translating[s]; ++f) {
      if (!motion.present(FrameIndex(f), SegmentIndex(s))) continue;
      const Eigen::Vector3d& t =
          motion.parent_from_segment(FrameIndex(f), SegmentIndex(s)).translation_m();
      translating[s] = (t - base_t).norm() > 1e-12;
    }
  }
  return translating;
}

// Writes the six pose columns (Tx Ty Tz Rx Ry Rz) of a row in the file's units.
class HtrPoseWriter {
 public:
  explicit HtrPoseWriter(const HtrWriteOptions& options)
      : options_(options),
        units_per_m_(1.0 / MetresPerUnit(options.length_unit)),
        units_per_rad_(options.degrees ? 180.0 / kPi : 1.0),
        axes_(EulerAxes(options.euler_order)) {}

  void AppendPose(std::string* out, const Eigen::Vector3d& t_m, const Eigen::Quaterniond& q) const {
    const Eigen::Vector3d angles = EulerFromRotation(options_.euler_order, q);
    double by_axis[3];
    for (int k = 0; k < 3; ++k) by_axis[axes_[k]] = angles[k];
    for (int k = 0; k < 3; ++k) {
      *out += '\t';
      AppendNumber(out, t_m[k] * units_per_m_, options_.decimals);
    }
    for (double a : by_axis) {
      *out += '\t';
      AppendNumber(out, a * units_per_rad_, options_.decimals);
    }
  }

  void AppendLength(std::string* out, double length_m) const {
    AppendNumber(out, length_m * units_per_m_, options_.decimals);
  }

 private:
  const HtrWriteOptions& options_;
  double units_per_m_;
  double units_per_rad_;
  std::array<int, 3> axes_;
};

Eigen::Quaterniond HtrBaseRotation(const Skeleton& skeleton, const std::vector<bool>& translating,
                                   int s) {
  return translating[s] ? Eigen::Quaterniond::Identity()
                        : skeleton.segments()[s].parent_from_segment_base.rotation();
}

void AppendHtrHeader(std::string* out, const Motion& motion, const HtrWriteOptions& options) {
  const Skeleton& skeleton = motion.skeleton();
  *out += "# Written by mocap (motion-capture station)\n";
  *out += "# Reading: parent_from_segment = T(base_t + frame_t) * R(base) * R(frame)\n";
  *out += "[Header]\n";
  *out += "FileType htr\nDataType HTRS\nFileVersion 1\n";
  *out += "NumSegments " + std::to_string(skeleton.size()) + "\n";
  *out += "NumFrames " + std::to_string(motion.num_frames()) + "\n";
  char rate[64];
  std::snprintf(rate, sizeof(rate), "%.10g", motion.frame_rate_hz());
  *out += std::string("DataFrameRate ") + rate + "\n";
  *out += "EulerRotationOrder " + std::string(EulerOrderName(options.euler_order)) + "\n";
  *out += "CalibrationUnits " + std::string(LengthUnitName(options.length_unit)) + "\n";
  *out += std::string("RotationUnits ") + (options.degrees ? "Degrees" : "Radians") + "\n";
  *out += "GlobalAxisofGravity " + std::string(AxisName(motion.up_axis())) + "\n";
  *out += "BoneLengthAxis " + std::string(AxisName(skeleton.bone_axis())) + "\n";
  *out += "ScaleFactor 1.0\n";
}

// [SegmentNames&Hierarchy] and [BasePosition].
void AppendHtrSkeleton(std::string* out, const Skeleton& skeleton,
                       const std::vector<bool>& translating, const HtrPoseWriter& writer) {
  *out += "[SegmentNames&Hierarchy]\n";
  for (const Segment& s : skeleton.segments()) {
    *out += s.name + "\t" +
            (s.parent.valid() ? skeleton.segment(s.parent).name : std::string("GLOBAL")) + "\n";
  }
  *out += "[BasePosition]\n";
  for (int s = 0; s < skeleton.size(); ++s) {
    const Segment& seg = skeleton.segments()[s];
    *out += seg.name;
    writer.AppendPose(out, seg.parent_from_segment_base.translation_m(),
                      HtrBaseRotation(skeleton, translating, s));
    *out += '\t';
    writer.AppendLength(out, seg.bone_length_m);
    *out += '\n';
  }
}

// One frame block per segment, relative to its base pose.
void AppendHtrFrameBlocks(std::string* out, const Motion& motion,
                          const std::vector<bool>& translating, const HtrPoseWriter& writer) {
  const Skeleton& skeleton = motion.skeleton();
  for (int s = 0; s < skeleton.size(); ++s) {
    const Segment& seg = skeleton.segments()[s];
    const Eigen::Quaterniond base_inverse = HtrBaseRotation(skeleton, translating, s).conjugate();
    const Eigen::Vector3d& base_t = seg.parent_from_segment_base.translation_m();
    *out += "[" + seg.name + "]\n";
    for (int f = 0; f < motion.num_frames(); ++f) {
      *out += std::to_string(f + 1);
      if (!motion.present(FrameIndex(f), SegmentIndex(s))) {
        for (int k = 0; k < 6; ++k) {
          *out += '\t';
          AppendNumber(out, kMissingValue, 0);
        }
        *out += "\t1\n";
        continue;
      }
      const RigidTransform& local = motion.parent_from_segment(FrameIndex(f), SegmentIndex(s));
      const Eigen::Vector3d frame_t = translating[s]
                                          ? Eigen::Vector3d(local.translation_m() - base_t)
                                          : Eigen::Vector3d::Zero();
      writer.AppendPose(out, frame_t, base_inverse * local.rotation());
      *out += "\t1\n";
    }
  }
}

}  // namespace

Result<std::string> FormatHtr(const Motion& motion, const HtrWriteOptions& options) {
  MOCAP_RETURN_IF_ERROR(CheckHtrWritable(motion, options));
  const std::vector<bool> translating = TranslatingSegments(motion);
  const HtrPoseWriter writer(options);
  std::string out;
  AppendHtrHeader(&out, motion, options);
  AppendHtrSkeleton(&out, motion.skeleton(), translating, writer);
  AppendHtrFrameBlocks(&out, motion, translating, writer);
  out += "[EndOfFile]\n";
  return out;
}

Status WriteHtr(const Motion& motion, const std::filesystem::path& path,
                const HtrWriteOptions& options) {
  MOCAP_ASSIGN_OR_RETURN(std::string text, FormatHtr(motion, options));
  return WriteFileAtomically(path, text);
}

}  // namespace mocap
