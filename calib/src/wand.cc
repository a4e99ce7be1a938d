#include "mocap/calib/wand.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>

#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

#include "mocap/core/file_io.h"

namespace mocap::calib {
namespace {

// Which field a validation error is about, so a parser can point at its line.
enum class Field { kName, kPositions, kDiameter };

struct Problem {
  Field field = Field::kPositions;
  std::string message;
};

// Neighbouring spacing ratios of the two orientations must differ by this
// factor somewhere (10%), or the ends cannot be told apart.
constexpr double kMinOrientationRatio = 1.1;
// L-frame markers: least distance from the line through the others, and the
// least change of some pairwise distance under any relabelling.
constexpr double kMinLFrameOffLine_m = 0.005;
constexpr double kMinDistanceDifference_m = 0.005;
constexpr std::size_t kMaxMarkers = 16;

std::string Mm(double metres) {
  // Shortest form that reads back the same, of the value rounded to a
  // nanometre (metres to millimetres is not exact in binary).
  const double mm = std::round(metres * 1e9) / 1e6;
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), mm == 0.0 ? 0.0 : mm);
  return std::string(buffer, result.ptr);
}

std::optional<Problem> CheckName(const std::string& name) {
  if (name.empty()) return Problem{Field::kName, "name is empty"};
  for (const char c : name) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      return Problem{Field::kName, "name holds a control character"};
    }
  }
  return std::nullopt;
}

std::optional<Problem> CheckDiameter(double diameter_m) {
  if (!(diameter_m > 0.0 && diameter_m < 0.2)) {  // also refuses NaN
    return Problem{Field::kDiameter,
                   "marker diameter must be in (0, 200) mm, got " + Mm(diameter_m) + " mm"};
  }
  return std::nullopt;
}

std::optional<Problem> CheckWand(const WandGeometry& wand) {
  if (auto p = CheckName(wand.name)) return p;
  const std::vector<double>& x = wand.marker_positions_m;
  if (x.size() < 3) {
    return Problem{Field::kPositions,
                   "a wand needs at least 3 markers, got " + std::to_string(x.size())};
  }
  if (x.size() > kMaxMarkers) {
    return Problem{Field::kPositions, "a wand has at most " + std::to_string(kMaxMarkers) +
                                          " markers, got " + std::to_string(x.size())};
  }
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) {
      return Problem{Field::kPositions, "marker " + std::to_string(i) + " position is not finite"};
    }
  }
  if (x[0] != 0.0) {
    return Problem{Field::kPositions,
                   "the first marker position must be 0, got " + Mm(x[0]) + " mm"};
  }
  if (auto p = CheckDiameter(wand.marker_diameter_m)) return p;
  for (std::size_t i = 1; i < x.size(); ++i) {
    if (!(x[i] > x[i - 1])) {
      return Problem{Field::kPositions, "marker positions must be strictly increasing: marker " +
                                            std::to_string(i) + " at " + Mm(x[i]) +
                                            " mm is not beyond " + Mm(x[i - 1]) + " mm"};
    }
    if (x[i] - x[i - 1] < wand.marker_diameter_m) {
      return Problem{Field::kPositions, "markers " + std::to_string(i - 1) + " and " +
                                            std::to_string(i) + " are closer (" +
                                            Mm(x[i] - x[i - 1]) + " mm) than a marker diameter"};
    }
  }
  // Spacing ratios read from either end: the wand reversed has ratio i equal
  // to 1 / ratio (n-3-i). Some pair must differ by >= 10%.
  std::vector<double> log_ratio;
  for (std::size_t i = 2; i < x.size(); ++i) {
    log_ratio.push_back(std::log((x[i] - x[i - 1]) / (x[i - 1] - x[i - 2])));
  }
  double worst = 0.0;
  for (std::size_t i = 0; i < log_ratio.size(); ++i) {
    worst = std::max(worst, std::abs(log_ratio[i] + log_ratio[log_ratio.size() - 1 - i]));
  }
  if (worst < std::log(kMinOrientationRatio)) {
    return Problem{Field::kPositions,
                   "the spacings read the same from both ends (spacing ratios differ by " +
                       std::to_string(static_cast<int>(std::round((std::exp(worst) - 1.0) * 100))) +
                       "%, need at least 10%), so the wand's ends cannot be told apart"};
  }
  return std::nullopt;
}

// Tries to extend the relabelling `image` (markers 0..i-1 assigned) so that
// every pairwise distance is kept within the tolerance; true once a complete
// relabelling other than the identity is found. Pruned on the distances to the
// markers assigned so far, so shapes without symmetry fail fast.
bool ExtendRelabelling(const Eigen::MatrixXd& d, double tolerance_m, int i, std::vector<int>& image,
                       std::vector<bool>& used) {
  const int n = static_cast<int>(d.rows());
  if (i == n) {
    for (int k = 0; k < n; ++k) {
      if (image[static_cast<std::size_t>(k)] != k) return true;
    }
    return false;
  }
  for (int c = 0; c < n; ++c) {
    if (used[static_cast<std::size_t>(c)]) continue;
    bool fits = true;
    for (int k = 0; k < i && fits; ++k) {
      fits = std::abs(d(i, k) - d(c, image[static_cast<std::size_t>(k)])) < tolerance_m;
    }
    if (!fits) continue;
    image[static_cast<std::size_t>(i)] = c;
    used[static_cast<std::size_t>(c)] = true;
    if (ExtendRelabelling(d, tolerance_m, i + 1, image, used)) return true;
    used[static_cast<std::size_t>(c)] = false;
  }
  return false;
}

// Whether some relabelling other than the identity keeps every pairwise
// distance within `tolerance_m`: then two markers cannot be told apart by
// distances. Sets *a and *b to a marker and the one it is confused with.
bool HasSymmetry(const std::vector<Eigen::Vector3d>& p, double tolerance_m, int* a, int* b) {
  const int n = static_cast<int>(p.size());
  Eigen::MatrixXd d(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      d(i, j) = (p[static_cast<std::size_t>(i)] - p[static_cast<std::size_t>(j)]).norm();
    }
  }
  std::vector<int> image(static_cast<std::size_t>(n), -1);
  std::vector<bool> used(static_cast<std::size_t>(n), false);
  if (!ExtendRelabelling(d, tolerance_m, 0, image, used)) return false;
  for (int k = 0; k < n; ++k) {
    if (image[static_cast<std::size_t>(k)] != k) {
      *a = std::min(k, image[static_cast<std::size_t>(k)]);
      *b = std::max(k, image[static_cast<std::size_t>(k)]);
      break;
    }
  }
  return true;
}

std::optional<Problem> CheckLFrame(const LFrameGeometry& lframe) {
  if (auto p = CheckName(lframe.name)) return p;
  const std::vector<Eigen::Vector3d>& p = lframe.markers_m;
  if (p.size() < 3) {
    return Problem{Field::kPositions,
                   "an L-frame needs at least 3 markers, got " + std::to_string(p.size())};
  }
  if (p.size() > kMaxMarkers) {
    return Problem{Field::kPositions, "an L-frame has at most " + std::to_string(kMaxMarkers) +
                                          " markers, got " + std::to_string(p.size())};
  }
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!p[i].allFinite()) {
      return Problem{Field::kPositions, "marker " + std::to_string(i) + " is not finite"};
    }
  }
  if (auto problem = CheckDiameter(lframe.marker_diameter_m)) return problem;
  std::size_t far_a = 0;
  std::size_t far_b = 1;
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      const double d = (p[i] - p[j]).norm();
      if (d < lframe.marker_diameter_m) {
        return Problem{Field::kPositions, "markers " + std::to_string(j) + " and " +
                                              std::to_string(i) + " are closer (" + Mm(d) +
                                              " mm) than a marker diameter"};
      }
      if (d > (p[far_a] - p[far_b]).norm()) {
        far_a = j;
        far_b = i;
      }
    }
  }
  // Not collinear: some marker well off the line through the farthest pair.
  const Eigen::Vector3d axis = (p[far_b] - p[far_a]).normalized();
  double off_line_m = 0.0;
  for (const Eigen::Vector3d& q : p) {
    off_line_m = std::max(off_line_m, (q - p[far_a]).cross(axis).norm());
  }
  if (off_line_m < kMinLFrameOffLine_m) {
    return Problem{Field::kPositions, "the markers are collinear (all within " + Mm(off_line_m) +
                                          " mm of one line), so they define no floor plane"};
  }
  int a = 0;
  int b = 0;
  if (HasSymmetry(p, kMinDistanceDifference_m, &a, &b)) {
    return Problem{Field::kPositions,
                   "markers " + std::to_string(a) + " and " + std::to_string(b) +
                       " cannot be told apart: swapping labels keeps every pairwise distance "
                       "within 5 mm (make the arms' marker distances unequal)"};
  }
  return std::nullopt;
}

Status ToStatus(const std::optional<Problem>& problem, std::string_view what) {
  if (!problem) return Status::Ok();
  return InvalidArgumentError(std::string(what) + ": " + problem->message);
}

// yaml-cpp reports marks 0-based.
Status YamlError(std::string_view file, const YAML::Mark& mark, const std::string& what) {
  return ParseError(file, mark.line >= 0 ? mark.line + 1 : 0, what);
}

// Reads the keys both prop files share and checks every key is known.
class PropReader {
 public:
  PropReader(std::string_view file, std::string_view kind) : file_(file), kind_(kind) {}

  Result<YAML::Node> Root(std::string_view text, const std::vector<std::string>& keys) {
    YAML::Node root;
    try {
      root = YAML::Load(std::string(text));
    } catch (const YAML::ParserException& e) {
      return YamlError(file_, e.mark, "invalid YAML: " + e.msg);
    }
    if (!root.IsMap())
      return ParseError(file_, 0, "expected a YAML mapping (a mocap " + kind_ + " file)");
    const YAML::Node version = root["version"];
    if (!version) return YamlError(file_, root.Mark(), "missing 'version'");
    int v = -1;
    try {
      v = version.as<int>();
    } catch (const YAML::Exception&) {
      return YamlError(file_, version.Mark(), "'version' must be an integer");
    }
    if (v != kPropFileVersion) {
      return YamlError(file_, version.Mark(),
                       kind_ + " file version " + std::to_string(v) + ", this build reads " +
                           std::to_string(kPropFileVersion));
    }
    for (const auto& kv : root) {
      const std::string key = kv.first.Scalar();
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
        std::string known;
        for (const std::string& k : keys) known += (known.empty() ? "" : ", ") + k;
        return YamlError(
            file_, kv.first.Mark(),
            "unknown key '" + key + "' in a " + kind_ + " file (expected " + known + ")");
      }
    }
    const YAML::Node units = root["units"];
    if (!units) return YamlError(file_, root.Mark(), "missing 'units' (must be 'mm')");
    if (!units.IsScalar() || units.Scalar() != "mm") {
      return YamlError(
          file_, units.Mark(),
          "units must be 'mm', got '" + (units.IsScalar() ? units.Scalar() : "?") + "'");
    }
    return root;
  }

  Result<std::string> Name(const YAML::Node& root, const std::string& fallback) {
    const YAML::Node node = root["name"];
    if (!node) return fallback;
    if (!node.IsScalar()) return YamlError(file_, node.Mark(), "'name' must be text");
    return node.Scalar();
  }

  Result<double> Number(const YAML::Node& node, const std::string& what) {
    if (!node.IsScalar()) return YamlError(file_, node.Mark(), what + " must be a number");
    double v = 0.0;
    try {
      v = node.as<double>();
    } catch (const YAML::Exception&) {
      return YamlError(file_, node.Mark(), what + " must be a number, got '" + node.Scalar() + "'");
    }
    if (!std::isfinite(v)) return YamlError(file_, node.Mark(), what + " is not finite");
    return v;
  }

  // Optional diameter in mm, default 14.
  Result<double> DiameterM(const YAML::Node& root) {
    const YAML::Node node = root["marker_diameter_mm"];
    if (!node) return 0.014;
    MOCAP_ASSIGN_OR_RETURN(const double mm, Number(node, "'marker_diameter_mm'"));
    return mm / 1000.0;
  }

  // A validation problem located at the key it is about.
  Status Located(const std::optional<Problem>& problem, const YAML::Node& root,
                 const char* positions_key) {
    if (!problem) return Status::Ok();
    const char* key = problem->field == Field::kName       ? "name"
                      : problem->field == Field::kDiameter ? "marker_diameter_mm"
                                                           : positions_key;
    const YAML::Node node = root[key];
    return YamlError(file_, node ? node.Mark() : root.Mark(), problem->message);
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_;
  std::string kind_;
};

Result<std::string> ReadText(const std::filesystem::path& path, std::string_view kind) {
  return ReadInputFile(path, std::string(kind) + " file");
}

std::string QuotedName(const std::string& name) {
  YAML::Emitter out;
  out << name;
  return out.c_str();
}

}  // namespace

Status ValidateWandGeometry(const WandGeometry& wand) { return ToStatus(CheckWand(wand), "wand"); }

Result<WandGeometry> ParseWandGeometry(std::string_view text, std::string_view file_name) {
  PropReader reader(file_name, "wand");
  try {
    MOCAP_ASSIGN_OR_RETURN(const YAML::Node root,
                           reader.Root(text, {"version", "name", "units", "marker_positions_mm",
                                              "marker_diameter_mm"}));
    WandGeometry wand;
    MOCAP_ASSIGN_OR_RETURN(wand.name, reader.Name(root, "wand"));
    const YAML::Node positions = root["marker_positions_mm"];
    if (!positions) return YamlError(reader.file(), root.Mark(), "missing 'marker_positions_mm'");
    if (!positions.IsSequence()) {
      return YamlError(reader.file(), positions.Mark(),
                       "'marker_positions_mm' must be a list of numbers");
    }
    for (const YAML::Node& item : positions) {
      MOCAP_ASSIGN_OR_RETURN(const double mm, reader.Number(item, "a marker position"));
      wand.marker_positions_m.push_back(mm / 1000.0);
    }
    MOCAP_ASSIGN_OR_RETURN(wand.marker_diameter_m, reader.DiameterM(root));
    MOCAP_RETURN_IF_ERROR(reader.Located(CheckWand(wand), root, "marker_positions_mm"));
    return wand;
  } catch (const YAML::Exception& e) {
    return YamlError(file_name, e.mark, e.msg);
  }
}

Result<WandGeometry> ReadWandGeometry(const std::filesystem::path& path) {
  MOCAP_ASSIGN_OR_RETURN(const std::string text, ReadText(path, "wand"));
  return ParseWandGeometry(text, path.string());
}

std::string FormatWandGeometry(const WandGeometry& wand) {
  std::string positions;
  for (const double x : wand.marker_positions_m)
    positions += (positions.empty() ? "" : ", ") + Mm(x);
  return "# mocap wand: marker centres along the wand axis, millimetres\n"
         "version: " +
         std::to_string(kPropFileVersion) + "\n" + "name: " + QuotedName(wand.name) + "\n" +
         "units: mm\n"
         "marker_positions_mm: [" +
         positions + "]\n" + "marker_diameter_mm: " + Mm(wand.marker_diameter_m) + "\n";
}

Status WriteWandGeometry(const WandGeometry& wand, const std::filesystem::path& path) {
  MOCAP_RETURN_IF_ERROR(ValidateWandGeometry(wand).WithContext(path.string()));
  return WriteFileAtomically(path, FormatWandGeometry(wand));
}

Status ValidateLFrameGeometry(const LFrameGeometry& lframe) {
  return ToStatus(CheckLFrame(lframe), "L-frame");
}

Result<LFrameGeometry> ParseLFrameGeometry(std::string_view text, std::string_view file_name) {
  PropReader reader(file_name, "L-frame");
  try {
    MOCAP_ASSIGN_OR_RETURN(
        const YAML::Node root,
        reader.Root(text, {"version", "name", "units", "markers_mm", "marker_diameter_mm"}));
    LFrameGeometry lframe;
    MOCAP_ASSIGN_OR_RETURN(lframe.name, reader.Name(root, "lframe"));
    const YAML::Node markers = root["markers_mm"];
    if (!markers) return YamlError(reader.file(), root.Mark(), "missing 'markers_mm'");
    if (!markers.IsSequence()) {
      return YamlError(reader.file(), markers.Mark(),
                       "'markers_mm' must be a list of [x, y, z] marker centres");
    }
    for (const YAML::Node& item : markers) {
      const std::string what = "marker " + std::to_string(lframe.markers_m.size());
      if (!item.IsSequence() || item.size() != 3) {
        return YamlError(reader.file(), item.Mark(), what + " must be [x, y, z] in mm");
      }
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) {
        MOCAP_ASSIGN_OR_RETURN(const double mm,
                               reader.Number(item[static_cast<std::size_t>(k)], what));
        p[k] = mm / 1000.0;
      }
      lframe.markers_m.push_back(p);
    }
    MOCAP_ASSIGN_OR_RETURN(lframe.marker_diameter_m, reader.DiameterM(root));
    MOCAP_RETURN_IF_ERROR(reader.Located(CheckLFrame(lframe), root, "markers_mm"));
    return lframe;
  } catch (const YAML::Exception& e) {
    return YamlError(file_name, e.mark, e.msg);
  }
}

Result<LFrameGeometry> ReadLFrameGeometry(const std::filesystem::path& path) {
  MOCAP_ASSIGN_OR_RETURN(const std::string text, ReadText(path, "L-frame"));
  return ParseLFrameGeometry(text, path.string());
}

std::string FormatLFrameGeometry(const LFrameGeometry& lframe) {
  std::string markers;
  for (const Eigen::Vector3d& p : lframe.markers_m) {
    markers +=
        (markers.empty() ? "[" : ", [") + Mm(p.x()) + ", " + Mm(p.y()) + ", " + Mm(p.z()) + "]";
  }
  return "# mocap L-frame: marker centres, millimetres; x long arm, y short arm, z up\n"
         "version: " +
         std::to_string(kPropFileVersion) + "\n" + "name: " + QuotedName(lframe.name) + "\n" +
         "units: mm\n"
         "markers_mm: [" +
         markers + "]\n" + "marker_diameter_mm: " + Mm(lframe.marker_diameter_m) + "\n";
}

Status WriteLFrameGeometry(const LFrameGeometry& lframe, const std::filesystem::path& path) {
  MOCAP_RETURN_IF_ERROR(ValidateLFrameGeometry(lframe).WithContext(path.string()));
  return WriteFileAtomically(path, FormatLFrameGeometry(lframe));
}

}  // namespace mocap::calib
