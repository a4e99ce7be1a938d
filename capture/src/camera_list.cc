#include "mocap/capture/camera_list.h"

#include <fmt/format.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "mocap/capture/v4l2_source.h"

namespace mocap::capture {

std::string CameraTable(const std::vector<DiscoveredCamera>& cameras) {
  if (cameras.empty()) return "no cameras found\n";
  std::size_t id_width = 2, kind_width = 4, device_width = 6;
  for (const DiscoveredCamera& camera : cameras) {
    id_width = std::max(id_width, camera.id.size());
    kind_width = std::max(kind_width, camera.kind.size());
    device_width = std::max(device_width, camera.device.size());
  }
  std::string table = fmt::format("{:<{}}  {:<{}}  {:<{}}  {}\n", "id", id_width, "kind",
                                  kind_width, "device", device_width, "name");
  for (const DiscoveredCamera& camera : cameras) {
    table += fmt::format("{:<{}}  {:<{}}  {:<{}}  {}\n", camera.id, id_width, camera.kind,
                         kind_width, camera.device, device_width, camera.name);
  }
  return table;
}

nlohmann::json CameraListJson(const std::vector<DiscoveredCamera>& cameras) {
  nlohmann::json json = nlohmann::json::array();
  for (const DiscoveredCamera& camera : cameras) {
    json.push_back({{"id", camera.id},
                    {"kind", camera.kind},
                    {"device", camera.device},
                    {"name", camera.name},
                    {"bus_path", camera.bus_path},
                    {"serial", camera.serial}});
  }
  return json;
}

std::string Ps3EyeOnSamePort(const std::vector<DiscoveredCamera>& cameras,
                             const DiscoveredCamera& camera) {
  if (camera.kind != "v4l2" || camera.bus_path.empty()) return "";
  std::string twin;  // the last one, should a port list two
  for (const DiscoveredCamera& other : cameras) {
    if (other.kind == "ps3eye" && other.bus_path == camera.bus_path) twin = other.id;
  }
  return twin;
}

Result<FrameFormat> V4l2DefaultFormat(const DiscoveredCamera& camera) {
  V4l2Options options;
  options.io_method = V4l2IoMethod::kUserPtr;
  V4l2Source source(camera.device, CameraId(camera.id), 0, options);
  MOCAP_RETURN_IF_ERROR(source.Open());
  StreamConfig config;
  config.buffer_count = 1;
  const Status configured = source.Configure(config);
  const FrameFormat format = source.config().format;
  (void)source.Close();
  MOCAP_RETURN_IF_ERROR(configured);
  return format;
}

}  // namespace mocap::capture
