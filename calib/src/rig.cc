#include "mocap/calib/rig.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <ctime>
#include <fstream>
#include <set>
#include <sstream>

#include "mocap/core/file_io.h"
#include "mocap/core/safe_text.h"

namespace mocap::calib {
namespace {

// yaml-cpp reports marks 0-based.
Status YamlError(std::string_view file, const YAML::Mark& mark, const std::string& what) {
  return ParseError(file, mark.line >= 0 ? mark.line + 1 : 0, what);
}

class RigReader {
 public:
  explicit RigReader(std::string_view file) : file_(file) {}

  Result<double> Number(const YAML::Node& parent, const char* key, const std::string& where) {
    const YAML::Node node = parent[key];
    if (!node) return YamlError(file_, parent.Mark(), where + ": missing '" + key + "'");
    try {
      const double v = node.as<double>();
      if (!std::isfinite(v))
        return YamlError(file_, node.Mark(), where + ": '" + key + "' is not finite");
      return v;
    } catch (const YAML::Exception&) {
      return YamlError(file_, node.Mark(), where + ": '" + key + "' must be a number");
    }
  }

  Result<std::vector<double>> Numbers(const YAML::Node& parent, const char* key, std::size_t n,
                                      const std::string& where) {
    const YAML::Node node = parent[key];
    if (!node || !node.IsSequence() || node.size() != n) {
      return YamlError(
          file_, node ? node.Mark() : parent.Mark(),
          where + ": '" + key + "' must be a list of " + std::to_string(n) + " numbers");
    }
    std::vector<double> out;
    for (const YAML::Node& item : node) {
      try {
        out.push_back(item.as<double>());
      } catch (const YAML::Exception&) {
        return YamlError(file_, item.Mark(), where + ": '" + key + "' must hold numbers");
      }
      if (!std::isfinite(out.back())) {
        return YamlError(file_, item.Mark(), where + ": '" + key + "' holds a non-finite value");
      }
    }
    return out;
  }

  Result<RigCamera> Camera(const YAML::Node& node, int index) {
    std::string where = "camera " + std::to_string(index);
    if (!node.IsMap()) return YamlError(file_, node.Mark(), where + ": expected a mapping");
    RigCamera camera;
    if (!node["id"]) return YamlError(file_, node.Mark(), where + ": missing 'id'");
    camera.id = CameraId(node["id"].as<std::string>());
    where = "camera '" + camera.id.str() + "'";
    const std::string model = node["model"] ? node["model"].as<std::string>() : "";
    if (model != "pinhole-opencv") {
      return YamlError(file_, node["model"] ? node["model"].Mark() : node.Mark(),
                       where + ": model must be 'pinhole-opencv', got '" + model + "'");
    }
    MOCAP_ASSIGN_OR_RETURN(std::vector<double> size, Numbers(node, "image_size_px", 2, where));
    const YAML::Node k = node["intrinsics"];
    if (!k) return YamlError(file_, node.Mark(), where + ": missing 'intrinsics'");
    PinholeIntrinsics intrinsics;
    MOCAP_ASSIGN_OR_RETURN(intrinsics.fx_px, Number(k, "fx_px", where));
    MOCAP_ASSIGN_OR_RETURN(intrinsics.fy_px, Number(k, "fy_px", where));
    MOCAP_ASSIGN_OR_RETURN(intrinsics.cx_px, Number(k, "cx_px", where));
    MOCAP_ASSIGN_OR_RETURN(intrinsics.cy_px, Number(k, "cy_px", where));
    Distortion d;
    if (const YAML::Node dn = node["distortion"]) {
      double* fields[] = {&d.k1, &d.k2, &d.p1, &d.p2, &d.k3, &d.k4, &d.k5, &d.k6};
      const char* names[] = {"k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"};
      for (int i = 0; i < 8; ++i) {
        if (!dn[names[i]]) continue;  // absent coefficients are 0
        MOCAP_ASSIGN_OR_RETURN(*fields[i], Number(dn, names[i], where));
      }
    }
    if (size[0] < 1 || size[1] < 1 || size[0] != std::floor(size[0]) ||
        size[1] != std::floor(size[1]) || size[0] > 1e6 || size[1] > 1e6) {
      return YamlError(file_, node["image_size_px"].Mark(),
                       where + ": image_size_px must be two positive integers");
    }
    camera.model = CameraModel(static_cast<int>(size[0]), static_cast<int>(size[1]), intrinsics, d);
    const Status valid = camera.model.Validate();
    if (!valid.ok()) return YamlError(file_, node.Mark(), where + ": " + valid.message());
    const YAML::Node pose = node["cam_from_world"];
    if (!pose) return YamlError(file_, node.Mark(), where + ": missing 'cam_from_world'");
    MOCAP_ASSIGN_OR_RETURN(std::vector<double> q, Numbers(pose, "rotation_wxyz", 4, where));
    MOCAP_ASSIGN_OR_RETURN(std::vector<double> t, Numbers(pose, "translation_m", 3, where));
    const Eigen::Quaterniond rotation(q[0], q[1], q[2], q[3]);
    if (std::abs(rotation.norm() - 1.0) > 1e-6) {
      return YamlError(file_, pose.Mark(), where + ": rotation_wxyz is not a unit quaternion");
    }
    camera.cam_from_world = RigidTransform(rotation, Eigen::Vector3d(t[0], t[1], t[2]));
    return camera;
  }

  Result<Rig> Parse(std::string_view text) {
    YAML::Node root;
    try {
      root = YAML::Load(std::string(text));
    } catch (const YAML::ParserException& e) {
      return YamlError(file_, e.mark, "invalid YAML: " + e.msg);
    }
    if (!root.IsMap()) return ParseError(file_, 0, "expected a YAML mapping (a mocap rig file)");
    try {
      if (!root["format"] || root["format"].as<std::string>() != "mocap-rig") {
        return ParseError(file_, 0, "not a mocap rig file (expected 'format: mocap-rig')");
      }
      const int version = root["version"] ? root["version"].as<int>() : -1;
      if (version != kRigFileVersion) {
        return YamlError(file_, root["version"] ? root["version"].Mark() : root.Mark(),
                         "rig file version " + std::to_string(version) + ", this build reads " +
                             std::to_string(kRigFileVersion));
      }
      Rig rig;
      if (const YAML::Node world = root["world"]) {
        const std::string up = world["up_axis"] ? world["up_axis"].as<std::string>() : "Z";
        if (up == "X") {
          rig.up_axis = Axis::kX;
        } else if (up == "Y") {
          rig.up_axis = Axis::kY;
        } else if (up == "Z") {
          rig.up_axis = Axis::kZ;
        } else {
          return YamlError(file_, world.Mark(), "world.up_axis must be X, Y or Z");
        }
      }
      if (const YAML::Node p = root["provenance"]) {
        for (const auto& kv : p)
          rig.provenance[kv.first.as<std::string>()] = kv.second.as<std::string>();
      }
      if (const YAML::Node q = root["quality"]) {
        for (const auto& kv : q) {
          MOCAP_ASSIGN_OR_RETURN(rig.quality[kv.first.as<std::string>()],
                                 Number(q, kv.first.as<std::string>().c_str(), "quality"));
        }
      }
      const YAML::Node cameras = root["cameras"];
      if (!cameras || !cameras.IsSequence() || cameras.size() == 0) {
        return YamlError(file_, root.Mark(), "'cameras' must be a non-empty list");
      }
      int index = 0;
      for (const YAML::Node& c : cameras) {
        MOCAP_ASSIGN_OR_RETURN(RigCamera camera, Camera(c, index++));
        rig.cameras.push_back(std::move(camera));
      }
      const Status valid = ValidateRig(rig);
      if (!valid.ok()) return ParseError(file_, 0, valid.message());
      return rig;
    } catch (const YAML::Exception& e) {
      return YamlError(file_, e.mark, e.msg);
    }
  }

 private:
  std::string file_;
};

}  // namespace

const RigCamera* Rig::Find(const CameraId& id) const {
  for (const RigCamera& c : cameras) {
    if (c.id == id) return &c;
  }
  return nullptr;
}

Status ValidateRig(const Rig& rig) {
  std::set<std::string> ids;
  for (const RigCamera& c : rig.cameras) {
    if (c.id.empty()) return InvalidArgumentError("a camera has an empty id");
    // Ids are bus paths and serials: no control characters, which YAML
    // writes as escapes that do not read back as the same bytes next to
    // bytes that are not UTF-8, and which terminals act on. (Latin-1 ids
    // stay allowed: they round-trip.)
    if (EscapeControlBytes(c.id.str()) != c.id.str()) {
      return InvalidArgumentError("camera id '" + ToValidUtf8(EscapeControlBytes(c.id.str())) +
                                  "' holds control characters");
    }
    if (!ids.insert(c.id.str()).second) {
      return InvalidArgumentError("camera id '" + c.id.str() + "' appears twice");
    }
    const Status valid = c.model.Validate();
    if (!valid.ok()) return valid.WithContext("camera '" + c.id.str() + "'");
  }
  return Status::Ok();
}

Result<Rig> ParseRig(std::string_view text, std::string_view file_name) {
  return RigReader(file_name).Parse(text);
}

Result<Rig> ReadRig(const std::filesystem::path& path) {
  MOCAP_ASSIGN_OR_RETURN(const std::string text, ReadInputFile(path, "rig file"));
  return ParseRig(text, path.string());
}

Result<std::string> FormatRig(const Rig& rig) {
  MOCAP_RETURN_IF_ERROR(ValidateRig(rig));
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::Comment(
      "mocap rig file. Units: metres, pixels. Pixel (0,0) is the centre of the top-left pixel.\n"
      "cam_from_world maps world points into the camera frame (x right, y down, z forward):\n"
      "x_in_cam = R(rotation_wxyz) * x_in_world + translation_m. Distortion: OpenCV's model.");
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "mocap-rig";
  out << YAML::Key << "version" << YAML::Value << kRigFileVersion;
  out << YAML::Key << "world" << YAML::Value << YAML::BeginMap << YAML::Key << "up_axis"
      << YAML::Value << std::string(AxisName(rig.up_axis)) << YAML::EndMap;
  if (!rig.provenance.empty()) {
    out << YAML::Key << "provenance" << YAML::Value << YAML::BeginMap;
    for (const auto& [k, v] : rig.provenance) out << YAML::Key << k << YAML::Value << v;
    out << YAML::EndMap;
  }
  if (!rig.quality.empty()) {
    out << YAML::Key << "quality" << YAML::Value << YAML::BeginMap;
    for (const auto& [k, v] : rig.quality) out << YAML::Key << k << YAML::Value << v;
    out << YAML::EndMap;
  }
  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const RigCamera& c : rig.cameras) {
    const PinholeIntrinsics& k = c.model.intrinsics();
    const Distortion& d = c.model.distortion();
    const Eigen::Quaterniond& q = c.cam_from_world.rotation();
    const Eigen::Vector3d& t = c.cam_from_world.translation_m();
    out << YAML::BeginMap;
    out << YAML::Key << "id" << YAML::Value << c.id.str();
    out << YAML::Key << "model" << YAML::Value << "pinhole-opencv";
    out << YAML::Key << "image_size_px" << YAML::Value << YAML::Flow << YAML::BeginSeq
        << c.model.width_px() << c.model.height_px() << YAML::EndSeq;
    out << YAML::Key << "intrinsics" << YAML::Value << YAML::BeginMap << YAML::Key << "fx_px"
        << YAML::Value << k.fx_px << YAML::Key << "fy_px" << YAML::Value << k.fy_px << YAML::Key
        << "cx_px" << YAML::Value << k.cx_px << YAML::Key << "cy_px" << YAML::Value << k.cy_px
        << YAML::EndMap;
    out << YAML::Key << "distortion" << YAML::Value << YAML::BeginMap;
    const double values[] = {d.k1, d.k2, d.p1, d.p2, d.k3, d.k4, d.k5, d.k6};
    const char* names[] = {"k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"};
    for (int i = 0; i < 8; ++i) out << YAML::Key << names[i] << YAML::Value << values[i];
    out << YAML::EndMap;
    out << YAML::Key << "cam_from_world" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "rotation_wxyz" << YAML::Value << YAML::Flow << YAML::BeginSeq << q.w()
        << q.x() << q.y() << q.z() << YAML::EndSeq;
    out << YAML::Key << "translation_m" << YAML::Value << YAML::Flow << YAML::BeginSeq << t.x()
        << t.y() << t.z() << YAML::EndSeq;
    out << YAML::EndMap;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  if (!out.good()) return InternalError("rig YAML emitter: " + out.GetLastError());
  return std::string(out.c_str()) + "\n";
}

Status WriteRig(const Rig& rig, const std::filesystem::path& path) {
  MOCAP_ASSIGN_OR_RETURN(std::string text, FormatRig(rig));
  return WriteFileAtomically(path, text);
}

std::string ProvenanceTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return buffer;
}

}  // namespace mocap::calib
