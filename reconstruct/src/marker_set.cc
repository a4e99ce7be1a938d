#include "mocap/reconstruct/marker_set.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <unordered_map>
#include <utility>

#include "mocap/core/file_io.h"

namespace mocap::reconstruct {
namespace {

// The file stores millimetres; memory holds metres.
constexpr double kMmPerM = 1000.0;
// Anything further than this from its segment's origin is a typo, not a
// body (and would overflow the labeller's distance arithmetic long before).
constexpr double kMaxCoordinateMm = 1e7;
constexpr char kGlobalParent[] = "GLOBAL";

// yaml-cpp reports marks 0-based.
Status YamlError(std::string_view file, const YAML::Mark& mark, const std::string& what) {
  return ParseError(file, mark.line >= 0 ? mark.line + 1 : 0, what);
}

// Names go back out through the YAML emitter and into TRC/C3D headers:
// printable UTF-8 only, no leading or trailing blanks.
bool IsValidUtf8WithoutControls(std::string_view s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      if (c < 0x20 || c == 0x7f) return false;
      ++i;
      continue;
    }
    int extra = 0;
    std::uint32_t code = 0;
    if ((c & 0xe0) == 0xc0) {
      extra = 1;
      code = c & 0x1f;
    } else if ((c & 0xf0) == 0xe0) {
      extra = 2;
      code = c & 0x0f;
    } else if ((c & 0xf8) == 0xf0) {
      extra = 3;
      code = c & 0x07;
    } else {
      return false;
    }
    if (i + static_cast<std::size_t>(extra) >= s.size()) return false;  // truncated
    for (int k = 1; k <= extra; ++k) {
      const auto d = static_cast<unsigned char>(s[i + static_cast<std::size_t>(k)]);
      if ((d & 0xc0) != 0x80) return false;
      code = (code << 6) | (d & 0x3f);
    }
    // Overlong forms, surrogates and values past U+10FFFF are not UTF-8;
    // C1 controls and the BOM are not printable names.
    static constexpr std::uint32_t kMinCode[] = {0, 0x80, 0x800, 0x10000};
    if (code < kMinCode[extra] || code > 0x10ffff || (code >= 0xd800 && code <= 0xdfff) ||
        (code >= 0x80 && code <= 0x9f) || code == 0xfeff) {
      return false;
    }
    i += static_cast<std::size_t>(extra) + 1;
  }
  return true;
}

Status ValidateName(std::string_view name, const std::string& what) {
  if (name.empty()) return InvalidArgumentError(what + " has an empty name");
  if (!IsValidUtf8WithoutControls(name)) {
    return InvalidArgumentError(what + " name is not printable UTF-8");
  }
  if (name.front() == ' ' || name.back() == ' ') {
    return InvalidArgumentError(what + " name '" + std::string(name) +
                                "' starts or ends with a space");
  }
  return Status::Ok();
}

std::optional<Axis> ParseAxis(const std::string& text) {
  if (text == "X") return Axis::kX;
  if (text == "Y") return Axis::kY;
  if (text == "Z") return Axis::kZ;
  return std::nullopt;
}

class MarkerSetReader {
 public:
  explicit MarkerSetReader(std::string_view file) : file_(file) {}

  Result<MarkerSet> Parse(std::string_view text) {
    YAML::Node root;
    try {
      root = YAML::Load(std::string(text));
    } catch (const YAML::ParserException& e) {
      return YamlError(file_, e.mark, "invalid YAML: " + e.msg);
    } catch (const YAML::Exception& e) {
      return YamlError(file_, e.mark, "invalid YAML: " + e.msg);
    }
    if (!root.IsMap()) {
      return ParseError(file_, 0, "expected a YAML mapping (a mocap marker-set file)");
    }
    try {
      return ParseRoot(root);
    } catch (const YAML::Exception& e) {
      // Conversions are checked before use; this is the last line of defence.
      return YamlError(file_, e.mark, e.msg);
    }
  }

 private:
  Result<std::string> String(const YAML::Node& parent, const char* key, const std::string& where) {
    const YAML::Node node = parent[key];
    if (!node) return YamlError(file_, parent.Mark(), where + ": missing '" + key + "'");
    if (!node.IsScalar()) {
      return YamlError(file_, node.Mark(), where + ": '" + key + "' must be a text value");
    }
    return node.Scalar();
  }

  Result<double> Number(const YAML::Node& parent, const char* key, const std::string& where) {
    const YAML::Node node = parent[key];
    if (!node) return YamlError(file_, parent.Mark(), where + ": missing '" + key + "'");
    double v = 0.0;
    if (!node.IsScalar() || !YAML::convert<double>::decode(node, v)) {
      return YamlError(file_, node.Mark(), where + ": '" + key + "' must be a number");
    }
    if (!std::isfinite(v) || std::abs(v) > kMaxCoordinateMm) {
      return YamlError(file_, node.Mark(), where + ": '" + key + "' is out of range");
    }
    return v;
  }

  Result<bool> Bool(const YAML::Node& parent, const char* key, const std::string& where) {
    const YAML::Node node = parent[key];
    if (!node) return YamlError(file_, parent.Mark(), where + ": missing '" + key + "'");
    bool v = false;
    if (!node.IsScalar() || !YAML::convert<bool>::decode(node, v)) {
      return YamlError(file_, node.Mark(), where + ": '" + key + "' must be true or false");
    }
    return v;
  }

  template <int N>
  Result<Eigen::Matrix<double, N, 1>> Vector(const YAML::Node& parent, const char* key,
                                             const std::string& where) {
    const YAML::Node node = parent[key];
    if (!node) return YamlError(file_, parent.Mark(), where + ": missing '" + key + "'");
    if (!node.IsSequence() || node.size() != static_cast<std::size_t>(N)) {
      return YamlError(file_, node.Mark(),
                       where + ": '" + key + "' must be a list of " + std::to_string(N) +
                           " numbers");
    }
    Eigen::Matrix<double, N, 1> out;
    for (int i = 0; i < N; ++i) {
      const YAML::Node item = node[static_cast<std::size_t>(i)];
      double v = 0.0;
      if (!item.IsScalar() || !YAML::convert<double>::decode(item, v)) {
        return YamlError(file_, item.Mark(), where + ": '" + key + "' must hold numbers");
      }
      if (!std::isfinite(v) || std::abs(v) > kMaxCoordinateMm) {
        return YamlError(file_, item.Mark(), where + ": '" + key + "' holds a value out of range");
      }
      out(i) = v;
    }
    return out;
  }

  Result<Axis> AxisField(const YAML::Node& parent, const char* key, const std::string& where) {
    MOCAP_ASSIGN_OR_RETURN(const std::string text, String(parent, key, where));
    const std::optional<Axis> axis = ParseAxis(text);
    if (!axis) {
      return YamlError(file_, parent[key].Mark(),
                       where + ": '" + key + "' must be X, Y or Z, got '" + text + "'");
    }
    return *axis;
  }

  Status ParseSegment(const YAML::Node& node, int index, Skeleton& skeleton) {
    std::string where = "segment " + std::to_string(index + 1);
    if (!node.IsMap()) return YamlError(file_, node.Mark(), where + ": expected a mapping");
    Segment segment;
    MOCAP_ASSIGN_OR_RETURN(segment.name, String(node, "name", where));
    const Status name_ok = ValidateName(segment.name, where);
    if (!name_ok.ok()) return YamlError(file_, node["name"].Mark(), name_ok.message());
    where = "segment '" + segment.name + "'";
    if (skeleton.Find(segment.name)) {
      return YamlError(file_, node["name"].Mark(), where + " appears twice");
    }
    MOCAP_ASSIGN_OR_RETURN(const std::string parent, String(node, "parent", where));
    if (parent != kGlobalParent) {
      const std::optional<SegmentIndex> p = skeleton.Find(parent);
      if (!p) {
        return YamlError(file_, node["parent"].Mark(),
                         where + ": unknown parent segment '" + parent +
                             "' (parents come before their children; roots have parent GLOBAL)");
      }
      segment.parent = *p;
    }
    MOCAP_ASSIGN_OR_RETURN(const Eigen::Vector3d t_mm, Vector<3>(node, "translation_mm", where));
    MOCAP_ASSIGN_OR_RETURN(const Eigen::Vector4d q, Vector<4>(node, "rotation_wxyz", where));
    const Eigen::Quaterniond rotation(q(0), q(1), q(2), q(3));
    if (std::abs(rotation.norm() - 1.0) > 1e-6) {
      return YamlError(file_, node["rotation_wxyz"].Mark(),
                       where + ": 'rotation_wxyz' is not a unit quaternion");
    }
    segment.parent_from_segment_base = RigidTransform(rotation, t_mm / kMmPerM);
    MOCAP_ASSIGN_OR_RETURN(const double bone_mm, Number(node, "bone_length_mm", where));
    segment.bone_length_m = bone_mm / kMmPerM;
    if (node["end_site"]) {
      MOCAP_ASSIGN_OR_RETURN(segment.end_site, Bool(node, "end_site", where));
    }
    const YAML::Mark mark = node.Mark();
    const Result<SegmentIndex> added = skeleton.AddSegment(std::move(segment));
    if (!added.ok()) return YamlError(file_, mark, where + ": " + added.status().message());
    return Status::Ok();
  }

  Result<MarkerModel> ParseMarker(const YAML::Node& node, int index, const Skeleton& skeleton,
                                  std::set<std::string>& names) {
    std::string where = "marker " + std::to_string(index + 1);
    if (!node.IsMap()) return YamlError(file_, node.Mark(), where + ": expected a mapping");
    MarkerModel marker;
    MOCAP_ASSIGN_OR_RETURN(marker.name, String(node, "name", where));
    const Status name_ok = ValidateName(marker.name, where);
    if (!name_ok.ok()) return YamlError(file_, node["name"].Mark(), name_ok.message());
    where = "marker '" + marker.name + "'";
    if (!names.insert(marker.name).second) {
      return YamlError(file_, node["name"].Mark(), where + " appears twice");
    }
    MOCAP_ASSIGN_OR_RETURN(const std::string segment, String(node, "segment", where));
    const std::optional<SegmentIndex> s = skeleton.Find(segment);
    if (!s) {
      return YamlError(file_, node["segment"].Mark(),
                       where + ": unknown segment '" + segment + "'");
    }
    marker.segment = *s;
    MOCAP_ASSIGN_OR_RETURN(const Eigen::Vector3d offset_mm,
                           Vector<3>(node, "offset_in_segment_mm", where));
    marker.offset_in_segment_m = offset_mm / kMmPerM;
    MOCAP_ASSIGN_OR_RETURN(const double diameter_mm, Number(node, "diameter_mm", where));
    if (!(diameter_mm > 0.0)) {
      return YamlError(file_, node["diameter_mm"].Mark(), where + ": 'diameter_mm' must be positive");
    }
    marker.diameter_m = diameter_mm / kMmPerM;
    return marker;
  }

  Result<MarkerSet> ParseRoot(const YAML::Node& root) {
    const YAML::Node format = root["format"];
    if (!format || !format.IsScalar() || format.Scalar() != "mocap-markerset") {
      return YamlError(file_, format ? format.Mark() : root.Mark(),
                       "not a mocap marker-set file (expected 'format: mocap-markerset')");
    }
    const YAML::Node version_node = root["version"];
    int version = -1;
    if (!version_node || !version_node.IsScalar() ||
        !YAML::convert<int>::decode(version_node, version) || version != kMarkerSetFileVersion) {
      const std::string got = version_node && version_node.IsScalar() ? version_node.Scalar()
                                                                        : std::string("none");
      return YamlError(file_, version_node ? version_node.Mark() : root.Mark(),
                       "marker-set file version " + got + ", this build reads " +
                           std::to_string(kMarkerSetFileVersion));
    }
    MOCAP_ASSIGN_OR_RETURN(const std::string units, String(root, "units", "marker set"));
    if (units != "mm") {
      return YamlError(file_, root["units"].Mark(),
                       "marker set: 'units' must be 'mm', got '" + units + "'");
    }
    MarkerSet set;
    if (root["name"]) {
      MOCAP_ASSIGN_OR_RETURN(set.name, String(root, "name", "marker set"));
      if (!IsValidUtf8WithoutControls(set.name)) {
        return YamlError(file_, root["name"].Mark(), "marker set: 'name' is not printable UTF-8");
      }
    }
    MOCAP_ASSIGN_OR_RETURN(set.up_axis, AxisField(root, "up_axis", "marker set"));

    const YAML::Node skeleton = root["skeleton"];
    if (!skeleton || !skeleton.IsMap()) {
      return YamlError(file_, skeleton ? skeleton.Mark() : root.Mark(),
                       "marker set: 'skeleton' must be a mapping with 'bone_axis' and 'segments'");
    }
    MOCAP_ASSIGN_OR_RETURN(const Axis bone_axis, AxisField(skeleton, "bone_axis", "skeleton"));
    set.skeleton.set_bone_axis(bone_axis);
    const YAML::Node segments = skeleton["segments"];
    if (!segments || !segments.IsSequence() || segments.size() == 0) {
      return YamlError(file_, segments ? segments.Mark() : skeleton.Mark(),
                       "skeleton: 'segments' must be a non-empty list");
    }
    int index = 0;
    for (const YAML::Node& s : segments) {
      MOCAP_RETURN_IF_ERROR(ParseSegment(s, index++, set.skeleton));
    }

    const YAML::Node markers = root["markers"];
    if (!markers || !markers.IsSequence() || markers.size() == 0) {
      return YamlError(file_, markers ? markers.Mark() : root.Mark(),
                       "marker set: 'markers' must be a non-empty list");
    }
    std::set<std::string> names;
    index = 0;
    for (const YAML::Node& m : markers) {
      MOCAP_ASSIGN_OR_RETURN(MarkerModel marker, ParseMarker(m, index++, set.skeleton, names));
      set.markers.push_back(std::move(marker));
    }
    const Status valid = ValidateMarkerSet(set);
    if (!valid.ok()) return ParseError(file_, 0, valid.message());
    return set;
  }

  std::string file_;
};

void EmitVector(YAML::Emitter& out, const char* key, std::initializer_list<double> values) {
  out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const double v : values) out << v;
  out << YAML::EndSeq;
}

}  // namespace

int MarkerSet::FindMarker(std::string_view marker_name) const {
  for (int m = 0; m < num_markers(); ++m) {
    if (markers[static_cast<std::size_t>(m)].name == marker_name) return m;
  }
  return -1;
}

std::vector<Eigen::Vector3d> MarkerSet::BasePositionsM() const {
  // Segments are stored parents first: one forward pass.
  std::vector<RigidTransform> world_from_segment(static_cast<std::size_t>(skeleton.size()));
  for (int s = 0; s < skeleton.size(); ++s) {
    const Segment& segment = skeleton.segment(SegmentIndex(s));
    world_from_segment[static_cast<std::size_t>(s)] =
        segment.parent.valid()
            ? world_from_segment[static_cast<std::size_t>(segment.parent.value())] *
                  segment.parent_from_segment_base
            : segment.parent_from_segment_base;
  }
  std::vector<Eigen::Vector3d> out;
  out.reserve(markers.size());
  for (const MarkerModel& m : markers) {
    out.push_back(world_from_segment[static_cast<std::size_t>(m.segment.value())] *
                  m.offset_in_segment_m);
  }
  return out;
}

std::vector<std::vector<int>> MarkerSet::MarkersBySegment() const {
  std::vector<std::vector<int>> out(static_cast<std::size_t>(skeleton.size()));
  for (int m = 0; m < num_markers(); ++m) {
    const int s = markers[static_cast<std::size_t>(m)].segment.value();
    if (s >= 0 && s < skeleton.size()) out[static_cast<std::size_t>(s)].push_back(m);
  }
  return out;
}

double MarkerSet::SmallestSpacingM() const {
  const std::vector<Eigen::Vector3d> base = BasePositionsM();
  double smallest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < base.size(); ++i) {
    for (std::size_t j = i + 1; j < base.size(); ++j) {
      smallest = std::min(smallest, (base[i] - base[j]).norm());
    }
  }
  return smallest;
}

Status ValidateMarkerSet(const MarkerSet& set) {
  if (set.skeleton.size() == 0) return InvalidArgumentError("marker set: the skeleton is empty");
  if (set.markers.empty()) return InvalidArgumentError("marker set: no markers");
  if (!IsValidUtf8WithoutControls(set.name)) {
    return InvalidArgumentError("marker set: the name is not printable UTF-8");
  }
  for (const Segment& s : set.skeleton.segments()) {
    MOCAP_RETURN_IF_ERROR(ValidateName(s.name, "a segment"));
    const RigidTransform& t = s.parent_from_segment_base;
    if (!t.translation_m().allFinite() || !t.rotation().coeffs().allFinite() ||
        !std::isfinite(s.bone_length_m)) {
      return InvalidArgumentError("marker set: segment '" + s.name + "' has a non-finite base pose");
    }
  }
  std::set<std::string> names;
  for (const MarkerModel& m : set.markers) {
    MOCAP_RETURN_IF_ERROR(ValidateName(m.name, "a marker"));
    if (!names.insert(m.name).second) {
      return InvalidArgumentError("marker set: marker '" + m.name + "' appears twice");
    }
    if (!m.segment.valid() || m.segment.value() >= set.skeleton.size()) {
      return InvalidArgumentError("marker set: marker '" + m.name + "' is on segment " +
                                  std::to_string(m.segment.value()) + ", the skeleton has " +
                                  std::to_string(set.skeleton.size()));
    }
    if (!m.offset_in_segment_m.allFinite()) {
      return InvalidArgumentError("marker set: marker '" + m.name + "' has a non-finite offset");
    }
    if (!(m.diameter_m > 0.0) || !std::isfinite(m.diameter_m)) {
      return InvalidArgumentError("marker set: marker '" + m.name +
                                  "' needs a positive diameter");
    }
  }
  return Status::Ok();
}

Result<MarkerSet> ParseMarkerSet(std::string_view text, std::string_view file_name) {
  return MarkerSetReader(file_name).Parse(text);
}

Result<MarkerSet> ReadMarkerSet(const std::filesystem::path& path) {
  MOCAP_ASSIGN_OR_RETURN(const std::string text, ReadInputFile(path, "marker-set file"));
  return ParseMarkerSet(text, path.string());
}

Result<std::string> FormatMarkerSet(const MarkerSet& set) {
  MOCAP_RETURN_IF_ERROR(ValidateMarkerSet(set));
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::Comment(
      "mocap marker set. Units: millimetres. Each segment's base pose is given relative to its\n"
      "parent (roots: to the world) as parent_from_segment: x_in_parent = R(rotation_wxyz) *\n"
      "x_in_segment + translation_mm. Markers sit at offset_in_segment_mm in their segment's\n"
      "frame. Segments are listed parents first.");
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "mocap-markerset";
  out << YAML::Key << "version" << YAML::Value << kMarkerSetFileVersion;
  out << YAML::Key << "name" << YAML::Value << set.name;
  out << YAML::Key << "units" << YAML::Value << "mm";
  out << YAML::Key << "up_axis" << YAML::Value << std::string(AxisName(set.up_axis));
  out << YAML::Key << "skeleton" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "bone_axis" << YAML::Value << std::string(AxisName(set.skeleton.bone_axis()));
  out << YAML::Key << "segments" << YAML::Value << YAML::BeginSeq;
  for (const Segment& s : set.skeleton.segments()) {
    const Eigen::Quaterniond& q = s.parent_from_segment_base.rotation();
    const Eigen::Vector3d t_mm = s.parent_from_segment_base.translation_m() * kMmPerM;
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << s.name;
    out << YAML::Key << "parent" << YAML::Value
        << (s.parent.valid() ? set.skeleton.segment(s.parent).name : std::string(kGlobalParent));
    EmitVector(out, "translation_mm", {t_mm.x(), t_mm.y(), t_mm.z()});
    EmitVector(out, "rotation_wxyz", {q.w(), q.x(), q.y(), q.z()});
    out << YAML::Key << "bone_length_mm" << YAML::Value << s.bone_length_m * kMmPerM;
    out << YAML::Key << "end_site" << YAML::Value << s.end_site;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::Key << "markers" << YAML::Value << YAML::BeginSeq;
  for (const MarkerModel& m : set.markers) {
    const Eigen::Vector3d offset_mm = m.offset_in_segment_m * kMmPerM;
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << m.name;
    out << YAML::Key << "segment" << YAML::Value << set.skeleton.segment(m.segment).name;
    EmitVector(out, "offset_in_segment_mm", {offset_mm.x(), offset_mm.y(), offset_mm.z()});
    out << YAML::Key << "diameter_mm" << YAML::Value << m.diameter_m * kMmPerM;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  if (!out.good()) return InternalError("marker-set YAML emitter: " + out.GetLastError());
  return std::string(out.c_str()) + "\n";
}

Status WriteMarkerSet(const MarkerSet& set, const std::filesystem::path& path) {
  MOCAP_ASSIGN_OR_RETURN(std::string text, FormatMarkerSet(set));
  return WriteFileAtomically(path, text);
}

}  // namespace mocap::reconstruct
