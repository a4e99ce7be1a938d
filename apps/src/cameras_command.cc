#include "cameras_command.h"

#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_output.h"
#include "mocap/calib/rig.h"
#include "mocap/calib/starter_rig.h"
#include "mocap/capture/camera_discovery.h"
#include "mocap/capture/camera_list.h"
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
  if (args.json) {
    PrintJson(capture::CameraListJson(discovered->cameras), "mocap cameras");
  } else {
    std::cout << capture::CameraTable(discovered->cameras);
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

// The attached cameras the starter rig names, with their image sizes.
std::vector<calib::StarterCamera> StarterCameras(const RigArgs& args,
                                                 const capture::DiscoveryResult& discovered) {
  const int eye_width = args.ps3eye_mode == "320x240" ? 320 : 640;
  std::vector<calib::StarterCamera> cameras;
  for (const auto& camera : discovered.cameras) {
    if (!args.only.empty() && camera.kind != args.only) continue;
    if (const std::string twin = capture::Ps3EyeOnSamePort(discovered.cameras, camera);
        args.only.empty() && !twin.empty()) {
      std::cerr << "mocap cameras rig: " << camera.id << " is the V4L2 node of " << twin
                << "; the PS3 Eye driver is used (--only v4l2 for the other)\n";
      continue;
    }
    calib::StarterCamera entry{CameraId(camera.id), eye_width, eye_width * 3 / 4};
    if (camera.kind == "v4l2") {
      auto format = capture::V4l2DefaultFormat(camera);
      if (!format.ok()) {
        std::cerr << "mocap cameras rig: warning: " << camera.id
                  << " left out: " << format.status().ToString() << "\n";
        continue;
      }
      entry.width_px = format->width_px;
      entry.height_px = format->height_px;
    }
    cameras.push_back(std::move(entry));
  }
  return cameras;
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
  const calib::Rig rig =
      calib::MakeStarterRig(StarterCameras(args, *discovered), args.hfov_deg, "mocap cameras rig");
  if (rig.cameras.empty())
    return fail("no cameras found (mocap cameras list shows what is attached)");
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
