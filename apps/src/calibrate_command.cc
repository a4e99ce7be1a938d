#include "calibrate_command.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/calib/calibration_report.h"
#include "mocap/calib/floor.h"
#include "mocap/calib/geometry.h"
#include "mocap/calib/rig.h"
#include "mocap/calib/rig_calibration.h"
#include "mocap/calib/wand.h"
#include "mocap/calib/wand_identification.h"
#include "mocap/capture/recording.h"
#include "mocap/core/file_io.h"
#include "mocap/core/text.h"
#include "take_detections.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

struct RigSolveArgs {
  std::string take;
  std::string detections;
  std::string intrinsics;
  std::string wand;
  std::string scale;  // points: "CAM_A,CAM_B,MM"
  bool refine_intrinsics = false;
  bool refine_distortion = false;
  bool shared_lens = false;
  bool keep_static = false;
  int min_frames = 20;
  int threads = 1;
  bool json = false;
  bool quiet = false;
  std::string report;
  std::string out;
};

// The cameras to calibrate with their intrinsics. From --intrinsics (a rig
// file naming every camera, or a single-camera file from `calibrate
// intrinsics` used for all), else from the take's rig.yaml; poses are not
// used.
Result<std::vector<calib::RigCamera>> InitialCameras(const RigSolveArgs& args,
                                                     const std::vector<CameraId>& take_ids,
                                                     std::string* where) {
  fs::path file;
  if (!args.intrinsics.empty()) {
    file = args.intrinsics;
  } else if (!args.take.empty() && fs::exists(fs::path(args.take) / "rig.yaml")) {
    file = fs::path(args.take) / "rig.yaml";
  } else {
    return InvalidArgumentError(
        "no camera intrinsics: pass --intrinsics RIG.yaml (from `mocap calibrate intrinsics` or a "
        "rig file)");
  }
  auto rig = calib::ReadRig(file);
  if (!rig.ok()) return rig.status();
  *where = file.string();
  std::vector<CameraId> ids = take_ids;
  if (ids.empty() && !args.detections.empty() && rig.value().cameras.size() == 1) {
    // One camera from `calibrate intrinsics`: the CSV names the cameras.
    auto named = capture::ReadDetectionsCsvCameras(args.detections);
    if (!named.ok()) return named.status();
    ids = std::move(named).value();
  }
  std::vector<calib::RigCamera> cameras;
  if (ids.empty()) {
    cameras = rig.value().cameras;
  } else if (rig.value().cameras.size() == 1 && !rig.value().Find(ids.front())) {
    // One lens model for every camera of the take.
    for (const CameraId& id : ids) {
      calib::RigCamera camera = rig.value().cameras.front();
      camera.id = id;
      cameras.push_back(camera);
    }
    *where += " (one model for all cameras)";
  } else {
    for (const CameraId& id : ids) {
      const calib::RigCamera* camera = rig.value().Find(id);
      if (camera == nullptr) {
        return NotFoundError(
            fmt::format("camera {} of the take has no intrinsics in {}", id.str(), file.string()));
      }
      cameras.push_back(*camera);
    }
  }
  for (calib::RigCamera& camera : cameras) camera.cam_from_world = RigidTransform::Identity();
  return cameras;
}

// Detections from --take or --detections, in the order of the cameras.
Result<TakeDetections> LoadDetections(const RigSolveArgs& args, const std::vector<CameraId>& ids) {
  if (!args.detections.empty()) return LoadDetectionsCsv(args.detections, ids);
  return LoadTakeDetections(args.take);
}

fs::path ReportDir(const RigSolveArgs& args) {
  if (!args.report.empty()) return args.report;
  fs::path out(args.out);
  return out.parent_path() / (out.stem().string() + "_report");
}

// Progress on stderr: one line per round, iterations on a live line when
// stderr is a terminal.
std::function<void(const calib::SolveProgress&)> ProgressPrinter(bool quiet) {
  if (quiet) return {};
  const bool tty = isatty(STDERR_FILENO) != 0;
  return [tty](const calib::SolveProgress& p) {
    if (p.stage == "init") {
      std::cerr << "initialising cameras from pairwise essential matrices\n";
    } else if (p.stage == "solve" && tty) {
      std::cerr << fmt::format("\rbundle adjustment round {}/{}: iteration {:3d}, cost {:.6g}   ",
                               p.round, p.rounds, p.iteration, p.cost)
                << std::flush;
    } else if (p.stage == "round done") {
      std::cerr << (tty ? "\r" : "")
                << fmt::format("bundle adjustment round {}/{}: inlier RMS {:.4f} px{}\n", p.round,
                               p.rounds, p.rms_px, tty ? "                    " : "");
    }
  };
}

void PrintSummary(const calib::RigCalibrationResult& result, const fs::path& out,
                  const fs::path& report) {
  std::cout << fmt::format("{:<16} {:>7} {:>8} {:>8} {:>9} {:>9}\n", "camera", "frames", "inliers",
                           "outliers", "rms px", "coverage");
  for (const auto& c : result.cameras) {
    std::cout << fmt::format("{:<16} {:>7} {:>8} {:>8} {:>9.4f} {:>8.0f}%\n", c.id.str(), c.frames,
                             c.inliers, c.outliers, c.rms_reprojection_px,
                             100.0 * c.coverage_fraction);
  }
  std::cout << fmt::format("reprojection RMS {:.4f} px, mean ray error {:.3f} mm",
                           result.rms_reprojection_px, result.mean_ray_error_mm);
  if (result.wand_length_mean_mm) {
    std::cout << fmt::format(", wand length {:.3f} +- {:.3f} mm (nominal {:.1f})",
                             *result.wand_length_mean_mm, *result.wand_length_std_mm,
                             *result.wand_length_nominal_mm);
  }
  std::cout << fmt::format("\ngrade: {}; {} frames, {} rounds, {} iterations, {:.2f} s\n",
                           calib::CalibrationGradeName(result.grade), result.frames_used,
                           result.rounds, result.iterations, result.solve_seconds);
  if (!result.metric) {
    std::cout
        << "scale: unknown (single marker without --scale): set it with `mocap calibrate floor`\n";
  }
  for (const std::string& warning : result.warnings) std::cout << "warning: " << warning << "\n";
  std::cout << "wrote " << out.string() << " and the report " << (report / "report.md").string()
            << "\n";
}

int RunRigSolve(const std::string& command, const RigSolveArgs& args) {
  const bool wand_mode = command == "wand";
  if (args.take.empty() == args.detections.empty()) {
    return Fail("mocap calibrate " + command,
                InvalidArgumentError("give exactly one of --take DIR and --detections CSV"));
  }
  {
    OutputRules rules{.extensions = {".yaml", ".yml"}};
    for (const std::string* input : {&args.detections, &args.intrinsics, &args.wand}) {
      if (!input->empty()) rules.inputs.emplace_back(*input);
    }
    if (!args.take.empty()) rules.input_folders.emplace_back(args.take);
    if (Status s = CheckOutputPath(args.out, rules, "-o"); !s.ok())
      return Fail("mocap calibrate " + command, s);
  }
  // Camera ids: the take's, or the intrinsics file's for a CSV.
  std::vector<CameraId> take_ids;
  std::optional<TakeDetections> detections;
  if (!args.take.empty()) {
    auto loaded = LoadTakeDetections(args.take);
    if (!loaded.ok()) return Fail("mocap calibrate " + command, loaded.status());
    detections = std::move(loaded).value();
    take_ids = detections->cameras;
  }
  std::string intrinsics_from;
  auto cameras = InitialCameras(args, take_ids, &intrinsics_from);
  if (!cameras.ok()) return Fail("mocap calibrate " + command, cameras.status());
  std::vector<CameraId> ids;
  for (const auto& camera : cameras.value()) ids.push_back(camera.id);
  if (!detections) {
    auto loaded = LoadDetections(args, ids);
    if (!loaded.ok()) return Fail("mocap calibrate " + command, loaded.status());
    detections = std::move(loaded).value();
  }
  PrintTakeWarnings(*detections, "mocap calibrate " + command);
  auto frames = ToBlobFrames(*detections, ids);
  if (!frames.ok()) return Fail("mocap calibrate " + command, frames.status());
  if (!args.quiet) {
    std::cerr << fmt::format("{} frame sets from {}; intrinsics from {}\n", frames->size(),
                             detections->source, intrinsics_from);
  }
  if (!args.keep_static) {
    const std::vector<std::int64_t> removed =
        calib::RemoveStaticBlobs(frames.value(), static_cast<int>(ids.size()));
    for (std::size_t c = 0; c < ids.size(); ++c) {
      if (removed[c] > 0 && !args.quiet && !args.json) {
        std::cerr << fmt::format("camera {}: left out {} static blobs (strobes, reflections)\n",
                                 ids[c].str(), removed[c]);
      }
    }
  }

  calib::RigSolveOptions options;
  options.refine_intrinsics = args.refine_intrinsics;
  options.refine_distortion = args.refine_distortion;
  if (args.shared_lens) options.lens_groups.assign(ids.size(), 0);
  options.min_frames_per_camera = args.min_frames;
  options.threads = args.threads;
  options.progress = ProgressPrinter(args.quiet || args.json);

  std::optional<calib::WandGeometry> wand;
  std::vector<calib::MarkerObservation> observations;
  nlohmann::json identification = nlohmann::json::array();
  Result<calib::RigCalibrationResult> result = InternalError("not run");
  if (wand_mode) {
    fs::path wand_file = args.wand;
    if (wand_file.empty()) {
      if (args.take.empty() || !fs::exists(fs::path(args.take) / "wand.yaml")) {
        return Fail(
            "mocap calibrate " + command,
            InvalidArgumentError("no wand file: pass --wand WAND.yaml (marker positions in mm)"));
      }
      wand_file = fs::path(args.take) / "wand.yaml";
    }
    auto read = calib::ReadWandGeometry(wand_file);
    if (!read.ok()) return Fail("mocap calibrate " + command, read.status());
    wand = read.value();
    const calib::WandIdentification found =
        calib::IdentifyWand(frames.value(), static_cast<int>(ids.size()), *wand);
    for (std::size_t c = 0; c < ids.size(); ++c) {
      const auto& s = found.cameras[c];
      identification.push_back({{"camera", ids[c].str()},
                                {"frames", s.frames},
                                {"identified", s.identified},
                                {"too_few_blobs", s.too_few},
                                {"no_wand", s.no_wand},
                                {"ambiguous", s.ambiguous},
                                {"too_many_blobs", s.too_many}});
      if (!args.quiet && !args.json) {
        std::cerr << fmt::format(
            "camera {}: wand found in {} of {} frames ({} ambiguous, {} without the wand)\n",
            ids[c].str(), s.identified, s.frames, s.ambiguous, s.no_wand + s.too_few);
      }
    }
    observations = found.observations;
    result = calib::CalibrateRigFromWand(cameras.value(), observations, *wand, options);
  } else {
    if (!args.scale.empty()) {
      // CAM_A,CAM_B,MM
      const std::vector<std::string_view> fields = text::SplitTrimmed(args.scale, ',');
      auto index = [&ids](std::string_view id) -> int {
        for (std::size_t i = 0; i < ids.size(); ++i) {
          if (ids[i].str() == id) return static_cast<int>(i);
        }
        return -1;
      };
      double distance_mm = 0.0;
      const bool parsed = fields.size() == 3 && text::ParseDouble(fields[2], &distance_mm);
      const std::string_view a = parsed ? fields[0] : "", b = parsed ? fields[1] : "";
      if (!parsed || index(a) < 0 || index(b) < 0 || !(distance_mm > 0.0)) {
        return Fail(
            "mocap calibrate " + command,
            InvalidArgumentError("--scale '" + args.scale +
                                 "': expected CAM_A,CAM_B,MM with two of the rig's camera ids "
                                 "and their centres' distance in mm"));
      }
      options.scale_cameras = std::make_pair(index(a), index(b));
      options.scale_distance_m = distance_mm / 1000.0;
    }
    observations = calib::SingleMarkerObservations(frames.value());
    result = calib::CalibrateRigFromPoints(cameras.value(), observations, options);
  }
  if (!result.ok()) return Fail("mocap calibrate " + command, result.status());
  calib::Rig& rig = result->rig;
  rig.provenance["intrinsics_from"] = intrinsics_from;
  rig.provenance["detections"] = detections->source;
  const fs::path report = ReportDir(args);
  if (Status s = calib::WriteCalibrationReport(*result, observations, report); !s.ok())
    return Fail("mocap calibrate " + command, s);
  if (Status s = calib::WriteRig(rig, args.out); !s.ok())
    return Fail("mocap calibrate " + command, s);
  if (args.json) {
    nlohmann::json json = calib::CalibrationReportJson(*result);
    json["rig"] = args.out;
    json["report"] = (report / "report.md").string();
    if (wand_mode) json["identification"] = identification;
    PrintJson(json, "mocap calibrate");
  } else {
    PrintSummary(*result, args.out, report);
  }
  return 0;
}

void AddRigSolveOptions(CLI::App* cmd, const std::shared_ptr<RigSolveArgs>& args) {
  cmd->add_option("--take", args->take,
                  "take folder: a capture recording (detections.bin), a take with detections.csv, "
                  "or one with "
                  "frames (run through the marker detector)")
      ->check(InputFolder());
  cmd->add_option("--detections", args->detections,
                  "2-D detections CSV (mocap detect / capture export)")
      ->check(InputFile());
  cmd->add_option(
         "--intrinsics", args->intrinsics,
         "camera models: a rig file naming the cameras, or one camera from `mocap calibrate "
         "intrinsics` for all (default: the take's rig.yaml; its poses are not used)")
      ->check(InputFile());
  cmd->add_flag("--refine-intrinsics", args->refine_intrinsics,
                "refine fx, fy, cx, cy of every camera");
  cmd->add_flag("--refine-distortion", args->refine_distortion, "refine k1 k2 p1 p2 k3");
  cmd->add_flag("--shared-lens", args->shared_lens,
                "all cameras have the same lens: one distortion for all");
  cmd->add_flag("--keep-static", args->keep_static,
                "keep blobs that stay at one pixel in many frames (by default they are left out as "
                "strobes or "
                "reflections the masks missed)");
  cmd->add_option("--min-frames", args->min_frames, "frames a camera must see the prop in")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--threads", args->threads,
                  "solver threads (0: all cores; more than one changes the last digits run to run)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  cmd->add_option("--report", args->report,
                  "report folder (default: next to the output, <name>_report)");
  cmd->add_flag("--json", args->json, "print the figures as JSON");
  cmd->add_flag("--quiet", args->quiet, "no progress on stderr");
  cmd->add_option("-o,--out", args->out, "rig file to write (YAML)")->required();
}

struct FloorArgs {
  std::string take;
  std::string detections;
  std::string rig;
  std::string lframe;
  bool json = false;
  std::string out;
};

int RunFloor(const FloorArgs& args) {
  {
    // The output may be the input rig (the floor is added to it), but not
    // the take's files or the L-frame.
    OutputRules rules{.extensions = {".yaml", ".yml"}};
    for (const std::string* input : {&args.detections, &args.lframe}) {
      if (!input->empty()) rules.inputs.emplace_back(*input);
    }
    std::error_code ec;
    const bool into_rig = std::filesystem::equivalent(args.out, args.rig, ec) && !ec;
    if (!args.take.empty() && !into_rig) rules.input_folders.emplace_back(args.take);
    if (Status s = CheckOutputPath(args.out, rules, "-o"); !s.ok())
      return Fail("mocap calibrate floor", s);
  }
  auto rig = calib::ReadRig(args.rig);
  if (!rig.ok()) return Fail("mocap calibrate floor", rig.status());
  std::vector<CameraId> ids;
  for (const auto& camera : rig->cameras) ids.push_back(camera.id);
  if (args.take.empty() == args.detections.empty()) {
    return Fail("mocap calibrate floor",
                InvalidArgumentError("give exactly one of --take DIR and --detections CSV"));
  }
  auto detections =
      args.take.empty() ? LoadDetectionsCsv(args.detections, ids) : LoadTakeDetections(args.take);
  if (!detections.ok()) return Fail("mocap calibrate floor", detections.status());
  PrintTakeWarnings(*detections, "mocap calibrate floor");
  auto frames = ToBlobFrames(*detections, ids);
  if (!frames.ok()) return Fail("mocap calibrate floor", frames.status());
  fs::path lframe_file = args.lframe;
  if (lframe_file.empty()) {
    if (args.take.empty() || !fs::exists(fs::path(args.take) / "lframe.yaml")) {
      return Fail("mocap calibrate floor",
                  InvalidArgumentError(
                      "no L-frame file: pass --lframe LFRAME.yaml (marker centres in mm)"));
    }
    lframe_file = fs::path(args.take) / "lframe.yaml";
  }
  auto lframe = calib::ReadLFrameGeometry(lframe_file);
  if (!lframe.ok()) return Fail("mocap calibrate floor", lframe.status());
  calib::FloorOptions options;
  const auto scale = rig->provenance.find("scale");
  options.solve_scale = scale != rig->provenance.end() && scale->second == "unknown";
  auto floor = calib::CalibrateFloor(rig.value(), frames.value(), lframe.value(), options);
  if (!floor.ok()) return Fail("mocap calibrate floor", floor.status());
  if (options.solve_scale) {
    floor->rig.provenance["scale"] = "L-frame " + lframe->name;
    // The ray error is in millimetres now (the floor scaled the figures).
    const auto ray = floor->rig.quality.find("mean_ray_error_mm");
    if (ray != floor->rig.quality.end())
      floor->rig.provenance["grade"] = std::string(
          calib::CalibrationGradeName(calib::GradeCalibration(ray->second, std::nullopt)));
  }
  if (Status s = calib::WriteRig(floor->rig, args.out); !s.ok())
    return Fail("mocap calibrate floor", s);
  if (args.json) {
    nlohmann::json json;
    json["rig"] = args.out;
    json["frames_used"] = floor->frames_used;
    json["fit_rms_mm"] = 1000.0 * floor->fit_rms_m;
    json["scale"] = floor->scale;
    json["marker_error_mm"] = nlohmann::json::array();
    for (double e : floor->marker_error_m) json["marker_error_mm"].push_back(1000.0 * e);
    PrintJson(json, "mocap calibrate");
    return 0;
  }
  std::cout << fmt::format("L-frame '{}' found in {} frames: fit RMS {:.3f} mm", lframe->name,
                           floor->frames_used, 1000.0 * floor->fit_rms_m);
  if (options.solve_scale)
    std::cout << fmt::format(", scale {:.6f} (rig had no scale)", floor->scale);
  std::cout << "\n";
  for (std::size_t i = 0; i < floor->markers_in_world_m.size(); ++i) {
    const Eigen::Vector3d& x = floor->markers_in_world_m[i];
    std::cout << fmt::format(
        "  marker {}: ({:8.2f}, {:8.2f}, {:8.2f}) mm, {:.3f} mm from the model\n", i,
        1000.0 * x.x(), 1000.0 * x.y(), 1000.0 * x.z(), 1000.0 * floor->marker_error_m[i]);
  }
  std::cout << "world frame: origin on the floor at the L-frame's corner, x along its long arm, z "
               "up; wrote "
            << args.out << "\n";
  return 0;
}

struct CompareArgs {
  std::string rig;
  std::string reference;
  std::string align = "rigid";
  bool json = false;
};

// Camera centres and orientations of a rig against a reference rig (the
// simulator's truth, or an earlier calibration), after the best alignment.
int RunCompare(const CompareArgs& args) {
  auto rig = calib::ReadRig(args.rig);
  if (!rig.ok()) return Fail("mocap calibrate compare", rig.status());
  auto reference = calib::ReadRig(args.reference);
  if (!reference.ok()) return Fail("mocap calibrate compare", reference.status());
  std::vector<Eigen::Vector3d> a, b;
  std::vector<const calib::RigCamera*> pairs_a, pairs_b;
  for (const auto& camera : rig->cameras) {
    const calib::RigCamera* other = reference->Find(camera.id);
    if (other == nullptr) {
      return Fail("mocap calibrate compare",
                  NotFoundError("camera " + camera.id.str() + " is not in " + args.reference));
    }
    a.push_back(camera.cam_from_world.Inverse().translation_m());
    b.push_back(other->cam_from_world.Inverse().translation_m());
    pairs_a.push_back(&camera);
    pairs_b.push_back(other);
  }
  calib::Similarity align;
  if (args.align != "none") {
    auto found = calib::AlignPoints(a, b, args.align == "similarity");
    if (!found)
      return Fail("mocap calibrate compare",
                  InvalidArgumentError("cannot align: fewer than 3 cameras or all in a line"));
    align = *found;
  }
  nlohmann::json json;
  json["alignment"] = args.align;
  json["scale"] = align.scale;
  json["cameras"] = nlohmann::json::array();
  double worst_mm = 0.0, worst_deg = 0.0;
  if (!args.json)
    std::cout << fmt::format("{:<16} {:>12} {:>12}\n", "camera", "centre mm", "angle deg");
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double centre_mm = 1000.0 * (align.Apply(a[i]) - b[i]).norm();
    const Eigen::Quaterniond solved =
        pairs_a[i]->cam_from_world.rotation() * align.rigid.rotation().conjugate();
    const double angle_deg =
        Eigen::AngleAxisd(solved.conjugate() * pairs_b[i]->cam_from_world.rotation()).angle() *
        180.0 / M_PI;
    worst_mm = std::max(worst_mm, centre_mm);
    worst_deg = std::max(worst_deg, angle_deg);
    json["cameras"].push_back({{"id", pairs_a[i]->id.str()},
                               {"centre_error_mm", centre_mm},
                               {"angle_error_deg", angle_deg}});
    if (!args.json)
      std::cout << fmt::format("{:<16} {:>12.4f} {:>12.5f}\n", pairs_a[i]->id.str(), centre_mm,
                               angle_deg);
  }
  json["worst_centre_error_mm"] = worst_mm;
  json["worst_angle_error_deg"] = worst_deg;
  if (args.json) {
    PrintJson(json, "mocap calibrate");
  } else {
    std::cout << fmt::format(
        "worst: {:.4f} mm, {:.5f} deg (alignment: {}{})\n", worst_mm, worst_deg, args.align,
        args.align == "similarity" ? fmt::format(", scale {:.6f}", align.scale) : "");
  }
  return 0;
}

}  // namespace

void AddCalibrateCommand(CLI::App& app, int* exit_code) {
  CLI::App* calibrate = app.add_subcommand(
      "calibrate",
      "Calibrate cameras: intrinsics from board images, the rig from a wand wave (or one waved "
      "marker), the floor from an L-frame; compare rigs");
  calibrate->require_subcommand(1);
  AddCalibrateIntrinsicsCommand(*calibrate, exit_code);

  auto wand = std::make_shared<RigSolveArgs>();
  CLI::App* wand_cmd =
      calibrate->add_subcommand("wand",
                                "Rig calibration from a wand wave: finds the wand in every camera, "
                                "initialises the cameras from "
                                "pairwise essential matrices, solves one bundle adjustment (Ceres) "
                                "with outlier rejection; writes "
                                "the rig and a quality report");
  AddRigSolveOptions(wand_cmd, wand);
  wand_cmd
      ->add_option("--wand", wand->wand,
                   "wand file (marker positions in mm; default: the take's wand.yaml)")
      ->check(InputFile());
  wand_cmd->callback([wand, exit_code] { *exit_code = RunRigSolve("wand", *wand); });

  auto points = std::make_shared<RigSolveArgs>();
  CLI::App* points_cmd = calibrate->add_subcommand(
      "points",
      "Rig calibration from one waved marker or LED (frames where a camera sees exactly one blob); "
      "the scale comes from --scale or later from `mocap calibrate floor`");
  AddRigSolveOptions(points_cmd, points);
  points_cmd->add_option(
      "--scale", points->scale,
      "CAM_A,CAM_B,MM: the distance between two cameras' centres, for a metric rig");
  points_cmd->callback([points, exit_code] { *exit_code = RunRigSolve("points", *points); });

  auto floor = std::make_shared<FloorArgs>();
  CLI::App* floor_cmd =
      calibrate->add_subcommand("floor",
                                "Set the world frame from an L-frame on the floor: origin at its "
                                "corner, x along the long arm, "
                                "z up (and the scale, for a rig calibrated without one)");
  floor_cmd
      ->add_option("--take", floor->take,
                   "take of the L-frame (detections.bin, detections.csv or frames)")
      ->check(InputFolder());
  floor_cmd->add_option("--detections", floor->detections, "2-D detections CSV of the L-frame")
      ->check(InputFile());
  floor_cmd->add_option("--rig", floor->rig, "calibrated rig file")->required()->check(InputFile());
  floor_cmd
      ->add_option("--lframe", floor->lframe,
                   "L-frame file (marker centres in mm; default: the take's lframe.yaml)")
      ->check(InputFile());
  floor_cmd->add_flag("--json", floor->json, "print the figures as JSON");
  floor_cmd->add_option("-o,--out", floor->out, "rig file to write (may be the input)")->required();
  floor_cmd->callback([floor, exit_code] { *exit_code = RunFloor(*floor); });

  auto compare = std::make_shared<CompareArgs>();
  CLI::App* compare_cmd = calibrate->add_subcommand(
      "compare",
      "Camera centre and orientation differences between a rig and a reference rig (the "
      "simulator's truth, or an earlier calibration)");
  compare_cmd->add_option("rig", compare->rig, "rig file")->required()->check(InputFile());
  compare_cmd->add_option("reference", compare->reference, "reference rig file")
      ->required()
      ->check(InputFile());
  compare_cmd
      ->add_option(
          "--align", compare->align,
          "none (same world frame), rigid (best rotation + translation) or similarity (and scale)")
      ->check(CLI::IsMember({"none", "rigid", "similarity"}))
      ->capture_default_str();
  compare_cmd->add_flag("--json", compare->json, "print the figures as JSON");
  compare_cmd->callback([compare, exit_code] { *exit_code = RunCompare(*compare); });
}

}  // namespace mocap::apps
