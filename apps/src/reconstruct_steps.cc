#include "reconstruct_steps.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <iostream>
#include <tuple>
#include <vector>

#include "mocap/core/file_io.h"
#include "mocap/core/htr.h"
#include "mocap/reconstruct/marker_files.h"

namespace mocap::apps {

namespace fs = std::filesystem;

Status ResolveInputs(const ReconstructArgs& args, fs::path* rig_path, fs::path* set_path) {
  const fs::path take(args.take);
  if (!fs::is_directory(take)) return NotFoundError("--take: no folder '" + args.take + "'");
  *rig_path = args.rig;
  if (rig_path->empty()) {
    *rig_path = take / "rig.yaml";
    if (!fs::exists(*rig_path)) {
      return NotFoundError(args.take +
                           " has no calibration (rig.yaml): pass --rig RIG.yaml "
                           "from `mocap calibrate wand` + `mocap calibrate floor`");
    }
    std::cerr << "mocap reconstruct: note: using the take's own rig " << rig_path->string() << "\n";
  }
  *set_path = args.marker_set;
  if (set_path->empty()) *set_path = take / "markerset.yaml";
  OutputRules rules;
  rules.inputs = {*rig_path, *set_path};
  if (!args.rigid_bodies.empty()) rules.inputs.push_back(args.rigid_bodies);
  rules.input_folders = {take};
  for (const auto& [option, path, ext] :
       {std::tuple{"-o", &args.out_htr, ".htr"}, std::tuple{"--trc", &args.trc, ".trc"},
        std::tuple{"--c3d", &args.c3d, ".c3d"}, std::tuple{"--poses", &args.poses_csv, ".csv"}}) {
    if (path->empty()) continue;
    rules.extensions = {ext};
    if (Status s = CheckOutputPath(*path, rules, option); !s.ok()) return s;
  }
  return Status::Ok();
}

reconstruct::ReconstructionOptions OptionsOf(const ReconstructArgs& args) {
  reconstruct::ReconstructionOptions options;
  options.tracker.triangulation.ray_gate_m = args.gate_mm * 1e-3;
  options.lowpass_cutoff_hz = args.lowpass_hz;
  options.gap_fill.max_gap_frames = args.max_gap_frames;
  options.fill_gaps = !args.no_fill;
  options.tracker.compensate_time_offsets = !args.no_skew_compensation;
  options.solve_skeleton = !args.no_skeleton && !args.out_htr.empty();
  return options;
}

Status CheckLabelling(const reconstruct::ReconstructionResult& r, const fs::path& set_path) {
  if (r.summary.labelled_points == 0) {
    return FailedPreconditionError(
        fmt::format("no marker could be labelled with {} ({} points triangulated): the marker "
                    "set does not fit the data",
                    set_path.string(), r.summary.points));
  }
  if (r.summary.points > 0 && r.summary.unlabelled_points > r.summary.points / 4) {
    std::cerr << fmt::format(
        "mocap reconstruct: warning: {:.0f}% of the triangulated points match no marker of {}: "
        "the performer wears markers the set lacks, or the set does not fit\n",
        100.0 * static_cast<double>(r.summary.unlabelled_points) /
            static_cast<double>(r.summary.points),
        set_path.string());
  }
  const std::vector<std::string> never_seen = reconstruct::NeverPresentMarkers(r.trajectories);
  if (!never_seen.empty()) {
    std::cerr << fmt::format(
        "mocap reconstruct: warning: {} of {} markers of {} were never labelled: {}\n",
        never_seen.size(), r.trajectories.num_markers(), set_path.string(),
        fmt::join(never_seen, ", "));
  }
  return Status::Ok();
}

Status WriteOutputs(const ReconstructArgs& args, const reconstruct::ReconstructionResult& r) {
  if (!args.out_htr.empty()) {
    if (!r.motion) return InternalError("no skeleton was solved");
    if (Status s = WriteHtr(*r.motion, args.out_htr); !s.ok()) return s;
  }
  if (!args.trc.empty()) {
    if (Status s = reconstruct::WriteTrc(r.trajectories, args.trc); !s.ok()) return s;
  }
  if (!args.c3d.empty()) {
    if (Status s = reconstruct::WriteC3d(r.trajectories, args.c3d); !s.ok()) return s;
  }
  return Status::Ok();
}

}  // namespace mocap::apps
