// `mocap calibrate intrinsics`: one camera's intrinsics from images of a
// chessboard or ChArUco board, written as a one-camera rig file.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "calibrate_command.h"
#include "cli_output.h"
#include "mocap/calib/intrinsic_calibration.h"
#include "mocap/calib/rig.h"
#include "mocap/core/file_io.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

struct IntrinsicsArgs {
  std::vector<std::string> images;
  std::string pattern;
  double square_mm = 0.0;
  std::string camera_id = "camera";
  bool rational = false;
  bool json = false;
  double max_view_rms_px = calib::IntrinsicOptions{}.max_view_rms_px;
  int min_views = calib::IntrinsicOptions{}.min_views;
  std::string out;
};

constexpr std::string_view kCommand = "mocap calibrate intrinsics";

// `*` (any run) and `?` (any one character), the whole name.
bool WildcardMatch(std::string_view pattern, std::string_view name) {
  std::size_t p = 0, n = 0;
  std::size_t star = std::string_view::npos, resume = 0;
  while (n < name.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == name[n])) {
      ++p;
      ++n;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      resume = n;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      n = ++resume;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

bool HasWildcard(std::string_view text) {
  return text.find_first_of("*?") != std::string_view::npos;
}

// The program expands the pattern itself (quoted on the command line, it
// arrives as typed): wildcards in the file name part only; matches sorted. A
// name without wildcards is taken as it is, so a missing file is reported by
// the calibration, naming it.
Result<std::vector<fs::path>> ExpandImages(const std::string& glob) {
  const fs::path pattern(glob);
  const std::string name = pattern.filename().string();
  if (HasWildcard(pattern.parent_path().string())) {
    return InvalidArgumentError("'" + glob + "': wildcards are supported in the file name only");
  }
  if (!HasWildcard(name)) return std::vector<fs::path>{pattern};
  const fs::path dir = pattern.parent_path();
  std::vector<fs::path> matches;
  std::error_code ec;
  for (fs::directory_iterator it(dir.empty() ? fs::path(".") : dir, ec), end; !ec && it != end;
       it.increment(ec)) {
    std::error_code type_ec;
    if (!it->is_regular_file(type_ec)) continue;
    const std::string file = it->path().filename().string();
    if (WildcardMatch(name, file)) matches.push_back(dir / file);
  }
  if (ec)
    return NotFoundError("no files match '" + glob + "' (cannot list its folder: " + ec.message() +
                         ")");
  if (matches.empty()) return NotFoundError("no files match '" + glob + "'");
  std::sort(matches.begin(), matches.end());
  return matches;
}

std::string NowIsoUtc() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

nlohmann::json DistortionJson(const calib::Distortion& d, bool rational) {
  nlohmann::json json = {{"k1", d.k1}, {"k2", d.k2}, {"p1", d.p1}, {"p2", d.p2}, {"k3", d.k3}};
  if (rational) {
    json["k4"] = d.k4;
    json["k5"] = d.k5;
    json["k6"] = d.k6;
  }
  return json;
}

std::string ViewStatus(const calib::ViewReport& view) {
  if (!view.pattern_found) return "not used: " + view.reason;
  if (view.rejected) return "rejected: " + view.reason;
  return view.reason.empty() ? "used" : "used (" + view.reason + ")";
}

void PrintTable(const calib::IntrinsicResult& result, const IntrinsicsArgs& args) {
  std::size_t width = 5;
  for (const auto& view : result.views) width = std::max(width, view.image.string().size());
  std::cout << fmt::format("{:<{}}  {:>7}  {:>7}  {}\n", "image", width, "corners", "rms px",
                           "status");
  for (const auto& view : result.views) {
    const bool used = view.pattern_found && !view.rejected;
    std::cout << fmt::format("{:<{}}  {:>7}  {:>7}  {}\n", view.image.string(), width, view.corners,
                             used ? fmt::format("{:.3f}", view.rms_px) : std::string("-"),
                             ViewStatus(view));
  }
  const auto& k = result.model.intrinsics();
  const auto& d = result.model.distortion();
  std::cout << fmt::format("camera {}: {}x{} px, fx {:.3f} fy {:.3f} cx {:.3f} cy {:.3f} px\n",
                           args.camera_id, result.model.width_px(), result.model.height_px(),
                           k.fx_px, k.fy_px, k.cx_px, k.cy_px);
  std::cout << fmt::format("distortion: k1 {:.6g} k2 {:.6g} p1 {:.6g} p2 {:.6g} k3 {:.6g}", d.k1,
                           d.k2, d.p1, d.p2, d.k3);
  if (args.rational) std::cout << fmt::format(" k4 {:.6g} k5 {:.6g} k6 {:.6g}", d.k4, d.k5, d.k6);
  std::cout << "\n";
  std::cout << fmt::format("RMS reprojection error {:.4f} px over {} of {} views; wrote {}\n",
                           result.rms_px, result.views_used, result.views.size(), args.out);
}

void PrintJson(const calib::IntrinsicResult& result, const IntrinsicsArgs& args) {
  const auto& k = result.model.intrinsics();
  nlohmann::json views = nlohmann::json::array();
  for (const auto& view : result.views) {
    views.push_back({{"image", view.image.string()},
                     {"pattern_found", view.pattern_found},
                     {"corners", view.corners},
                     {"rms_px", view.rms_px},
                     {"used", view.pattern_found && !view.rejected},
                     {"rejected", view.rejected},
                     {"reason", view.reason}});
  }
  const nlohmann::json json = {
      {"camera_id", args.camera_id},
      {"output", args.out},
      {"rms_px", result.rms_px},
      {"views_used", result.views_used},
      {"width_px", result.model.width_px()},
      {"height_px", result.model.height_px()},
      {"fx", k.fx_px},
      {"fy", k.fy_px},
      {"cx", k.cx_px},
      {"cy", k.cy_px},
      {"distortion", DistortionJson(result.model.distortion(), args.rational)},
      {"views", views},
  };
  // The camera id and paths are bytes from the command line (cli_output.h).
  mocap::apps::PrintJson(json, "mocap calibrate intrinsics");
}

int RunCalibrateIntrinsics(const IntrinsicsArgs& args) {
  if (args.camera_id.empty())
    return Fail(kCommand, InvalidArgumentError("--camera-id must not be empty"));
  if (Status s = CheckOutputPath(args.out, {.extensions = {".yaml", ".yml"}}, "-o"); !s.ok())
    return Fail(kCommand, s);
  auto pattern = calib::ParseCalibrationPattern(args.pattern, args.square_mm);
  if (!pattern.ok()) return Fail(kCommand, pattern.status());
  std::vector<fs::path> images;
  for (const std::string& glob : args.images) {
    auto expanded = ExpandImages(glob);
    if (!expanded.ok()) return Fail(kCommand, expanded.status());
    images.insert(images.end(), expanded->begin(), expanded->end());
  }
  calib::IntrinsicOptions options;
  options.rational_model = args.rational;
  options.max_view_rms_px = args.max_view_rms_px;
  options.min_views = args.min_views;
  if (!args.json) std::cerr << fmt::format("calibrating from {} images...\n", images.size());
  auto result = calib::CalibrateIntrinsics(images, *pattern, options);
  if (!result.ok()) return Fail(kCommand, result.status());

  calib::Rig rig;
  rig.cameras.push_back({CameraId(args.camera_id), result->model, RigidTransform::Identity()});
  rig.provenance["source"] = "mocap calibrate intrinsics";
  rig.provenance["pattern"] = args.pattern;
  rig.provenance["square_mm"] = fmt::format("{:g}", args.square_mm);
  rig.provenance["images"] = std::to_string(images.size());
  rig.provenance["created"] = NowIsoUtc();
  rig.quality["rms_reprojection_px"] = result->rms_px;
  rig.quality["views_used"] = result->views_used;
  if (Status s = calib::WriteRig(rig, args.out); !s.ok()) return Fail(kCommand, s);

  if (args.json) {
    PrintJson(*result, args);
  } else {
    PrintTable(*result, args);
  }
  return 0;
}

}  // namespace

void AddCalibrateIntrinsicsCommand(CLI::App& calibrate, int* exit_code) {
  auto args = std::make_shared<IntrinsicsArgs>();
  CLI::App* cmd = calibrate.add_subcommand(
      "intrinsics",
      "Calibrate one camera's intrinsics (pinhole + OpenCV distortion) from images of a chessboard "
      "or ChArUco board, and write them as a one-camera rig file (cam_from_world identity); prints "
      "the error of every view");
  cmd->add_option("--images", args->images,
                  "image files; quote a pattern such as 'calib/*.png' (* and ? in the file name) "
                  "and it is expanded here, sorted")
      ->required()
      ->expected(1, -1);
  cmd->add_option(
         "--pattern", args->pattern,
         "board: chessboard:COLSxROWS (inner corners, e.g. chessboard:9x6) or "
         "charuco:COLSxROWS[:DICT] (squares, e.g. charuco:5x7:DICT_4X4_50; markers 0.75 of "
         "a square)")
      ->required();
  cmd->add_option("--square-mm", args->square_mm, "side of one board square, millimetres")
      ->required();
  cmd->add_option("--camera-id", args->camera_id, "camera id to write in the rig file")
      ->capture_default_str();
  cmd->add_flag("--rational", args->rational, "also solve the rational distortion terms k4-k6");
  cmd->add_option("--max-view-rms", args->max_view_rms_px,
                  "reject views whose reprojection error exceeds this (pixels) and 3x the median, "
                  "then solve again")
      ->capture_default_str();
  cmd->add_option("--min-views", args->min_views, "fewest usable views to accept")
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "print the result as JSON instead of the table");
  cmd->add_option("-o,--out", args->out, "rig YAML file to write (only on success)")->required();
  cmd->callback([args, exit_code] { *exit_code = RunCalibrateIntrinsics(*args); });
}

}  // namespace mocap::apps
