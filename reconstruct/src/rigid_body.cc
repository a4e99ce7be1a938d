#include "mocap/reconstruct/rigid_body.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <set>

#include "mocap/core/file_io.h"
#include "rigid_body_internal.h"

namespace mocap::reconstruct {
namespace {

constexpr double kMmPerM = 1000.0;
constexpr double kMaxCoordinateMm = 1e5;  // 100 m: anything further is a typo
constexpr double kMinMarkerSpacingM = 0.005;
constexpr int kMinMarkers = 3;
constexpr int kMaxMarkers = 32;
constexpr std::size_t kMaxBodies = 64;

Status YamlError(std::string_view file, const YAML::Mark& mark, const std::string& what) {
  return ParseError(file, mark.line >= 0 ? mark.line + 1 : 0, what);
}

bool IsNameChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-' || c == '.';
}

Status ValidateBodyName(std::string_view name) {
  if (name.empty() || name.size() > 64) {
    return InvalidArgumentError("a rigid body name must have 1 to 64 characters");
  }
  if (name.front() == '-' || name.front() == '.') {
    return InvalidArgumentError(
        fmt::format("rigid body name '{}' must not start with '-' or '.'", name));
  }
  if (!std::all_of(name.begin(), name.end(), IsNameChar)) {
    return InvalidArgumentError(fmt::format(
        "rigid body name '{}': only letters, digits, '_', '-' and '.' are allowed", name));
  }
  return Status::Ok();
}

Status ValidateBody(const RigidBodyDefinition& body) {
  MOCAP_RETURN_IF_ERROR(ValidateBodyName(body.name));
  const int n = static_cast<int>(body.markers_in_body_m.size());
  if (n < kMinMarkers || n > kMaxMarkers) {
    return InvalidArgumentError(fmt::format("rigid body '{}' has {} markers: {} to {} are needed",
                                            body.name, n, kMinMarkers, kMaxMarkers));
  }
  for (int i = 0; i < n; ++i) {
    if (!body.markers_in_body_m[i].allFinite() ||
        body.markers_in_body_m[i].cwiseAbs().maxCoeff() * kMmPerM > kMaxCoordinateMm) {
      return InvalidArgumentError(
          fmt::format("rigid body '{}': marker {} is not a finite position", body.name, i + 1));
    }
    for (int j = 0; j < i; ++j) {
      const double d = (body.markers_in_body_m[i] - body.markers_in_body_m[j]).norm();
      if (d < kMinMarkerSpacingM) {
        return InvalidArgumentError(fmt::format(
            "rigid body '{}': markers {} and {} are {:.1f} mm apart (at least {:.0f} mm: closer "
            "ones merge into one blob)",
            body.name, j + 1, i + 1, d * kMmPerM, kMinMarkerSpacingM * kMmPerM));
      }
    }
  }
  return Status::Ok();
}

Result<Eigen::Vector3d> ParseMarker(const YAML::Node& node, std::string_view file,
                                    const std::string& where) {
  if (!node.IsSequence() || node.size() != 3) {
    return YamlError(file, node.Mark(), where + ": expected [x, y, z] in millimetres");
  }
  Eigen::Vector3d out;
  for (std::size_t k = 0; k < 3; ++k) {
    double v = 0.0;
    if (!node[k].IsScalar() || !YAML::convert<double>::decode(node[k], v) || !std::isfinite(v) ||
        std::abs(v) > kMaxCoordinateMm) {
      return YamlError(file, node[k].Mark(), where + ": coordinates must be numbers (mm)");
    }
    out[static_cast<int>(k)] = v / kMmPerM;
  }
  return out;
}

Result<RigidBodyDefinition> ParseBody(const YAML::Node& node, int index, std::string_view file) {
  std::string where = fmt::format("rigid body {}", index + 1);
  if (!node.IsMap()) return YamlError(file, node.Mark(), where + ": expected a mapping");
  RigidBodyDefinition body;
  const YAML::Node name = node["name"];
  if (!name || !name.IsScalar()) {
    return YamlError(file, node.Mark(), where + ": missing 'name'");
  }
  body.name = name.Scalar();
  if (Status ok = ValidateBodyName(body.name); !ok.ok()) {
    return YamlError(file, name.Mark(), ok.message());
  }
  where = "rigid body '" + body.name + "'";
  const YAML::Node markers = node["markers_mm"];
  if (!markers || !markers.IsSequence()) {
    return YamlError(file, node.Mark(), where + ": missing 'markers_mm' (a list of [x, y, z])");
  }
  for (std::size_t m = 0; m < markers.size(); ++m) {
    MOCAP_ASSIGN_OR_RETURN(
        Eigen::Vector3d marker,
        ParseMarker(markers[m], file, fmt::format("{} marker {}", where, m + 1)));
    body.markers_in_body_m.push_back(marker);
  }
  if (Status ok = ValidateBody(body); !ok.ok()) return YamlError(file, node.Mark(), ok.message());
  return body;
}

Result<RigidBodySet> ParseRoot(const YAML::Node& root, std::string_view file) {
  if (!root.IsMap()) return ParseError(file, 0, "expected a YAML mapping (a rigidbodies file)");
  const YAML::Node list = root["rigid_bodies"];
  if (!list || !list.IsSequence()) {
    return YamlError(file, root.Mark(), "missing 'rigid_bodies' (a list of bodies)");
  }
  if (list.size() > kMaxBodies) {
    return YamlError(
        file, list.Mark(),
        fmt::format("{} rigid bodies: at most {} are tracked", list.size(), kMaxBodies));
  }
  RigidBodySet set;
  for (std::size_t b = 0; b < list.size(); ++b) {
    MOCAP_ASSIGN_OR_RETURN(RigidBodyDefinition body, ParseBody(list[b], static_cast<int>(b), file));
    if (set.Find(body.name) >= 0) {
      return YamlError(file, list[b].Mark(), "rigid body '" + body.name + "' is defined twice");
    }
    set.bodies.push_back(std::move(body));
  }
  return set;
}

std::vector<Eigen::Vector3d> Mirrored(const std::vector<Eigen::Vector3d>& points) {
  std::vector<Eigen::Vector3d> out = points;
  for (Eigen::Vector3d& p : out) p.x() = -p.x();
  return out;
}

}  // namespace

int RigidBodySet::Find(std::string_view name) const {
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    if (bodies[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

Status ValidateRigidBodies(const RigidBodySet& set) {
  if (set.bodies.size() > kMaxBodies) {
    return InvalidArgumentError(
        fmt::format("{} rigid bodies: at most {} are tracked", set.bodies.size(), kMaxBodies));
  }
  std::set<std::string> names;
  for (const RigidBodyDefinition& body : set.bodies) {
    MOCAP_RETURN_IF_ERROR(ValidateBody(body));
    if (!names.insert(body.name).second) {
      return InvalidArgumentError("rigid body '" + body.name + "' is defined twice");
    }
  }
  return Status::Ok();
}

Result<RigidBodySet> ParseRigidBodies(std::string_view text, std::string_view file_name) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    return YamlError(file_name, e.mark, "invalid YAML: " + e.msg);
  }
  try {
    return ParseRoot(root, file_name);
  } catch (const YAML::Exception& e) {
    return YamlError(file_name, e.mark, e.msg);
  }
}

Result<RigidBodySet> ReadRigidBodies(const std::filesystem::path& path) {
  MOCAP_ASSIGN_OR_RETURN(const std::string text, ReadInputFile(path, "rigid-bodies file"));
  return ParseRigidBodies(text, path.string());
}

std::string FormatRigidBodies(const RigidBodySet& set) {
  std::string out = "# mocap rigid bodies: each body's markers in its own frame, millimetres.\n";
  out += set.bodies.empty() ? "rigid_bodies: []\n" : "rigid_bodies:\n";
  for (const RigidBodyDefinition& body : set.bodies) {
    out += "  - name: " + body.name + "\n    markers_mm:\n";
    for (const Eigen::Vector3d& m : body.markers_in_body_m) {
      out += fmt::format("      - [{:.6f}, {:.6f}, {:.6f}]\n", m.x() * kMmPerM, m.y() * kMmPerM,
                         m.z() * kMmPerM);
    }
  }
  return out;
}

Status WriteRigidBodies(const std::filesystem::path& path, const RigidBodySet& set) {
  MOCAP_RETURN_IF_ERROR(ValidateRigidBodies(set));
  const std::string text = FormatRigidBodies(set);
  // What is written must read back (never a file the station then refuses).
  MOCAP_RETURN_IF_ERROR(ParseRigidBodies(text, path.string()).status());
  return WriteFileAtomically(path, text);
}

Result<RigidBodyDefinition> DefineRigidBody(std::string name,
                                            std::span<const Eigen::Vector3d> markers_in_world_m) {
  RigidBodyDefinition body;
  body.name = std::move(name);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& m : markers_in_world_m) centroid += m;
  if (!markers_in_world_m.empty()) centroid /= static_cast<double>(markers_in_world_m.size());
  for (const Eigen::Vector3d& m : markers_in_world_m)
    body.markers_in_body_m.push_back(m - centroid);
  MOCAP_RETURN_IF_ERROR(ValidateBody(body));
  return body;
}

namespace internal {

double FitRms(std::span<const Eigen::Vector3d> from, std::span<const Eigen::Vector3d> to,
              RigidTransform* to_from_from, std::span<const double> weights) {
  const std::size_t n = from.size();
  const auto w = [&](std::size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  double total = 0.0;
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    total += w(i);
    ca += w(i) * from[i];
    cb += w(i) * to[i];
  }
  if (n == 0 || !(total > 0.0)) return 0.0;
  ca /= total;
  cb /= total;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) h += w(i) * (to[i] - cb) * (from[i] - ca).transpose();
  // Kabsch: the proper rotation nearest the weighted cross-covariance.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d r = svd.matrixU() * d * svd.matrixV().transpose();
  const Eigen::Vector3d p = cb - r * ca;
  if (to_from_from != nullptr) *to_from_from = RigidTransform(r, p);
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) sum += (r * from[i] + p - to[i]).squaredNorm();
  return std::sqrt(sum / static_cast<double>(n));
}

// Depth-first over injective maps of `a`'s markers into `b`'s, pruned by
// pairwise distances: a map whose aligned RMS is under `bound` moves no
// marker more than sqrt(n) * bound, so no distance by more than twice that.
class ShapeMatcher {
 public:
  ShapeMatcher(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
               bool skip_identity, double bound)
      : a_(a),
        b_(b),
        skip_identity_(skip_identity),
        slack_(2.0 * std::sqrt(static_cast<double>(a.size())) * bound) {}

  double Best() {
    map_.assign(a_.size(), -1);
    used_.assign(b_.size(), false);
    Search(0);
    return best_;
  }

 private:
  void Search(std::size_t i) {
    if (++nodes_ > 200000) return;  // a budget: bodies of up to 32 markers
    if (i == a_.size()) {
      Evaluate();
      return;
    }
    for (std::size_t j = 0; j < b_.size(); ++j) {
      if (used_[j] || !Consistent(i, j)) continue;
      map_[i] = static_cast<int>(j);
      used_[j] = true;
      Search(i + 1);
      used_[j] = false;
    }
  }
  bool Consistent(std::size_t i, std::size_t j) const {
    for (std::size_t k = 0; k < i; ++k) {
      const double da = (a_[i] - a_[k]).norm();
      const double db = (b_[j] - b_[static_cast<std::size_t>(map_[k])]).norm();
      if (std::abs(da - db) > slack_) return false;
    }
    return true;
  }
  void Evaluate() {
    bool identity = true;
    std::vector<Eigen::Vector3d> to;
    for (std::size_t i = 0; i < a_.size(); ++i) {
      identity = identity && map_[i] == static_cast<int>(i);
      to.push_back(b_[static_cast<std::size_t>(map_[i])]);
    }
    if (identity && skip_identity_) return;
    best_ = std::min(best_, FitRms(a_, to, nullptr));
  }

  const std::vector<Eigen::Vector3d>& a_;
  const std::vector<Eigen::Vector3d>& b_;
  bool skip_identity_;
  double slack_;
  std::vector<int> map_;
  std::vector<bool> used_;
  long nodes_ = 0;
  double best_ = std::numeric_limits<double>::infinity();
};

double ShapeSeparation(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                       bool skip_identity, double bound) {
  if (a.size() > b.size()) return ShapeSeparation(b, a, skip_identity, bound);
  return ShapeMatcher(a, b, skip_identity, bound).Best();
}

}  // namespace internal

namespace {

std::array<double, 3> SortedSides(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c) {
  std::array<double, 3> s{(a - b).norm(), (b - c).norm(), (a - c).norm()};
  std::sort(s.begin(), s.end());
  return s;
}

// A 3-marker body is found by its one triangle: one that another body's
// triangle also fits (as the tracker's search tolerates) is never found.
std::optional<GeometryProblem> TriangleAlike(const RigidBodySet& set, std::size_t i) {
  constexpr double kTriangleToleranceM = 0.008;  // twice the search's distance tolerance
  const auto& a = set.bodies[i].markers_in_body_m;
  const std::array<double, 3> mine = SortedSides(a[0], a[1], a[2]);
  for (std::size_t j = 0; j < set.bodies.size(); ++j) {
    const auto& m = set.bodies[j].markers_in_body_m;
    if (j == i) continue;
    for (std::size_t x = 0; x < m.size(); ++x)
      for (std::size_t y = x + 1; y < m.size(); ++y)
        for (std::size_t z = y + 1; z < m.size(); ++z) {
          const std::array<double, 3> theirs = SortedSides(m[x], m[y], m[z]);
          double worst = 0.0;
          for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(mine[k] - theirs[k]));
          if (worst < kTriangleToleranceM) {
            return GeometryProblem{
                fmt::format("rigid body '{}' has 3 markers, and its triangle matches one of '{}' "
                            "to {:.1f} mm: it is never found by its shape (add a marker)",
                            set.bodies[i].name, set.bodies[j].name, worst * kMmPerM),
                worst};
          }
        }
  }
  return std::nullopt;
}

}  // namespace

std::vector<GeometryProblem> CheckRigidBodyGeometry(const RigidBodySet& set,
                                                    double min_separation_m) {
  std::vector<GeometryProblem> problems;
  for (std::size_t i = 0; i < set.bodies.size(); ++i) {
    if (set.bodies[i].markers_in_body_m.size() != 3) continue;
    if (auto problem = TriangleAlike(set, i)) problems.push_back(std::move(*problem));
  }
  const double mm = kMmPerM;
  for (std::size_t i = 0; i < set.bodies.size(); ++i) {
    const RigidBodyDefinition& a = set.bodies[i];
    const double self =
        internal::ShapeSeparation(a.markers_in_body_m, a.markers_in_body_m, true, min_separation_m);
    if (self < min_separation_m) {
      problems.push_back({fmt::format("rigid body '{}' is symmetric: another marker order fits it "
                                      "to {:.1f} mm RMS, so its orientation is ambiguous",
                                      a.name, self * mm),
                          self});
    }
    for (std::size_t j = i + 1; j < set.bodies.size(); ++j) {
      const RigidBodyDefinition& b = set.bodies[j];
      const double same = internal::ShapeSeparation(a.markers_in_body_m, b.markers_in_body_m, false,
                                                    min_separation_m);
      if (same < min_separation_m) {
        problems.push_back({fmt::format("rigid bodies '{}' and '{}' differ by only {:.1f} mm RMS: "
                                        "they cannot be told apart (move a marker)",
                                        a.name, b.name, same * mm),
                            same});
        continue;
      }
      const double mirror = internal::ShapeSeparation(
          a.markers_in_body_m, Mirrored(b.markers_in_body_m), false, min_separation_m);
      if (mirror < min_separation_m) {
        problems.push_back({fmt::format("rigid body '{}' is the mirror image of '{}' to {:.1f} mm "
                                        "RMS: seen by 3 markers they cannot be told apart",
                                        a.name, b.name, mirror * mm),
                            mirror});
      }
    }
  }
  return problems;
}

}  // namespace mocap::reconstruct
