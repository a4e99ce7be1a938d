// The status the page shows twice a second: cameras, pipeline, sync, the
// take, the disk, the wand coverage, the rig, the job, the clients and the
// warnings a person must see.
#include <fmt/format.h>

#include "station_internal.h"
#include "station_messages.h"

namespace mocap::live {

namespace fs = std::filesystem;

namespace {

constexpr double kDiskLowBytes = 2e9;  // warn below 2 GB: about 15 min of raw frames

std::string SyncState(const capture::CameraPipelineStats& camera, std::int64_t late_now,
                      double frames_per_s) {
  if (camera.ended || camera.failed_at_start) return "lost";
  if (frames_per_s <= 0.0) return "lost";
  return late_now > 0 ? "late" : "ok";
}

}  // namespace

json LiveStation::Impl::StatusJson() {
  const auto now = std::chrono::steady_clock::now();
  json status = {{"type", "status"},
                 {"mode", mode == Mode::kRecording ? "recording" : "preview"},
                 {"scene", options.simulator ? scene : options.source}};
  std::vector<std::string> warnings;
  capture::CaptureSessionStats stats;
  if (session) stats = session->Statistics();
  const capture::PipelineStats& pipeline = stats.pipeline;
  status["cameras"] = CamerasJson(pipeline, now, &warnings);
  status["pipeline"] = {{"sets", pipeline.sets},
                        {"latency_median_us", pipeline.latency_median_us},
                        {"latency_p99_us", pipeline.latency_p99_us},
                        {"latency_histogram_us", LatencyHistogramJson(frames.TotalLatencies())}};
  StationCounters counters = Counters();
  status["console"] = {{"sets_seen", counters.sets_seen},
                       {"sets_dropped", counters.sets_dropped},
                       {"frames_sent", counters.frames_sent},
                       {"commands", counters.commands},
                       {"bad_commands", counters.bad_commands},
                       {"latency_median_us", counters.console_latency_median_us},
                       {"latency_p99_us", counters.console_latency_p99_us}};
  status["streams"] = StreamsJson();
  std::int64_t late = 0, jumps = 0, drops = 0, gaps = 0, delivered = 0;
  for (const auto& sync : pipeline.sync.cameras) {
    late += sync.late;
    jumps += sync.clock_jumps;
    gaps += sync.dropped;
  }
  for (const auto& camera : pipeline.cameras) delivered += camera.frames;
  for (const auto& camera : pipeline.cameras) drops += camera.queue_drops;
  pipeline_frames.store(frames_before + delivered);
  pipeline_drops.store(drops_before + drops + gaps);
  status["sync"] = {{"complete", pipeline.sync.sets_completed},
                    {"partial", pipeline.sync.partial_sets},
                    {"discarded", pipeline.sync.sets_discarded},
                    {"late_frames", late},
                    {"clock_jumps", jumps}};
  status["take"] = nullptr;
  if (mode == Mode::kRecording) {
    status["take"] = {{"name", take},
                      {"elapsed_s", std::chrono::duration<double>(now - session_started).count()},
                      {"sets", stats.sets_recorded},
                      {"bytes", stats.bytes_recorded},
                      {"drops", drops}};
  }
  std::error_code error;
  const fs::space_info space = fs::space(options.sessions_dir, error);
  status["disk_free_bytes"] = error ? json(nullptr) : json(space.available);
  if (!error && space.available < kDiskLowBytes) {
    warnings.push_back(fmt::format("disk nearly full: {:.1f} GB left in {}", space.available / 1e9,
                                   options.sessions_dir.string()));
  }
  status["coverage"] = CoverageJson();
  status["rig"] = {{"calibrated", wand_rig_file.has_value()},
                   {"floor_set", floor_rig_file.has_value()},
                   {"floor_pending", floor_pending},
                   {"saved", rig_saved},
                   {"path", rig_file.string()}};
  status["job"] = JobJson();
  AddServerJson(&status);
  if (now < events_until) {
    warnings.insert(warnings.end(), events.begin(), events.end());
  } else {
    events.clear();
  }
  status["warnings"] = warnings;
  return status;
}

json LiveStation::Impl::CamerasJson(const capture::PipelineStats& pipeline,
                                    std::chrono::steady_clock::time_point now,
                                    std::vector<std::string>* warnings) {
  const std::vector<CameraLive> live = frames.Cameras();
  const double period_s = std::chrono::duration<double>(now - last_fps_at).count();
  const bool first = last_frames.size() != pipeline.cameras.size();
  // A status soon after another (a command's) keeps the last rates: fps
  // over 0.2 s or more.
  const bool measure = first || period_s >= 0.2;
  if (measure) last_fps_at = now;
  if (first) {
    last_frames.assign(pipeline.cameras.size(), 0);
    last_clock_jumps.assign(pipeline.cameras.size(), 0);
    last_late.assign(pipeline.cameras.size(), 0);
    fps.assign(pipeline.cameras.size(), options.frame_rate_hz);
  }
  // A session that just started has had no time to deliver.
  const bool settled = session_started + std::chrono::seconds(1) < now;
  json cameras = json::array();
  for (std::size_t c = 0; c < pipeline.cameras.size() && c < rig.cameras.size(); ++c) {
    const capture::CameraPipelineStats& camera = pipeline.cameras[c];
    const capture::CameraSyncStats sync =
        c < pipeline.sync.cameras.size() ? pipeline.sync.cameras[c] : capture::CameraSyncStats{};
    if (measure) {
      if (!first) fps[c] = (camera.frames - last_frames[c]) / period_s;
      last_frames[c] = camera.frames;
    }
    const std::string id = rig.cameras[c].id.str();
    // Late frames since the last status: the camera's frames miss their sets.
    const std::string state =
        SyncState(camera, sync.late - last_late[c], settled ? fps[c] : options.frame_rate_hz);
    last_late[c] = sync.late;
    if (state == "lost") {
      warnings->push_back(fmt::format("{}: {}{}", id,
                                      mode == Mode::kRecording ? "camera lost" : "no frames",
                                      camera.error.empty() ? "" : " (" + camera.error + ")"));
    }
    if (sync.clock_jumps > last_clock_jumps[c]) {
      AddEvent(fmt::format("{}: clock jump ({} so far)", id, sync.clock_jumps));
    }
    last_clock_jumps[c] = sync.clock_jumps;
    const CameraLive seen = c < live.size() ? live[c] : CameraLive{};
    cameras.push_back({{"id", id},
                       {"fps", std::round(fps[c] * 10) / 10},
                       {"frames", camera.frames},
                       {"drops", camera.queue_drops + sync.dropped},
                       {"sync", state},
                       {"latency_us", std::round(seen.latency_us)},
                       {"skew_us", std::round(seen.skew_us)},
                       {"blobs_per_frame", std::round(seen.blobs * 10) / 10},
                       {"masked_px", c < masks.size() ? masks[c].masked_count() : 0},
                       {"exposure_us", exposure_us},
                       {"threshold", detector.threshold_mode == capture::ThresholdMode::kAutomatic
                                         ? json("auto")
                                         : json(detector.threshold_dn)}});
  }
  return cameras;
}

json LiveStation::Impl::CoverageJson() const {
  json coverage = {{"grid", CoverageGrid::kCells},
                   {"needed", options.coverage_samples_needed},
                   {"cameras", json::array()}};
  if (const std::optional<CoverageGrid> grid = frames.Coverage()) {
    for (int c = 0; c < grid->cameras() && c < static_cast<int>(rig.cameras.size()); ++c) {
      const auto cells = grid->cells(c);
      coverage["cameras"].push_back(
          {{"id", rig.cameras[c].id.str()},
           {"samples", grid->samples(c)},
           {"filled", grid->filled_fraction(c)},
           {"cells", std::vector<std::int64_t>(cells.begin(), cells.end())}});
    }
  }
  return coverage;
}

json LiveStation::Impl::JobJson() const {
  if (!job) return nullptr;
  const std::string line = job->job ? job->job->last_line() : job->message;
  const double fraction = job->state != "running" ? 1.0 : ProgressFraction(line);
  const std::string step =
      job->steps.empty() ? "" : job->steps[std::min(job->step, job->steps.size() - 1)].what;
  return {{"kind", job->kind}, {"take", job->take},    {"state", job->state},    {"step", step},
          {"progress", line},  {"fraction", fraction}, {"message", job->message}};
}

void LiveStation::Impl::AddServerJson(json* status) const {
  json clients = json::array();
  if (server != nullptr) {
    const ServerStats server_stats = server->Stats();
    for (const ClientStats& client : server_stats.clients) {
      clients.push_back({{"id", client.id}, {"sent", client.sent}, {"dropped", client.dropped}});
    }
    (*status)["server"] = {{"connections", server_stats.connections},
                           {"refused", server_stats.refused},
                           {"bad_messages", server_stats.bad_messages},
                           {"write_failures", server_stats.write_failures},
                           {"dropped_total", server_stats.dropped_total}};
  }
  (*status)["clients"] = clients;
}

void LiveStation::Impl::AddEvent(std::string warning) {
  events.push_back(std::move(warning));
  events_until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
}

void LiveStation::Impl::BroadcastStatus() {
  auto text = std::make_shared<const std::string>(DumpJson(StatusJson()));
  {
    std::lock_guard lock(status_mutex);
    last_status_text = text;
  }
  if (server != nullptr) server->Broadcast(text);
}

void LiveStation::Impl::Broadcast(const json& message) {
  if (server != nullptr) server->Broadcast(std::make_shared<const std::string>(DumpJson(message)));
}

void LiveStation::Impl::Reply(int client_id, const json& id, bool ok, const std::string& message) {
  if (server == nullptr) return;
  server->Send(client_id, std::make_shared<const std::string>(DumpJson(
                              {{"type", "reply"}, {"id", id}, {"ok", ok}, {"message", message}})));
}

}  // namespace mocap::live
