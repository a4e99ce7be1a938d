#include "cameras_command.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_output.h"
#include "mocap/calib/rig.h"
#include "mocap/capture/camera_discovery.h"
#include "mocap/capture/v4l2_source.h"
#include "mocap/core/file_io.h"

namespace mocap::apps {
namespace {

struct ListArgs {
  bool json = false;
};

int RunList(const ListArgs& args) {
  auto discovered = capture::DiscoverCameras();
  if (!discovered.ok()) return Fail("mocap cameras list", discovered.status());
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
    PrintJson(json, "mocap cameras");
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

struct RigArgs {
  std::string out;
  std::string only;
  double hfov_deg = 56.0;  // PS3 Eye at the red-dot zoom
  std::string ps3eye_mode = "640x480";
  bool force = false;
};

// The size a V4L2 camera streams at by default (its current format).
Result<std::pair<int, int>> V4l2Size(const capture::DiscoveredCamera& camera) {
  capture::V4l2Options options;
  options.io_method = capture::V4l2IoMethod::kUserPtr;
  capture::V4l2Source source(camera.device, CameraId(camera.id), 0, options);
  MOCAP_RETURN_IF_ERROR(source.Open());
  capture::StreamConfig config;
  config.buffer_count = 1;
  const Status configured = source.Configure(config);
  const capture::FrameFormat format = source.config().format;
  (void)source.Close();
  MOCAP_RETURN_IF_ERROR(configured);
  return std::make_pair(format.width_px, format.height_px);
}

int RunRig(const RigArgs& args) {
  auto fail = [](const std::string& message) {
    std::cerr << "mocap cameras rig: error: " << message << "\n";
    return 1;
  };
  if (Status s = CheckOutputPath(args.out, {.extensions = {".yaml", ".yml"}}, "--out"); !s.ok()) {
    return fail(s.ToString());
  }
  if (std::filesystem::exists(args.out) && !args.force) {
    return fail(args.out + " exists (a calibrated rig?); --force replaces it");
  }
  auto discovered = capture::DiscoverCameras();
  if (!discovered.ok()) return fail(discovered.status().ToString());
  for (const std::string& warning : discovered->warnings) {
    std::cerr << "mocap cameras rig: warning: " << warning << "\n";
  }
  // A PS3 Eye bound to gspca_ov534 shows up twice; keep one entry per port.
  std::map<std::string, std::string> ps3eye_ports;
  for (const auto& camera : discovered->cameras) {
    if (camera.kind == "ps3eye") ps3eye_ports[camera.bus_path] = camera.id;
  }
  const int eye_width = args.ps3eye_mode == "320x240" ? 320 : 640;
  const double tan_half = std::tan(args.hfov_deg * M_PI / 360.0);
  calib::Rig rig;
  for (const auto& camera : discovered->cameras) {
    if (!args.only.empty() && camera.kind != args.only) continue;
    if (args.only.empty() && camera.kind == "v4l2" && !camera.bus_path.empty() &&
        ps3eye_ports.count(camera.bus_path) != 0) {
      std::cerr << "mocap cameras rig: " << camera.id << " is the V4L2 node of "
                << ps3eye_ports[camera.bus_path]
                << "; the PS3 Eye driver is used (--only v4l2 for the other)\n";
      continue;
    }
    int width = eye_width;
    int height = eye_width * 3 / 4;
    if (camera.kind == "v4l2") {
      auto size = V4l2Size(camera);
      if (!size.ok()) {
        std::cerr << "mocap cameras rig: warning: " << camera.id
                  << " left out: " << size.status().ToString() << "\n";
        continue;
      }
      std::tie(width, height) = size.value();
    }
    const double focal_px = 0.5 * width / tan_half;
    calib::RigCamera entry{
        CameraId(camera.id),
        calib::CameraModel(width, height, {focal_px, focal_px, 0.5 * width, 0.5 * height}, {}),
        RigidTransform()};
    rig.cameras.push_back(std::move(entry));
  }
  if (rig.cameras.empty())
    return fail("no cameras found (mocap cameras list shows what is attached)");
  rig.provenance["source"] = "mocap cameras rig";
  rig.provenance["calibrated"] = "no: poses unknown, intrinsics from a " +
                                 fmt::format("{:g}", args.hfov_deg) + " deg field of view";
  if (Status written = calib::WriteRig(rig, args.out); !written.ok())
    return fail(written.ToString());
  std::cout << fmt::format(
      "wrote {} with {} cameras (uncalibrated: capture a wand take and run "
      "mocap calibrate wand)\n",
      args.out, rig.cameras.size());
  for (const auto& camera : rig.cameras) {
    std::cout << fmt::format("  {}  {}x{}\n", camera.id.str(), camera.model.width_px(),
                             camera.model.height_px());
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

  auto rig_args = std::make_shared<RigArgs>();
  CLI::App* rig = cameras->add_subcommand(
      "rig",
      "Write an uncalibrated starter rig file naming every attached camera by its id (image "
      "size from the camera, focal length from --hfov-deg, poses unknown) for a wand "
      "calibration to solve");
  rig->add_option("--out", rig_args->out, "rig file to write (YAML)")->required();
  rig->add_option("--only", rig_args->only, "only cameras of this kind: v4l2 or ps3eye")
      ->check(CLI::IsMember({"v4l2", "ps3eye"}));
  rig->add_option("--hfov-deg", rig_args->hfov_deg, "horizontal field of view of the lenses, deg")
      ->check(CLI::Range(10.0, 170.0))
      ->capture_default_str();
  rig->add_option("--ps3eye-mode", rig_args->ps3eye_mode, "PS3 Eye image size: 640x480 or 320x240")
      ->check(CLI::IsMember({"640x480", "320x240"}))
      ->capture_default_str();
  rig->add_flag("--force", rig_args->force, "replace an existing file");
  rig->callback([rig_args, exit_code] { *exit_code = RunRig(*rig_args); });
}

}  // namespace mocap::apps
