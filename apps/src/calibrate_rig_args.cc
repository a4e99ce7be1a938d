// Options of `mocap calibrate wand|points`: the shared flags, --scale and
// the progress lines on stderr.
#include <fmt/format.h>
#include <unistd.h>

#include <iostream>
#include <string_view>
#include <utility>

#include "calibrate_rig.h"
#include "cli_args.h"
#include "mocap/core/text.h"

namespace mocap::apps {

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

Status ApplyScale(const std::string& scale, const std::vector<CameraId>& ids,
                  calib::RigSolveOptions* options) {
  const std::vector<std::string_view> fields = text::SplitTrimmed(scale, ',');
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
    return InvalidArgumentError("--scale '" + scale +
                                "': expected CAM_A,CAM_B,MM with two of the rig's camera ids "
                                "and their centres' distance in mm");
  }
  options->scale_cameras = std::make_pair(index(a), index(b));
  options->scale_distance_m = distance_mm / 1000.0;
  return Status::Ok();
}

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

}  // namespace mocap::apps
