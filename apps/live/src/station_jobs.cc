// The guided flow's jobs: the wand solve (and, on the simulator, the
// comparison with the true rig), the floor, saving the rig, and
// reconstructing a take. Each runs the `mocap` command a person would type,
// in the background; the console shows its progress and its report.
#include <fmt/format.h>

#include "mocap/calib/rig.h"
#include "mocap/core/file_io.h"
#include "station_internal.h"
#include "station_messages.h"

namespace mocap::live {

namespace fs = std::filesystem;

namespace {

constexpr double kFloorSeconds = 5.0;  // of the L-frame, still, before the floor is solved

json ReadJson(const fs::path& file) {
  const Result<std::string> text = ReadInputFile(file, "job report");
  if (!text.ok()) return json();
  return json::parse(*text, nullptr, false);
}

}  // namespace

Result<std::string> LiveStation::Impl::StartJob(RunningJob next) {
  std::vector<std::string> argv = {options.mocap_binary.string()};
  const JobStep& step = next.steps[next.step];
  argv.insert(argv.end(), step.arguments.begin(), step.arguments.end());
  MOCAP_ASSIGN_OR_RETURN(
      next.job, Job::Start(argv, step.report, fs::path(step.report).replace_extension(".log")));
  const std::string what = next.kind + (next.take.empty() ? "" : " " + next.take);
  job = std::move(next);
  BroadcastStatus();
  return what + " started";
}

void LiveStation::Impl::PollJob() {
  if (!job || !job->job || job->job->running()) return;
  const int exit_status = job->job->exit_status();
  const JobStep& step = job->steps[job->step];
  if (exit_status != 0) {
    std::string tail = job->job->log_tail();
    if (tail.size() > 600) tail = tail.substr(tail.size() - 600);
    job->state = "failed";
    job->message = fmt::format("{} failed (exit {}): {}", step.what, exit_status, tail);
    job->job.reset();
    FinishJob();
    return;
  }
  job->reports.push_back(ReadJson(step.report));
  if (++job->step < job->steps.size()) {
    std::vector<std::string> argv = {options.mocap_binary.string()};
    const JobStep& next = job->steps[job->step];
    argv.insert(argv.end(), next.arguments.begin(), next.arguments.end());
    auto started_job =
        Job::Start(argv, next.report, fs::path(next.report).replace_extension(".log"));
    if (started_job.ok()) {
      job->job = std::move(*started_job);
      return;
    }
    job->state = "failed";
    job->message = started_job.status().message();
    job->job.reset();
    FinishJob();
    return;
  }
  job->state = "done";
  job->job.reset();
  try {
    FinishJob();
  } catch (const json::exception& e) {  // a report of an unexpected shape
    job->state = "failed";
    job->message = std::string("unreadable job report: ") + e.what();
    BroadcastStatus();
  }
}

namespace {

// The compare step's worst camera against the simulator's true rig, or
// null without one.
json VsTruthJson(const std::vector<json>& reports) {
  if (reports.size() < 2 || !reports[1].is_object()) return nullptr;
  return {{"position_mm", reports[1].value("worst_centre_error_mm", 0.0)},
          {"rotation_deg", reports[1].value("worst_angle_error_deg", 0.0)},
          {"alignment", reports[1].value("alignment", "")}};
}

// `mocap calibrate wand --json` as the page's calibration report.
json CalibrationReportJson(const json& solve, const std::vector<json>& reports,
                           const fs::path& report_dir) {
  json report = {{"grade", solve.value("grade", "")},
                 {"rms_px", solve.value("rms_reprojection_px", 0.0)},
                 {"frames_used", solve.value("frames_used", 0)},
                 {"cameras", json::array()},
                 {"coverage_images", json::array()},
                 {"vs_truth", VsTruthJson(reports)}};
  for (const json& camera : solve.value("cameras", json::array())) {
    report["cameras"].push_back({{"id", camera.value("id", "")},
                                 {"rms_px", camera.value("rms_reprojection_px", 0.0)},
                                 {"observations", camera.value("observations", 0)},
                                 {"coverage_fraction", camera.value("coverage_fraction", 0.0)}});
  }
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(report_dir, error)) {
    if (entry.path().extension() == ".png") {
      report["coverage_images"].push_back("/api/calibration/" + entry.path().filename().string());
    }
  }
  report["text"] =
      fmt::format("{}: {:.3f} px RMS over {} frames", report["grade"].get<std::string>(),
                  report["rms_px"].get<double>(), report["frames_used"].get<int>());
  return report;
}

// `mocap calibrate floor --json` as the page's floor report.
json FloorReportJson(const json& floor, const std::vector<json>& reports) {
  json report = {{"fit_rms_mm", floor.value("fit_rms_mm", 0.0)},
                 {"frames_used", floor.value("frames_used", 0)},
                 {"vs_truth", VsTruthJson(reports)}};
  report["text"] =
      fmt::format("floor set: L-frame fit {:.3f} mm RMS over {} frames",
                  report["fit_rms_mm"].get<double>(), report["frames_used"].get<int>());
  return report;
}

}  // namespace

// The job's report for the page, and what the station keeps of it.
void LiveStation::Impl::FinishJob() {
  RunningJob& done = *job;
  if (done.kind == "reconstruct") {
    if (done.state == "done") done.message = "reconstructed " + done.take;
    Broadcast({{"type", "takes"}, {"takes", TakesJson(options.sessions_dir)}});
    BroadcastStatus();
    return;
  }
  const bool solved = done.state == "done" && !done.reports.empty() && done.reports[0].is_object();
  json report = {{"text", done.message}};
  if (solved && done.kind == "calibrate") {
    report = CalibrationReportJson(done.reports[0], done.reports, live_dir / "rig_wand_report");
    wand_rig_file = live_dir / "rig_wand.yaml";
    floor_rig_file.reset();
  } else if (solved && done.kind == "floor") {
    report = FloorReportJson(done.reports[0], done.reports);
    floor_rig_file = live_dir / "rig_floor.yaml";
  }
  if (solved) {
    rig_saved = false;
    done.message = report["text"];
  }
  report["type"] = "report";
  report["kind"] = done.kind;
  report["ok"] = solved;
  (done.kind == "calibrate" ? last_calibration : last_floor) = report;
  Broadcast(report);
  BroadcastStatus();
}

Result<std::string> LiveStation::Impl::Calibrate() {
  if (job && job->state == "running") return FailedPreconditionError("calibrate: a job is running");
  if (options.wand_file.empty()) return FailedPreconditionError("calibrate: no wand file (--wand)");
  if (options.simulator && scene != "wand") {
    return FailedPreconditionError("calibrate: switch to the wand scene and wave the wand first");
  }
  const std::optional<CoverageGrid> coverage = frames.Coverage();
  std::vector<std::string> short_of;
  for (int c = 0; coverage && c < coverage->cameras(); ++c) {
    if (coverage->samples(c) < options.coverage_samples_needed) {
      short_of.push_back(fmt::format("{} ({} of {})", rig.cameras[c].id.str(), coverage->samples(c),
                                     options.coverage_samples_needed));
    }
  }
  if (!coverage || !short_of.empty()) {
    return FailedPreconditionError("calibrate: keep waving; too few wand frames for " +
                                   (short_of.empty()
                                        ? std::string("every camera")
                                        : fmt::format("{}", fmt::join(short_of, ", "))));
  }
  MOCAP_ASSIGN_OR_RETURN(const fs::path take_dir, KeepPreview("wand"));
  RunningJob next;
  next.kind = "calibrate";
  const fs::path out = live_dir / "rig_wand.yaml";
  next.steps.push_back({"calibrate",
                        {"calibrate", "wand", "--take", take_dir.string(), "--wand",
                         options.wand_file.string(), "--json", "-o", out.string()},
                        live_dir / "calibrate.json"});
  if (!true_rig_file.empty()) {
    // The wand fixes scale but not the world frame: compared after the best rigid alignment.
    next.steps.push_back({"compare",
                          {"calibrate", "compare", out.string(), true_rig_file.string(), "--align",
                           "rigid", "--json"},
                          live_dir / "compare_wand.json"});
  }
  return StartJob(std::move(next));
}

Result<std::string> LiveStation::Impl::SetFloor() {
  if (job && job->state == "running") return FailedPreconditionError("floor: a job is running");
  if (options.lframe_file.empty())
    return FailedPreconditionError("floor: no L-frame file (--lframe)");
  if (mode == Mode::kRecording) return FailedPreconditionError("floor: stop the recording first");
  if (options.simulator && scene != "lframe") {
    scene = "lframe";
    MOCAP_RETURN_IF_ERROR(RestartPreview());
  }
  // The floor's accuracy grows with the frames of the still L-frame: 5 s
  // (600 frames at 120 Hz) put the simulated rig within 0.3 mm of the
  // truth, 1.5 s only within 0.9 mm (docs/live-console.md).
  const std::int64_t needed = std::llround(kFloorSeconds * options.frame_rate_hz);
  const std::int64_t have = session ? session->Statistics().sets_recorded : 0;
  if (have < needed) {
    floor_pending = true;
    return fmt::format("floor: filming the L-frame ({} of {} frames), then solving", have, needed);
  }
  floor_pending = false;
  MOCAP_ASSIGN_OR_RETURN(const fs::path take_dir, KeepPreview("lframe"));
  const fs::path from = wand_rig_file ? *wand_rig_file : rig_file;
  const fs::path out = live_dir / "rig_floor.yaml";
  RunningJob next;
  next.kind = "floor";
  next.steps.push_back({"floor",
                        {"calibrate", "floor", "--take", take_dir.string(), "--rig", from.string(),
                         "--lframe", options.lframe_file.string(), "--json", "-o", out.string()},
                        live_dir / "floor.json"});
  if (!true_rig_file.empty()) {
    next.steps.push_back({"compare",
                          {"calibrate", "compare", out.string(), true_rig_file.string(), "--align",
                           "none", "--json"},
                          live_dir / "compare_floor.json"});
  }
  return StartJob(std::move(next));
}

void LiveStation::Impl::PollFloor() {
  if (!floor_pending || !session) return;
  if (session->Statistics().sets_recorded < std::llround(kFloorSeconds * options.frame_rate_hz)) {
    return;
  }
  const Result<std::string> solving = SetFloor();
  if (!solving.ok()) {
    floor_pending = false;
    const json report = {
        {"type", "report"}, {"kind", "floor"}, {"ok", false}, {"text", solving.status().message()}};
    last_floor = report;
    Broadcast(report);
  }
}

Result<std::string> LiveStation::Impl::SaveRig() {
  const std::optional<fs::path> from = floor_rig_file ? floor_rig_file : wand_rig_file;
  if (!from) return FailedPreconditionError("save_rig: calibrate first (and set the floor)");
  if (mode == Mode::kRecording)
    return FailedPreconditionError("save_rig: stop the recording first");
  MOCAP_ASSIGN_OR_RETURN(calib::Rig solved, calib::ReadRig(*from));
  const fs::path saved = options.sessions_dir / "rig.yaml";
  // An earlier saved rig is kept (rig.1.yaml, rig.2.yaml, ...), never overwritten.
  std::error_code error;
  if (fs::exists(saved, error)) {
    int n = 1;
    while (fs::exists(options.sessions_dir / fmt::format("rig.{}.yaml", n), error)) ++n;
    fs::rename(saved, options.sessions_dir / fmt::format("rig.{}.yaml", n), error);
    if (error)
      return InternalError("save_rig: cannot keep the earlier " + saved.string() + ": " +
                           error.message());
  }
  MOCAP_RETURN_IF_ERROR(calib::WriteRig(solved, saved));
  SetRig(std::move(solved), saved);
  rig_saved = true;
  MOCAP_RETURN_IF_ERROR(RestartPreview());  // takes from now on carry the new rig
  BroadcastStatus();
  return "rig saved to " + saved.string() + (floor_rig_file ? "" : " (no floor set)") +
         "; live with it now";
}

Result<std::string> LiveStation::Impl::Reconstruct(const std::string& take_name) {
  if (job && job->state == "running")
    return FailedPreconditionError("reconstruct: a job is running");
  MOCAP_RETURN_IF_ERROR(ValidateTakeName(take_name));
  const fs::path dir = options.sessions_dir / take_name;
  std::error_code error;
  if (!fs::is_regular_file(dir / "detections.bin", error)) {
    return NotFoundError("reconstruct: no take '" + take_name + "'");
  }
  // The performer where there is one (any scene of real cameras with a
  // marker set; the simulator's performer scene), the rigid bodies the
  // take was tracked with.
  const bool bodies = fs::is_regular_file(dir / "rigidbodies.yaml", error);
  bool performer = marker_set.has_value();
  if (performer && options.simulator) {
    const Result<std::string> summary = ReadInputFile(dir / "console.json", "take summary");
    const json j = summary.ok() ? json::parse(*summary, nullptr, false) : json();
    performer = !j.is_object() || j.value("scene", std::string("performer")) == "performer";
  }
  if (!performer && !bodies) {
    return FailedPreconditionError(
        "reconstruct: nothing to reconstruct (no marker set, no rigid bodies in the take)");
  }
  if (mode == Mode::kRecording && take == take_name) {
    return FailedPreconditionError("reconstruct: stop the recording first");
  }
  RunningJob next;
  next.kind = "reconstruct";
  next.take = take_name;
  // The take's own rig: what it was captured with.
  std::vector<std::string> arguments = {"reconstruct",
                                        "--take",
                                        dir.string(),
                                        "--rig",
                                        (dir / "rig.yaml").string(),
                                        "--c3d",
                                        (dir / "take.c3d").string(),
                                        "--trc",
                                        (dir / "take.trc").string(),
                                        "--json"};
  if (performer) {
    for (const std::string& a : {std::string("--markerset"), options.markerset_file.string(),
                                 std::string("-o"), (dir / "take.htr").string()}) {
      arguments.push_back(a);
    }
  }
  if (bodies) {
    arguments.push_back("--poses");
    arguments.push_back((dir / "rigidbodies.csv").string());
  }
  next.steps.push_back({"reconstruct", std::move(arguments), dir / "reconstruct.json"});
  return StartJob(std::move(next));
}

}  // namespace mocap::live
