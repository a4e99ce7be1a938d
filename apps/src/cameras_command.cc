#include "cameras_command.h"

#include <fmt/format.h>

#include <algorithm>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mocap/capture/camera_discovery.h"

namespace mocap::apps {
namespace {

struct ListArgs {
  bool json = false;
};

int RunList(const ListArgs& args) {
  auto discovered = capture::DiscoverCameras();
  if (!discovered.ok()) {
    std::cerr << "mocap cameras list: error: " << discovered.status().ToString() << "\n";
    return 1;
  }
  // Warnings go to stderr so that --json output stays machine-readable.
  for (const std::string& warning : discovered->warnings) {
    std::cerr << "mocap cameras list: warning: " << warning << "\n";
  }
  const std::vector<capture::DiscoveredCamera>& cameras = discovered->cameras;
  if (args.json) {
    nlohmann::json json = nlohmann::json::array();
    for (const auto& camera : cameras) {
      json.push_back({{"id", camera.id},
                      {"kind", camera.kind},
                      {"device", camera.device},
                      {"name", camera.name},
                      {"bus_path", camera.bus_path},
                      {"serial", camera.serial}});
    }
    std::cout << json.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    return 0;
  }
  if (cameras.empty()) {
    std::cout << "no cameras found\n";
    return 0;
  }
  std::size_t id_width = 2, kind_width = 4, device_width = 6;
  for (const auto& camera : cameras) {
    id_width = std::max(id_width, camera.id.size());
    kind_width = std::max(kind_width, camera.kind.size());
    device_width = std::max(device_width, camera.device.size());
  }
  std::cout << fmt::format("{:<{}}  {:<{}}  {:<{}}  {}\n", "id", id_width, "kind", kind_width,
                           "device", device_width, "name");
  for (const auto& camera : cameras) {
    std::cout << fmt::format("{:<{}}  {:<{}}  {:<{}}  {}\n", camera.id, id_width, camera.kind,
                             kind_width, camera.device, device_width, camera.name);
  }
  return 0;
}

}  // namespace

void AddCamerasCommand(CLI::App& app, int* exit_code) {
  CLI::App* cameras = app.add_subcommand("cameras", "Cameras attached to this machine");
  cameras->require_subcommand(1);
  auto args = std::make_shared<ListArgs>();
  CLI::App* list = cameras->add_subcommand(
      "list",
      "List the V4L2 and PS3 Eye cameras with their stable ids (USB serial, else USB port "
      "path), as rig files name them");
  list->add_flag("--json", args->json, "print a JSON array instead of a table");
  list->callback([args, exit_code] { *exit_code = RunList(*args); });
}

}  // namespace mocap::apps
