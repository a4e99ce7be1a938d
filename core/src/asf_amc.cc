// Acclaim ASF/AMC reader (CMU and HDM05 databases).
//
// Conventions (the model this reader implements; see also asf_amc.h):
//
// Units
// - ASF `:units length L`: file lengths are inches / L, so
//   metres = value * 0.0254 / L (CMU: L = 0.45, 0.056444 m per unit, as
//   MetresPerUnit(LengthUnit::kCmuAsf)). Without a length entry L = 1
//   (plain inches). `mass` is ignored.
// - ASF `angle deg|rad` is the unit of the ASF angles (`axis`,
//   `orientation`) and the default for AMC values; an AMC `:DEGREES` or
//   `:RADIANS` keyword overrides it for the AMC values. Acclaim's default is
//   degrees.
// - LoadedMotion.length_unit reads "in/0.45 (ASF :units length 0.45)";
//   angle_unit is the unit of the AMC values (of the ASF without an AMC).
//   World up axis is Y (CMU, HDM05).
//
// Rotation orders
// - An order string such as "XYZ" is an *application* order: X acts first,
//   then Y, then Z, i.e. R = Rz * Ry * Rx. This is what the Acclaim
//   reference players do (glRotate z, then y, then x). In mocap's EulerOrder
//   naming (product order) application order "XYZ" is EulerOrder::kZYX with
//   angles (z, y, x).
// - A bone's "axis ax ay az ORDER" gives C_b, the world orientation of the
//   bone's axis frame in the base pose, built in ORDER. Per-frame motion M_b
//   rotates by the bone's rx/ry/rz values in the same ORDER (missing dofs are
//   0). AMC values come in the bone's `dof` order, which only says where each
//   value sits on the line.
// - Root: `order` (e.g. TX TY TZ RX RY RZ) is the value order of the AMC root
//   line and, through the order of its R* tokens, the application order of
//   M_root; `axis` is the application order of `orientation` (C_root).
//
// Segments (one per ASF bone, breadth-first from root, then end sites)
// - Segment frame of bone b = its axis frame C_b moved by M_b, with origin at
//   the proximal joint (the distal end of its parent; children of root start
//   at the root origin). dir_b is the unit `direction` in world base-pose
//   coordinates, len_b its `length`.
// - Root: world_from_root = T(t) * C_root * M_root, where t is the AMC TX TY
//   TZ values (absolute positions, CMU convention) and, for any translation
//   channel the root does not have, the ASF `position`. Base pose (and a frame
//   that omits the root line): T(position) * C_root.
// - Bone b with parent p:
//     parent_from_b = T(C_p^-1 * dir_p * len_p + C_p^-1 * C_b * t_b)
//                     * C_p^-1 * C_b * M_b
//   with len_root = 0. t_b is the bone's tx/ty/tz dof values (usually
//   absent), taken in the bone's axis frame C_b, so a translation dof slides
//   the joint along the bone's own base-pose axes. Base pose: M_b = I,
//   t_b = 0. Segment.bone_length_m = len_b in metres.
// - Leaf bones get an end-site segment "<bone>_end" (end_site = true) with
//   parent_from_end = T(C_b^-1 * dir_b * len_b), so head top, finger and toe
//   tips are in the model.
// - A bone that no AMC frame lists is at its base pose (zero dof values; for
//   the root, the ASF position). `l` (length) dofs are read and ignored, with
//   a warning. `limits` are read and ignored.
//
// Frames
// - AMC files carry no frame rate; 120 Hz (CMU's rate) is assumed, with a
//   warning. Frames are taken in row order; frame numbers must increase
//   (a gap is warned about, a repeat or step back is an error).
// - Every frame of a CMU or HDM05 AMC lists every bone that has dofs. A frame
//   that lacks a bone other frames list (a file cut mid-frame, an edited or
//   damaged file) is reported, never silently filled: one warning names the
//   first such frame, its line and missing bones, and counts the others; a
//   cut last frame gets a warning of its own. The missing bone holds its
//   value from the frame before (before its first listing: its first listed
//   value), as players and DCC tools hold the nearest key; the base pose would
//   make the body jump to a T-pose for one frame, and marking the sample
//   absent would drop the bone's whole subtree from the frame. A last frame
//   with no bone lines at all (the file ends after its frame number) is left
//   out with a warning; an AMC whose frames have no bone lines at all is an
//   error, as nothing in it is motion.
// - A last bone line that runs to the end of the file without a newline may
//   have lost digits ("-16.7771" cut to "-16.77" still parses): a warning.
//
// Input is bytes, not UTF-8 (HDM05 comments are Latin-1); LineReader accepts
// CRLF. Nothing is sized from counts in the file: storage grows with the
// data actually read, and the motion (frames x segments) is capped in
// proportion to the size of the two files (kMinBytesPerSample).

#include "mocap/core/asf_amc.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "mocap/core/euler.h"
#include "mocap/core/text.h"

namespace mocap {
namespace {

using text::EqualsIgnoreCase;
using text::LineReader;
using text::ParseDouble;
using text::ParseInt;
using text::Quote;
using text::SplitFields;
using text::StripComment;
using text::ToLower;
using text::Trim;

using Fields = std::vector<std::string_view>;

// Kept here rather than calling MetresPerUnit so that the reader's
// definition of the unit is stated where it is used.
constexpr double kMetresPerInch = 0.0254;
// CMU records at 120 Hz and AMC files do not say their rate.
constexpr double kAssumedFrameRateHz = 120.0;
// Frames x segments caps. A Motion stores every segment in every frame (one
// RigidTransform, 64 bytes, per sample) and the reader one row of all dof
// values per frame, so a short AMC that lists only frame numbers against a
// large ASF would otherwise allocate a dense motion far larger than the
// input (1.3 MB of frame numbers under CMU's 38 segments: 600 MB). CMU AMCs
// spend about 21 bytes of text per sample (13_29.amc), an AMC of all-zero
// values about 8, so a motion may hold one sample per kMinBytesPerSample
// bytes of ASF and AMC, plus kFreeSamples so that short AMCs of large
// skeletons still read: the motion stays within about 32 times the input
// (plus 4 MB). The BVH reader applies the same rule. 2^26 samples, ~70 times
// the largest CMU trial, is an absolute cap on top.
constexpr std::int64_t kMaxSamples = std::int64_t{1} << 26;
constexpr std::int64_t kMinBytesPerSample = 2;
constexpr std::int64_t kFreeSamples = std::int64_t{1} << 16;
// Missing bones named in a warning before "and N more".
constexpr std::size_t kNamedMissingBones = 3;
constexpr char kRootName[] = "root";

enum class Dof { kRx, kRy, kRz, kTx, kTy, kTz, kLength };

std::optional<Dof> ParseDof(std::string_view text) {
  const std::string t = ToLower(text);
  if (t == "rx") return Dof::kRx;
  if (t == "ry") return Dof::kRy;
  if (t == "rz") return Dof::kRz;
  if (t == "tx") return Dof::kTx;
  if (t == "ty") return Dof::kTy;
  if (t == "tz") return Dof::kTz;
  if (t == "l") return Dof::kLength;
  return std::nullopt;
}

bool IsRotation(Dof dof) { return dof == Dof::kRx || dof == Dof::kRy || dof == Dof::kRz; }
bool IsTranslation(Dof dof) { return dof == Dof::kTx || dof == Dof::kTy || dof == Dof::kTz; }
// 0, 1, 2 for x, y, z of a rotation or translation dof.
int DofAxis(Dof dof) {
  switch (dof) {
    case Dof::kRx:
    case Dof::kTx:
      return 0;
    case Dof::kRy:
    case Dof::kTy:
      return 1;
    case Dof::kRz:
    case Dof::kTz:
      return 2;
    case Dof::kLength:
      break;
  }
  return -1;
}

// "XYZ", "zyx", ...: the three axes in application order.
std::optional<std::array<int, 3>> ParseAxisOrder(std::string_view text) {
  if (text.size() != 3) return std::nullopt;
  std::array<int, 3> order{};
  bool seen[3] = {false, false, false};
  for (int i = 0; i < 3; ++i) {
    const char c = text[i];
    int axis = -1;
    if (c == 'x' || c == 'X') axis = 0;
    if (c == 'y' || c == 'Y') axis = 1;
    if (c == 'z' || c == 'Z') axis = 2;
    if (axis < 0 || seen[axis]) return std::nullopt;
    seen[axis] = true;
    order[i] = axis;
  }
  return order;
}

// Rotation that applies the angles about order[0] first, then order[1],
// then order[2]: R = R_order[2] * R_order[1] * R_order[0].
// angles_rad is indexed by axis (x, y, z), not by position in the order.
Eigen::Quaterniond RotationInApplicationOrder(const std::array<int, 3>& order,
                                              const Eigen::Vector3d& angles_rad) {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int axis : order) {
    q = Eigen::Quaterniond(Eigen::AngleAxisd(angles_rad[axis], Eigen::Vector3d::Unit(axis))) * q;
  }
  return q;
}

// The root (index 0) or an ASF bone, as read and then as resolved.
struct Node {
  std::string name;
  int line = 0;                                   // line of its definition (bone `begin`, `:root`)
  std::vector<Dof> dofs;                          // AMC value order
  std::array<int, 3> rotation_order = {0, 1, 2};  // application order of M
  Eigen::Vector3d axis_angles = Eigen::Vector3d::Zero();  // ASF angle unit
  std::array<int, 3> axis_order = {0, 1, 2};              // application order of C
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();    // unit, world
  double length_units = 0.0;
  bool has_direction = false;
  bool has_length = false;
  bool has_axis = false;

  int parent = -1;
  int parent_line = 0;  // hierarchy line that made it a child
  std::vector<int> children;

  // Resolved once units are known.
  Eigen::Quaterniond world_from_axis = Eigen::Quaterniond::Identity();  // C
  Eigen::Quaterniond parent_from_axis = Eigen::Quaterniond::Identity();
  Eigen::Vector3d joint_in_parent_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d tip_in_axis_m = Eigen::Vector3d::Zero();  // C^-1 dir len
  SegmentIndex segment;
  int value_offset = 0;  // first of its values in a frame's value row
};

struct AsfModel {
  std::vector<Node> nodes;  // nodes[0] is the root
  std::unordered_map<std::string, int> index_by_name;
  double metres_per_unit = kMetresPerInch;
  std::string length_unit;
  bool asf_degrees = true;
  Eigen::Vector3d root_position_units = Eigen::Vector3d::Zero();
  std::vector<std::string> warnings;
  int num_values = 0;  // values per AMC frame, all nodes together
};

struct HierarchyLine {
  int line = 0;
  std::vector<std::string> names;  // parent, children...
};

// Parses the numbers fields[first..] into out; `what` names them in errors.
Status ParseNumbers(const LineReader& reader, const Fields& fields, std::size_t first,
                    std::size_t count, std::string_view what, double* out) {
  if (fields.size() != first + count) {
    return reader.Error(std::string(what) + " expects " + std::to_string(count) + " numbers, got " +
                        std::to_string(fields.size() - first));
  }
  for (std::size_t i = 0; i < count; ++i) {
    if (!ParseDouble(fields[first + i], &out[i])) {
      return reader.Error("bad number " + Quote(fields[first + i]) + " in " + std::string(what) +
                          " (expected a number)");
    }
  }
  return Status::Ok();
}

class AsfParser {
 public:
  AsfParser(std::string_view text, std::string_view name) : reader_(text, std::string(name)) {}

  Result<AsfModel> Parse() {
    model_.nodes.emplace_back();
    model_.nodes[0].name = kRootName;
    model_.index_by_name.emplace(kRootName, 0);

    std::string_view raw;
    while (reader_.Next(&raw)) {
      const std::string_view line = Trim(StripComment(raw, '#'));
      if (line.empty()) continue;
      const Fields fields = SplitFields(line);
      if (fields.empty()) continue;
      if (fields[0].front() == ':') {
        MOCAP_RETURN_IF_ERROR(StartSection(fields));
        continue;
      }
      switch (section_) {
        case Section::kNone:
          return reader_.Error("unexpected " + Quote(fields[0]) +
                               " before the first section (expected a "
                               "keyword such as :units or :root)");
        case Section::kUnits:
          MOCAP_RETURN_IF_ERROR(UnitsLine(fields));
          break;
        case Section::kRoot:
          MOCAP_RETURN_IF_ERROR(RootLine(fields));
          break;
        case Section::kBonedata:
          MOCAP_RETURN_IF_ERROR(BoneLine(fields));
          break;
        case Section::kHierarchy:
          MOCAP_RETURN_IF_ERROR(HierarchyEntry(fields));
          break;
        case Section::kIgnored:
          break;
      }
    }
    MOCAP_RETURN_IF_ERROR(CloseSection());
    MOCAP_RETURN_IF_ERROR(Finish());
    return std::move(model_);
  }

 private:
  enum class Section { kNone, kUnits, kRoot, kBonedata, kHierarchy, kIgnored };

  Status StartSection(const Fields& fields) {
    MOCAP_RETURN_IF_ERROR(CloseSection());
    const std::string_view key = fields[0];
    if (EqualsIgnoreCase(key, ":units")) {
      section_ = Section::kUnits;
      // Some writers put the pairs on the keyword line.
      if (fields.size() > 1) {
        return UnitsLine(Fields(fields.begin() + 1, fields.end()));
      }
    } else if (EqualsIgnoreCase(key, ":root")) {
      if (seen_root_) return reader_.Error("second :root section");
      seen_root_ = true;
      model_.nodes[0].line = reader_.line_number();
      section_ = Section::kRoot;
    } else if (EqualsIgnoreCase(key, ":bonedata")) {
      if (seen_bonedata_) return reader_.Error("second :bonedata section");
      seen_bonedata_ = true;
      section_ = Section::kBonedata;
    } else if (EqualsIgnoreCase(key, ":hierarchy")) {
      if (seen_hierarchy_) return reader_.Error("second :hierarchy section");
      seen_hierarchy_ = true;
      section_ = Section::kHierarchy;
    } else if (EqualsIgnoreCase(key, ":version") || EqualsIgnoreCase(key, ":name") ||
               EqualsIgnoreCase(key, ":documentation")) {
      section_ = Section::kIgnored;
    } else {
      model_.warnings.push_back(reader_.file_name() + ":" + std::to_string(reader_.line_number()) +
                                ": unknown section " + Quote(key) + " skipped");
      section_ = Section::kIgnored;
    }
    return Status::Ok();
  }

  // Checks that the section being left is complete.
  Status CloseSection() {
    if (in_bone_) {
      return reader_.Error("bone " + Quote(model_.nodes.back().name) + " (begun at line " +
                           std::to_string(model_.nodes.back().line) +
                           ") has no 'end' (expected 'end')");
    }
    if (section_ == Section::kHierarchy && hierarchy_state_ == kInside) {
      return reader_.Error(":hierarchy has no 'end' (expected 'end')");
    }
    return Status::Ok();
  }

  Status UnitsLine(const Fields& fields) {
    if (fields.size() % 2 != 0) {
      return reader_.Error("expected 'name value' pairs in :units, got " + Quote(fields.back()) +
                           " without a value");
    }
    for (std::size_t i = 0; i < fields.size(); i += 2) {
      const std::string_view key = fields[i];
      const std::string_view value = fields[i + 1];
      if (EqualsIgnoreCase(key, "length")) {
        double scale = 0.0;
        if (!ParseDouble(value, &scale) || scale <= 0.0) {
          return reader_.Error("bad :units length " + Quote(value) +
                               " (expected a positive number)");
        }
        model_.metres_per_unit = kMetresPerInch / scale;
        model_.length_unit =
            "in/" + std::string(value) + " (ASF :units length " + std::string(value) + ")";
      } else if (EqualsIgnoreCase(key, "angle")) {
        const std::string unit = ToLower(value);
        if (unit == "deg" || unit == "degree" || unit == "degrees") {
          model_.asf_degrees = true;
        } else if (unit == "rad" || unit == "radian" || unit == "radians") {
          model_.asf_degrees = false;
        } else {
          return reader_.Error("bad :units angle " + Quote(value) + " (expected deg or rad)");
        }
      } else if (!EqualsIgnoreCase(key, "mass")) {
        model_.warnings.push_back(reader_.file_name() + ":" +
                                  std::to_string(reader_.line_number()) +
                                  ": unknown :units entry " + Quote(key) + " ignored");
      }
    }
    return Status::Ok();
  }

  Status RootLine(const Fields& fields) {
    Node& root = model_.nodes[0];
    const std::string_view key = fields[0];
    if (EqualsIgnoreCase(key, "order")) {
      root.dofs.clear();
      std::vector<int> rotation_axes;
      for (std::size_t i = 1; i < fields.size(); ++i) {
        const std::optional<Dof> dof = ParseDof(fields[i]);
        if (!dof || *dof == Dof::kLength) {
          return reader_.Error("bad root order channel " + Quote(fields[i]) +
                               " (expected TX, TY, TZ, RX, RY or RZ)");
        }
        for (Dof seen : root.dofs) {
          if (seen == *dof) {
            return reader_.Error("root order channel " + Quote(fields[i]) + " listed twice");
          }
        }
        root.dofs.push_back(*dof);
        if (IsRotation(*dof)) rotation_axes.push_back(DofAxis(*dof));
      }
      // Axes the root does not rotate about never contribute, so where they
      // sit in the order does not matter; append them.
      for (int axis = 0; axis < 3; ++axis) {
        bool listed = false;
        for (int a : rotation_axes) listed = listed || a == axis;
        if (!listed) rotation_axes.push_back(axis);
      }
      root.rotation_order = {rotation_axes[0], rotation_axes[1], rotation_axes[2]};
    } else if (EqualsIgnoreCase(key, "axis")) {
      if (fields.size() != 2) {
        return reader_.Error("root axis expects one order such as XYZ, got " +
                             std::to_string(fields.size() - 1) + " fields");
      }
      const auto order = ParseAxisOrder(fields[1]);
      if (!order) {
        return reader_.Error("bad root axis order " + Quote(fields[1]) +
                             " (expected a permutation of XYZ)");
      }
      root.axis_order = *order;
    } else if (EqualsIgnoreCase(key, "position")) {
      return ParseNumbers(reader_, fields, 1, 3, "root position",
                          model_.root_position_units.data());
    } else if (EqualsIgnoreCase(key, "orientation")) {
      return ParseNumbers(reader_, fields, 1, 3, "root orientation", root.axis_angles.data());
    } else {
      model_.warnings.push_back(reader_.file_name() + ":" + std::to_string(reader_.line_number()) +
                                ": unknown :root entry " + Quote(key) + " ignored");
    }
    return Status::Ok();
  }

  Status BoneLine(const Fields& fields) {
    const std::string_view key = fields[0];
    if (EqualsIgnoreCase(key, "begin")) {
      if (in_bone_) {
        return reader_.Error("'begin' inside bone " + Quote(model_.nodes.back().name) +
                             " (expected 'end' first)");
      }
      in_bone_ = true;
      in_limits_ = false;
      model_.nodes.emplace_back();
      model_.nodes.back().line = reader_.line_number();
      return Status::Ok();
    }
    if (!in_bone_) {
      return reader_.Error("unexpected " + Quote(key) + " outside a bone (expected 'begin')");
    }
    Node& bone = model_.nodes.back();
    const bool continues_limits = key.front() == '(' && in_limits_;
    in_limits_ = false;
    if (EqualsIgnoreCase(key, "end")) {
      in_bone_ = false;
      return EndBone();
    }
    if (continues_limits) {
      // Further "(min max)" pairs of a multi-line limits entry: ignored.
      in_limits_ = true;
      return Status::Ok();
    }
    if (EqualsIgnoreCase(key, "limits")) {
      in_limits_ = true;
    } else if (EqualsIgnoreCase(key, "id")) {
      // Ids are not used: the hierarchy names bones.
    } else if (EqualsIgnoreCase(key, "name")) {
      return BoneName(fields, bone);
    } else if (EqualsIgnoreCase(key, "direction")) {
      return BoneDirection(fields, bone);
    } else if (EqualsIgnoreCase(key, "length")) {
      return BoneLength(fields, bone);
    } else if (EqualsIgnoreCase(key, "axis")) {
      return BoneAxis(fields, bone);
    } else if (EqualsIgnoreCase(key, "dof")) {
      return BoneDofs(fields, bone);
    } else if (key.front() == '(') {
      return reader_.Error("unexpected " + Quote(key) + " (a limits pair without 'limits')");
    } else {
      // Acclaim also defines bodymass and cofmass; nothing here uses them.
      model_.warnings.push_back(reader_.file_name() + ":" + std::to_string(reader_.line_number()) +
                                ": unknown bone entry " + Quote(key) + " ignored");
    }
    return Status::Ok();
  }

  // The entries of a bone, one function each; `bone` is the bone being read.
  Status BoneName(const Fields& fields, Node& bone) {
    if (fields.size() != 2) {
      return reader_.Error("bone name expects one field, got " + std::to_string(fields.size() - 1));
    }
    if (!bone.name.empty()) {
      return reader_.Error("bone " + Quote(bone.name) + " has a second name line");
    }
    bone.name = std::string(fields[1]);
    if (!model_.index_by_name.emplace(bone.name, static_cast<int>(model_.nodes.size()) - 1)
             .second) {
      return reader_.Error("duplicate bone name " + Quote(bone.name) +
                           (bone.name == kRootName ? " (root is the :root section)" : ""));
    }
    return Status::Ok();
  }

  Status BoneDirection(const Fields& fields, Node& bone) {
    MOCAP_RETURN_IF_ERROR(ParseNumbers(reader_, fields, 1, 3, "direction", bone.direction.data()));
    const double norm = bone.direction.norm();
    if (!(norm > 1e-12) || !std::isfinite(norm)) {
      return reader_.Error(
          "bone direction is a zero (or overflowing) "
          "vector (expected a non-zero direction)");
    }
    bone.direction /= norm;
    bone.has_direction = true;
    return Status::Ok();
  }

  Status BoneLength(const Fields& fields, Node& bone) {
    MOCAP_RETURN_IF_ERROR(ParseNumbers(reader_, fields, 1, 1, "length", &bone.length_units));
    if (bone.length_units < 0.0) {
      return reader_.Error("negative bone length " + Quote(fields[1]) +
                           " (expected a length >= 0)");
    }
    bone.has_length = true;
    return Status::Ok();
  }

  Status BoneAxis(const Fields& fields, Node& bone) {
    if (fields.size() != 5) {
      return reader_.Error(
          "axis expects 3 angles and an order such as XYZ, "
          "got " +
          std::to_string(fields.size() - 1) + " fields");
    }
    Fields angles(fields.begin(), fields.begin() + 4);
    MOCAP_RETURN_IF_ERROR(ParseNumbers(reader_, angles, 1, 3, "axis", bone.axis_angles.data()));
    const auto order = ParseAxisOrder(fields[4]);
    if (!order) {
      return reader_.Error("bad axis order " + Quote(fields[4]) +
                           " (expected a permutation of XYZ)");
    }
    bone.axis_order = *order;
    bone.rotation_order = *order;
    bone.has_axis = true;
    return Status::Ok();
  }

  Status BoneDofs(const Fields& fields, Node& bone) {
    bone.dofs.clear();
    for (std::size_t i = 1; i < fields.size(); ++i) {
      const std::optional<Dof> dof = ParseDof(fields[i]);
      if (!dof) {
        return reader_.Error("bad dof " + Quote(fields[i]) +
                             " (expected rx, ry, rz, tx, ty, tz or l)");
      }
      for (Dof seen : bone.dofs) {
        if (seen == *dof) {
          return reader_.Error("dof " + Quote(fields[i]) + " listed twice");
        }
      }
      bone.dofs.push_back(*dof);
    }
    return Status::Ok();
  }

  Status EndBone() {
    const Node& bone = model_.nodes.back();
    if (bone.name.empty()) {
      return reader_.Error("bone begun at line " + std::to_string(bone.line) +
                           " has no name (expected a 'name' line)");
    }
    const char* missing = !bone.has_direction ? "direction"
                          : !bone.has_length  ? "length"
                          : !bone.has_axis    ? "axis"
                                              : nullptr;
    if (missing != nullptr) {
      return reader_.Error("bone " + Quote(bone.name) + " has no '" + missing +
                           "' line (expected one before 'end')");
    }
    return Status::Ok();
  }

  Status HierarchyEntry(const Fields& fields) {
    if (EqualsIgnoreCase(fields[0], "begin") && fields.size() == 1) {
      if (hierarchy_state_ != kBefore) {
        return reader_.Error("second 'begin' in :hierarchy");
      }
      hierarchy_state_ = kInside;
      return Status::Ok();
    }
    if (EqualsIgnoreCase(fields[0], "end") && fields.size() == 1) {
      if (hierarchy_state_ != kInside) {
        return reader_.Error("'end' without 'begin' in :hierarchy");
      }
      hierarchy_state_ = kAfter;
      return Status::Ok();
    }
    if (hierarchy_state_ != kInside) {
      return reader_.Error("unexpected " + Quote(fields[0]) +
                           " in :hierarchy (expected 'parent child...' "
                           "lines between 'begin' and 'end')");
    }
    HierarchyLine entry;
    entry.line = reader_.line_number();
    for (std::string_view f : fields) entry.names.emplace_back(f);
    hierarchy_.push_back(std::move(entry));
    return Status::Ok();
  }

  Status EndOfFileError(std::string_view what) const {
    return reader_.ErrorAt(std::max(1, reader_.line_number()), what);
  }

  // Resolves the hierarchy and checks it is a tree under root.
  Status Finish() {
    if (!seen_root_) {
      return EndOfFileError(
          "reached the end of the file without a :root "
          "section (expected :root)");
    }
    if (!seen_bonedata_) {
      return EndOfFileError(
          "reached the end of the file without a :bonedata "
          "section (expected :bonedata)");
    }
    if (model_.nodes.size() > 1 && !seen_hierarchy_) {
      return EndOfFileError(
          "reached the end of the file without a "
          ":hierarchy section (expected :hierarchy)");
    }
    if (model_.length_unit.empty()) {
      model_.length_unit = "in (ASF :units has no length)";
    }
    std::vector<Node>& nodes = model_.nodes;
    for (const HierarchyLine& entry : hierarchy_) {
      std::vector<int> ids;
      for (const std::string& name : entry.names) {
        const auto it = model_.index_by_name.find(name);
        if (it == model_.index_by_name.end()) {
          return reader_.ErrorAt(entry.line, "unknown bone " + Quote(name) +
                                                 " in :hierarchy (expected a bone "
                                                 "defined in :bonedata, or root)");
        }
        ids.push_back(it->second);
      }
      const int parent = ids[0];
      for (std::size_t i = 1; i < ids.size(); ++i) {
        Node& child = nodes[ids[i]];
        if (ids[i] == 0) {
          return reader_.ErrorAt(entry.line, "root listed as a child of " +
                                                 Quote(nodes[parent].name) +
                                                 " (root has no parent; a cycle)");
        }
        if (ids[i] == parent) {
          return reader_.ErrorAt(entry.line, "bone " + Quote(child.name) +
                                                 " listed as its own child "
                                                 "(a cycle)");
        }
        if (child.parent >= 0) {
          return reader_.ErrorAt(entry.line, "bone " + Quote(child.name) +
                                                 " listed as a child twice (first at line " +
                                                 std::to_string(child.parent_line) +
                                                 "; expected one parent per bone)");
        }
        child.parent = parent;
        child.parent_line = entry.line;
        nodes[parent].children.push_back(ids[i]);
      }
    }
    return CheckReachable();
  }

  // Every bone has at most one parent now; one not reached from root either
  // has no parent or hangs under a cycle.
  Status CheckReachable() const {
    const std::vector<Node>& nodes = model_.nodes;
    std::vector<char> reached(nodes.size(), 0);
    std::vector<int> queue = {0};
    reached[0] = 1;
    for (std::size_t head = 0; head < queue.size(); ++head) {
      for (int child : nodes[queue[head]].children) {
        if (!reached[child]) {
          reached[child] = 1;
          queue.push_back(child);
        }
      }
    }
    for (std::size_t i = 1; i < nodes.size(); ++i) {
      if (reached[i]) continue;
      // Walk up: at most nodes.size() steps unless there is a cycle.
      int at = static_cast<int>(i);
      for (std::size_t steps = 0; steps <= nodes.size(); ++steps) {
        if (nodes[at].parent < 0) break;
        at = nodes[at].parent;
      }
      if (nodes[at].parent >= 0) {
        // After more steps than there are nodes, `at` is on the cycle.
        return reader_.ErrorAt(nodes[at].parent_line,
                               "bone " + Quote(nodes[at].name) +
                                   " is in a cycle of :hierarchy (expected a "
                                   "tree under root)");
      }
      return reader_.ErrorAt(nodes[i].line, "bone " + Quote(nodes[i].name) +
                                                " is not reached from root in :hierarchy "
                                                "(expected every bone under root)");
    }
    return Status::Ok();
  }

  enum HierarchyState { kBefore, kInside, kAfter };

  LineReader reader_;
  AsfModel model_;
  Section section_ = Section::kNone;
  bool seen_root_ = false;
  bool seen_bonedata_ = false;
  bool seen_hierarchy_ = false;
  bool in_bone_ = false;
  bool in_limits_ = false;
  HierarchyState hierarchy_state_ = kBefore;
  std::vector<HierarchyLine> hierarchy_;
};

double AngleScale(bool degrees) { return degrees ? kPi / 180.0 : 1.0; }

// parent_from_segment (world_from_root for the root) for one node, given its
// raw values in file units, in dof order.
RigidTransform NodeTransform(const AsfModel& model, const Node& node, const double* values,
                             double amc_angle_scale) {
  Eigen::Vector3d angles_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation_units = Eigen::Vector3d::Zero();
  const bool is_root = node.parent < 0;
  if (is_root) translation_units = model.root_position_units;
  for (std::size_t i = 0; i < node.dofs.size(); ++i) {
    const Dof dof = node.dofs[i];
    if (IsRotation(dof)) angles_rad[DofAxis(dof)] = values[i] * amc_angle_scale;
    if (IsTranslation(dof)) translation_units[DofAxis(dof)] = values[i];
  }
  const Eigen::Quaterniond motion = RotationInApplicationOrder(node.rotation_order, angles_rad);
  const Eigen::Vector3d translation_m = translation_units * model.metres_per_unit;
  if (is_root) {
    return RigidTransform(node.world_from_axis * motion, translation_m);
  }
  return RigidTransform(node.parent_from_axis * motion,
                        node.joint_in_parent_m + node.parent_from_axis * translation_m);
}

// Default raw values of a node: what a frame that omits it means.
std::vector<double> DefaultValues(const AsfModel& model, const Node& node) {
  std::vector<double> values(node.dofs.size(), 0.0);
  if (node.parent < 0) {
    for (std::size_t i = 0; i < node.dofs.size(); ++i) {
      if (IsTranslation(node.dofs[i])) {
        values[i] = model.root_position_units[DofAxis(node.dofs[i])];
      }
    }
  }
  return values;
}

Status AddSegment(std::string_view asf_name, int line, Skeleton* skeleton, Segment segment,
                  SegmentIndex* index) {
  const std::string name = segment.name;
  Result<SegmentIndex> added = skeleton->AddSegment(std::move(segment));
  if (!added.ok()) {
    return ParseError(asf_name, line,
                      "cannot add segment " + Quote(name) + ": " + added.status().message());
  }
  *index = *added;
  return Status::Ok();
}

// Resolves the frames and lengths of every node and builds the skeleton:
// ASF bones breadth-first from root, then the end sites of leaf bones.
Result<Skeleton> BuildSkeleton(AsfModel& model, std::string_view asf_name) {
  std::vector<Node>& nodes = model.nodes;
  const double angle_scale = AngleScale(model.asf_degrees);
  for (Node& node : nodes) {
    node.world_from_axis =
        RotationInApplicationOrder(node.axis_order, node.axis_angles * angle_scale);
    node.tip_in_axis_m = node.world_from_axis.conjugate() *
                         (node.direction * node.length_units * model.metres_per_unit);
    // A huge length with a tiny :units length can overflow; the motion
    // would then be all NaN rather than an error.
    if (!node.tip_in_axis_m.allFinite() ||
        !(model.root_position_units * model.metres_per_unit).allFinite()) {
      return ParseError(
          asf_name, node.line,
          "length of " + Quote(node.name) + " overflows in metres (expected a finite size)");
    }
  }
  std::vector<int> order = {0};
  for (std::size_t head = 0; head < order.size(); ++head) {
    for (int child : nodes[order[head]].children) order.push_back(child);
  }
  // CheckReachable guarantees the breadth-first order covers every node.
  for (int id : order) {
    Node& node = nodes[id];
    if (node.parent >= 0) {
      const Node& parent = nodes[node.parent];
      node.parent_from_axis = parent.world_from_axis.conjugate() * node.world_from_axis;
      node.joint_in_parent_m = parent.tip_in_axis_m;
    }
    node.value_offset = model.num_values;
    model.num_values += static_cast<int>(node.dofs.size());
  }

  Skeleton skeleton;
  for (int id : order) {
    Node& node = nodes[id];
    Segment segment;
    segment.name = node.name;
    if (node.parent >= 0) segment.parent = nodes[node.parent].segment;
    const std::vector<double> values = DefaultValues(model, node);
    segment.parent_from_segment_base = NodeTransform(model, node, values.data(), 1.0);
    segment.bone_length_m = node.length_units * model.metres_per_unit;
    MOCAP_RETURN_IF_ERROR(
        AddSegment(asf_name, node.line, &skeleton, std::move(segment), &node.segment));
  }
  for (int id : order) {
    const Node& node = nodes[id];
    if (node.parent < 0 || !node.children.empty()) continue;
    Segment segment;
    segment.name = node.name + "_end";
    segment.parent = node.segment;
    segment.parent_from_segment_base = RigidTransform::FromTranslation(node.tip_in_axis_m);
    segment.end_site = true;
    SegmentIndex unused;
    MOCAP_RETURN_IF_ERROR(AddSegment(asf_name, node.line, &skeleton, std::move(segment), &unused));
  }
  return skeleton;
}

struct AmcData {
  int num_frames = 0;
  std::vector<double> values;  // num_frames rows of model.num_values
  bool degrees = true;
};

// Where a frame stands in the AMC, for warnings about it.
struct AmcFrame {
  long long number = 0;  // as written
  int line = 0;          // of its frame number
  int bones_listed = 0;  // lines of bones with dofs
};

// "a, b, c and 4 more" for the bones (node ids) in `ids`.
std::string NameBones(const AsfModel& model, const std::vector<int>& ids) {
  std::string out;
  for (std::size_t i = 0; i < ids.size() && i < kNamedMissingBones; ++i) {
    if (i > 0) out += ", ";
    out += Quote(model.nodes[static_cast<std::size_t>(ids[i])].name);
  }
  if (ids.size() > kNamedMissingBones) {
    out += " and " + std::to_string(ids.size() - kNamedMissingBones) + " more";
  }
  return out;
}

// Whether frame `frame` listed node `node` (`listed`: frames x nodes flags).
bool IsListed(const std::vector<unsigned char>& listed, std::size_t num_nodes, std::size_t frame,
              std::size_t node) {
  return listed[frame * num_nodes + node] != 0;
}

// "file:line: " of a frame's frame number, to start a warning about it.
std::string FrameLocation(const LineReader& reader, const AmcFrame& frame) {
  return reader.file_name() + ":" + std::to_string(frame.line) + ": ";
}

// Bones with dofs that some frame lists: what every frame should list.
struct ExpectedBones {
  std::vector<int> nodes;
  std::vector<int> first_frame;  // per node: the first frame listing it, -1 if none
};

ExpectedBones FindExpectedBones(const AsfModel& model, std::size_t num_frames,
                                const std::vector<unsigned char>& listed) {
  const std::size_t num_nodes = model.nodes.size();
  ExpectedBones expected;
  expected.first_frame.assign(num_nodes, -1);
  for (std::size_t n = 0; n < num_nodes; ++n) {
    if (model.nodes[n].dofs.empty()) continue;
    for (std::size_t f = 0; f < num_frames; ++f) {
      if (IsListed(listed, num_nodes, f, n)) {
        expected.first_frame[n] = static_cast<int>(f);
        expected.nodes.push_back(static_cast<int>(n));
        break;
      }
    }
  }
  return expected;
}

// The expected bones frame `frame` does not list.
std::vector<int> MissingBones(const ExpectedBones& expected,
                              const std::vector<unsigned char>& listed, std::size_t num_nodes,
                              std::size_t frame) {
  std::vector<int> missing;
  for (int n : expected.nodes) {
    if (!IsListed(listed, num_nodes, frame, static_cast<std::size_t>(n))) missing.push_back(n);
  }
  return missing;
}

// A file cut in its last frame: drops a last frame without bone lines, or
// warns about a last frame that lacks bones. Returns whether the last frame
// (still there) has had its own warning.
bool HandleCutLastFrame(const AsfModel& model, const LineReader& reader,
                        const ExpectedBones& expected, std::vector<AmcFrame>& frames,
                        std::vector<unsigned char>& listed, AmcData& amc,
                        std::vector<std::string>* warnings) {
  const std::size_t num_nodes = model.nodes.size();
  const std::size_t row = static_cast<std::size_t>(model.num_values);
  const bool has_dofs = model.num_values > 0;
  const int num_expected = static_cast<int>(expected.nodes.size());
  if (frames.size() > 1 && frames.back().bones_listed == 0 && has_dofs) {
    const AmcFrame& last = frames.back();
    warnings->push_back(FrameLocation(reader, last) + "the file ends after frame number " +
                        std::to_string(last.number) +
                        " with no bone lines (the file may be cut); that frame is left out");
    frames.pop_back();
    amc.num_frames = static_cast<int>(frames.size());
    amc.values.resize(frames.size() * row);
    listed.resize(frames.size() * num_nodes);
  } else if (frames.size() > 1 && frames.back().bones_listed < num_expected) {
    const AmcFrame& last = frames.back();
    const std::vector<int> missing = MissingBones(expected, listed, num_nodes, frames.size() - 1);
    warnings->push_back(
        FrameLocation(reader, last) + "the file ends inside frame " + std::to_string(last.number) +
        " (the file may be cut): it lists " + std::to_string(last.bones_listed) + " of the " +
        std::to_string(num_expected) + " bones that other frames list; " +
        std::to_string(missing.size()) + " missing (" + NameBones(model, missing) +
        ") keep their values from frame " + std::to_string(frames[frames.size() - 2].number));
    return true;
  }
  return false;
}

// The frames before `last_checked` that lack bones: one warning for all of them.
void WarnFramesLackingBones(const AsfModel& model, const LineReader& reader,
                            const ExpectedBones& expected, const std::vector<AmcFrame>& frames,
                            const std::vector<unsigned char>& listed, std::size_t last_checked,
                            std::vector<std::string>* warnings) {
  const int num_expected = static_cast<int>(expected.nodes.size());
  std::size_t lacking = 0;
  std::size_t empty = 0;
  std::size_t first_lacking = 0;
  for (std::size_t f = 0; f < last_checked; ++f) {
    if (frames[f].bones_listed >= num_expected) continue;
    if (lacking == 0) first_lacking = f;
    ++lacking;
    if (frames[f].bones_listed == 0) ++empty;
  }
  if (lacking == 0) return;
  const AmcFrame& first = frames[first_lacking];
  const std::vector<int> missing =
      MissingBones(expected, listed, model.nodes.size(), first_lacking);
  std::string message = FrameLocation(reader, first) + "frame " + std::to_string(first.number) +
                        " lacks " + std::to_string(missing.size()) + " of the " +
                        std::to_string(num_expected) + " bones that other frames list (" +
                        NameBones(model, missing) + ")";
  if (lacking > 1) {
    message += "; " + std::to_string(lacking) + " frames lack bones";
  }
  if (empty > 0) {
    message += (lacking > 1 ? ", " : "; ") + std::to_string(empty) +
               (empty == 1 ? " frame has" : " frames have") + " no bone lines at all";
  }
  message +=
      "; a missing bone keeps its value from the frame before (before its first listing, "
      "its first listed value)";
  warnings->push_back(std::move(message));
}

// Fill: forward from the frame before, and backward before a first listing.
void FillMissingBones(const AsfModel& model, const ExpectedBones& expected, std::size_t num_frames,
                      const std::vector<unsigned char>& listed, AmcData& amc) {
  const std::size_t num_nodes = model.nodes.size();
  const std::size_t row = static_cast<std::size_t>(model.num_values);
  for (int n : expected.nodes) {
    const Node& node = model.nodes[static_cast<std::size_t>(n)];
    const std::size_t offset = static_cast<std::size_t>(node.value_offset);
    const std::size_t first =
        static_cast<std::size_t>(expected.first_frame[static_cast<std::size_t>(n)]);
    for (std::size_t f = 0; f < num_frames; ++f) {
      if (IsListed(listed, num_nodes, f, static_cast<std::size_t>(n))) continue;
      const std::size_t from = f < first ? first : f - 1;
      std::copy_n(amc.values.begin() + static_cast<std::ptrdiff_t>(from * row + offset),
                  node.dofs.size(),
                  amc.values.begin() + static_cast<std::ptrdiff_t>(f * row + offset));
    }
  }
}

// Checks and completes the frames ParseAmc read: reports frames that lack
// bones other frames list, drops a last frame the file ends in before any
// bone line, and gives each missing bone the value it had in the frame
// before (or, before its first listing, its first listed value); see the
// conventions at the top. `listed` holds, per frame and node, whether the
// frame listed the node.
Status CompleteAmcFrames(const AsfModel& model, const LineReader& reader,
                         std::vector<AmcFrame>& frames, std::vector<unsigned char>& listed,
                         AmcData& amc, std::vector<std::string>* warnings) {
  if (frames.empty()) return Status::Ok();
  const ExpectedBones expected = FindExpectedBones(model, frames.size(), listed);
  const bool has_dofs = model.num_values > 0;
  if (has_dofs && expected.nodes.empty()) {
    return reader.ErrorAt(frames.front().line,
                          std::to_string(frames.size()) +
                              (frames.size() == 1 ? " frame number" : " frame numbers") +
                              " but no bone lines (expected bone values after each frame "
                              "number); nothing in the AMC is motion");
  }
  // The cut last frame has its own warning.
  const bool last_reported =
      HandleCutLastFrame(model, reader, expected, frames, listed, amc, warnings);
  const std::size_t last_checked = frames.size() - (last_reported ? 1 : 0);
  WarnFramesLackingBones(model, reader, expected, frames, listed, last_checked, warnings);
  FillMissingBones(model, expected, frames.size(), listed, amc);
  return Status::Ok();
}

// ParseAmc's pass over the lines of an AMC: the state it carries from line
// to line and one step per kind of line.
class AmcLineParser {
 public:
  // `input_bytes`: the sizes of the ASF and the AMC together, which bound
  // the motion (kMinBytesPerSample).
  AmcLineParser(const AsfModel& model, int num_segments, std::size_t input_bytes,
                const LineReader& reader, std::vector<std::string>* warnings)
      : model_(model),
        reader_(reader),
        warnings_(warnings),
        input_bytes_(input_bytes),
        num_nodes_(model.nodes.size()),
        segments_(std::max(1, num_segments)),
        most_samples_(std::min(kMaxSamples, kFreeSamples + static_cast<std::int64_t>(input_bytes) /
                                                               kMinBytesPerSample)),
        defaults_(static_cast<std::size_t>(model.num_values), 0.0),
        warned_length_(num_nodes_, false) {
    amc_.degrees = model.asf_degrees;
    // One frame's row before its lines are read; CompleteAmcFrames replaces
    // the values of bones a frame omits but other frames list, so what stays
    // is the base pose of bones no frame lists.
    for (const Node& node : model.nodes) {
      const std::vector<double> d = DefaultValues(model, node);
      for (std::size_t i = 0; i < d.size(); ++i) {
        defaults_[static_cast<std::size_t>(node.value_offset) + i] = d[i];
      }
    }
  }

  // One non-empty line, split into fields.
  Status Line(const Fields& fields) {
    if (fields[0].front() == ':') return Keyword(fields);
    long long frame_number = 0;
    if (fields.size() == 1 && ParseInt(fields[0], &frame_number)) return FrameNumber(frame_number);
    return BoneValues(fields);
  }

  // After the last line: the end-of-file checks and CompleteAmcFrames.
  Result<AmcData> Finish(std::string_view text, std::string_view name) {
    if (amc_.num_frames == 0) {
      warnings_->push_back(std::string(name) + ": AMC has no frames");
    }
    // A cut inside the last number still parses as a shorter number. Files
    // without a final newline are legitimate, hence a warning; a value followed
    // by a blank or a comment was written whole.
    if (!last_value_.empty() &&
        last_value_.data() + last_value_.size() == text.data() + text.size()) {
      warnings_->push_back(reader_.file_name() + ":" + std::to_string(last_value_line_) +
                           ": the file ends without a newline inside the motion data; its last "
                           "value may be cut (read as " +
                           Quote(last_value_) + ")");
    }
    MOCAP_RETURN_IF_ERROR(CompleteAmcFrames(model_, reader_, frames_, listed_, amc_, warnings_));
    return std::move(amc_);
  }

 private:
  Status Keyword(const Fields& fields) {
    if (in_frames_) {
      return reader_.Error("keyword " + Quote(fields[0]) +
                           " after frame data (expected keywords before "
                           "the first frame)");
    }
    if (EqualsIgnoreCase(fields[0], ":DEGREES")) {
      amc_.degrees = true;
    } else if (EqualsIgnoreCase(fields[0], ":RADIANS")) {
      amc_.degrees = false;
    } else if (!EqualsIgnoreCase(fields[0], ":FULLY-SPECIFIED")) {
      warnings_->push_back(reader_.file_name() + ":" + std::to_string(reader_.line_number()) +
                           ": unknown keyword " + Quote(fields[0]) + " ignored");
    }
    return Status::Ok();
  }

  Status FrameNumber(long long frame_number) {
    if (in_frames_) {
      if (frame_number <= last_frame_number_) {
        return reader_.Error("frame number " + std::to_string(frame_number) + " after frame " +
                             std::to_string(last_frame_number_) +
                             " (expected increasing frame numbers)");
      }
      if (frame_number != last_frame_number_ + 1 && !warned_gap_) {
        warned_gap_ = true;
        warnings_->push_back(reader_.file_name() + ":" + std::to_string(reader_.line_number()) +
                             ": frame numbers skip from " + std::to_string(last_frame_number_) +
                             " to " + std::to_string(frame_number) +
                             "; frames are read in row order");
      }
    }
    if ((static_cast<std::int64_t>(amc_.num_frames) + 1) * segments_ > most_samples_) {
      std::size_t empty = 0;
      for (const AmcFrame& frame : frames_) empty += frame.bones_listed == 0 ? 1 : 0;
      return reader_.Error(
          "too many frames for " + std::to_string(segments_) + " segments: frame " +
          std::to_string(amc_.num_frames + 1) + " would make more motion than these " +
          std::to_string(input_bytes_) + " bytes of ASF and AMC can describe (at most " +
          std::to_string(most_samples_) + " frames x segments: one per " +
          std::to_string(kMinBytesPerSample) + " bytes of input plus " +
          std::to_string(kFreeSamples) + ", and never more than " + std::to_string(kMaxSamples) +
          "); " + std::to_string(empty) + " of the frames so far have no bone lines");
    }
    in_frames_ = true;
    last_frame_number_ = frame_number;
    ++amc_.num_frames;
    frames_.push_back({frame_number, reader_.line_number(), 0});
    amc_.values.insert(amc_.values.end(), defaults_.begin(), defaults_.end());
    listed_.resize(listed_.size() + num_nodes_, 0);
    return Status::Ok();
  }

  Status BoneValues(const Fields& fields) {
    const std::string_view bone_name = fields[0];
    if (!in_frames_) {
      return reader_.Error("data " + Quote(bone_name) +
                           " before the first frame number (expected a line "
                           "with a frame number)");
    }
    const auto it = model_.index_by_name.find(std::string(bone_name));
    if (it == model_.index_by_name.end()) {
      return reader_.Error("unknown bone " + Quote(bone_name) +
                           " (expected a bone of the ASF skeleton)");
    }
    const Node& node = model_.nodes[it->second];
    const int frame = amc_.num_frames - 1;
    unsigned char& listed_here = listed_[static_cast<std::size_t>(frame) * num_nodes_ +
                                         static_cast<std::size_t>(it->second)];
    if (listed_here != 0) {
      return reader_.Error("bone " + Quote(bone_name) + " listed twice in frame " +
                           std::to_string(last_frame_number_));
    }
    listed_here = 1;
    if (!node.dofs.empty()) ++frames_.back().bones_listed;
    const std::size_t expected = node.dofs.size();
    if (fields.size() - 1 != expected) {
      return reader_.Error("bone " + Quote(bone_name) + " expects " + std::to_string(expected) +
                           " values, got " + std::to_string(fields.size() - 1));
    }
    double* row = amc_.values.data() + static_cast<std::size_t>(frame) * model_.num_values +
                  node.value_offset;
    for (std::size_t i = 0; i < expected; ++i) {
      if (!ParseDouble(fields[i + 1], &row[i])) {
        return reader_.Error("bad number " + Quote(fields[i + 1]) + " for bone " +
                             Quote(bone_name) + " (expected a number)");
      }
      if (node.dofs[i] == Dof::kLength && !warned_length_[it->second]) {
        warned_length_[it->second] = true;
        warnings_->push_back(reader_.file_name() + ":" + std::to_string(reader_.line_number()) +
                             ": bone " + Quote(bone_name) + ": dof 'l' (length change) is ignored");
      }
    }
    if (expected > 0) {
      last_value_ = fields.back();
      last_value_line_ = reader_.line_number();
    }
    return Status::Ok();
  }

  const AsfModel& model_;
  const LineReader& reader_;
  std::vector<std::string>* warnings_;
  std::size_t input_bytes_;
  std::size_t num_nodes_;
  std::int64_t segments_;
  std::int64_t most_samples_;
  std::vector<double> defaults_;  // one frame's row before its lines are read
  AmcData amc_;
  std::vector<AmcFrame> frames_;
  // Per frame and node: listed in that frame (frames x nodes bytes, within
  // the sample cap); also catches a bone given twice.
  std::vector<unsigned char> listed_;
  bool in_frames_ = false;
  long long last_frame_number_ = 0;
  bool warned_gap_ = false;
  std::vector<bool> warned_length_;  // per node
  // The last value of the last bone line, to see whether the file ends in it.
  std::string_view last_value_;
  int last_value_line_ = 0;
};

// `input_bytes`: the sizes of the ASF and the AMC together, which bound the
// motion (kMinBytesPerSample).
Result<AmcData> ParseAmc(const AsfModel& model, int num_segments, std::size_t input_bytes,
                         std::string_view text, std::string_view name,
                         std::vector<std::string>* warnings) {
  LineReader reader(text, std::string(name));
  AmcLineParser parser(model, num_segments, input_bytes, reader, warnings);
  std::string_view raw;
  while (reader.Next(&raw)) {
    const std::string_view line = Trim(StripComment(raw, '#'));
    if (line.empty()) continue;
    const Fields fields = SplitFields(line);
    if (fields.empty()) continue;
    MOCAP_RETURN_IF_ERROR(parser.Line(fields));
  }
  return parser.Finish(text, name);
}

}  // namespace

Result<LoadedMotion> ParseAsfAmc(std::string_view asf_text, std::string_view asf_name,
                                 std::string_view amc_text, std::string_view amc_name,
                                 const AsfAmcReadOptions& options) {
  if (options.frame_rate_hz &&
      !(*options.frame_rate_hz > 0.0 && std::isfinite(*options.frame_rate_hz))) {
    return InvalidArgumentError("AMC frame rate must be positive");
  }
  const double frame_rate_hz = options.frame_rate_hz.value_or(kAssumedFrameRateHz);
  AsfParser parser(asf_text, asf_name);
  MOCAP_ASSIGN_OR_RETURN(AsfModel model, parser.Parse());
  MOCAP_ASSIGN_OR_RETURN(Skeleton skeleton, BuildSkeleton(model, asf_name));

  LoadedMotion loaded;
  loaded.format = MotionFormat::kAsfAmc;
  loaded.length_unit = model.length_unit;
  loaded.warnings = std::move(model.warnings);
  const bool skeleton_only = amc_text.empty() && amc_name.empty();
  if (skeleton_only) {
    loaded.angle_unit = model.asf_degrees ? "degrees" : "radians";
    // A rate is set even without frames so that writers need no special
    // case; it is the rate an AMC for this skeleton would get.
    loaded.motion = Motion(std::move(skeleton), 0, frame_rate_hz);
    loaded.motion.set_up_axis(Axis::kY);
    return loaded;
  }

  MOCAP_ASSIGN_OR_RETURN(
      AmcData amc, ParseAmc(model, skeleton.size(), asf_text.size() + amc_text.size(), amc_text,
                            amc_name, &loaded.warnings));
  loaded.angle_unit = amc.degrees ? "degrees" : "radians";
  if (!options.frame_rate_hz) {
    loaded.warnings.push_back(
        "AMC files carry no frame rate; assuming 120 Hz (override with --amc-rate)");
  }
  const double amc_angle_scale = AngleScale(amc.degrees);
  Motion motion(std::move(skeleton), amc.num_frames, frame_rate_hz);
  for (int f = 0; f < amc.num_frames; ++f) {
    const double* row = amc.values.data() + static_cast<std::size_t>(f) * model.num_values;
    for (const Node& node : model.nodes) {
      motion.set_parent_from_segment(
          FrameIndex(f), node.segment,
          NodeTransform(model, node, row + node.value_offset, amc_angle_scale));
    }
  }
  motion.set_up_axis(Axis::kY);
  loaded.motion = std::move(motion);
  return loaded;
}

Result<LoadedMotion> ReadAsf(const std::filesystem::path& asf_path) {
  MOCAP_ASSIGN_OR_RETURN(std::string asf, text::ReadFileBytes(asf_path));
  return ParseAsfAmc(asf, asf_path.string(), {}, {});
}

Result<LoadedMotion> ReadAsfAmc(const std::filesystem::path& asf_path,
                                const std::filesystem::path& amc_path,
                                const AsfAmcReadOptions& options) {
  MOCAP_ASSIGN_OR_RETURN(std::string asf, text::ReadFileBytes(asf_path));
  MOCAP_ASSIGN_OR_RETURN(std::string amc, text::ReadFileBytes(amc_path));
  return ParseAsfAmc(asf, asf_path.string(), amc, amc_path.string(), options);
}

}  // namespace mocap
