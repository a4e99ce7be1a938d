#include "mocap/capture/capture_report.h"

#include <fmt/format.h>

namespace mocap::capture {

std::string StatusLine(const CaptureSessionStats& session, double elapsed_s) {
  const PipelineStats& stats = session.pipeline;
  std::string line = fmt::format("{:6.1f} s | sets {} (partial {}) |", elapsed_s, stats.sets,
                                 stats.sync.partial_sets);
  for (std::size_t c = 0; c < stats.cameras.size(); ++c) {
    const CameraPipelineStats& camera = stats.cameras[c];
    const double fps = elapsed_s > 0 ? static_cast<double>(camera.frames) / elapsed_s : 0.0;
    std::int64_t dropped = camera.queue_drops;
    double skew_ms = 0.0;
    if (c < stats.sync.cameras.size()) {
      dropped += stats.sync.cameras[c].dropped;
      skew_ms = stats.sync.cameras[c].max_abs_skew_s * 1e3;
    }
    line += fmt::format(" c{} {:.0f}fps {:.1f}mk d{} s{:.2f}ms{}", c, fps, camera.blobs_per_frame,
                        dropped, skew_ms, camera.error.empty() ? "" : " ERR");
  }
  line +=
      fmt::format(" | lat {:.2f}/{:.2f} ms | {:.1f} MB", stats.latency_median_us / 1e3,
                  stats.latency_p99_us / 1e3, static_cast<double>(session.bytes_recorded) / 1e6);
  return line;
}

std::vector<std::string> FailedAtStartReport(const PipelineStats& at_start,
                                             const std::vector<CameraId>& camera_ids) {
  std::vector<std::string> messages;
  for (std::size_t c = 0; c < at_start.cameras.size() && c < camera_ids.size(); ++c) {
    if (!at_start.cameras[c].failed_at_start) continue;
    messages.push_back("camera " + camera_ids[c].str() +
                       " failed at start: " + at_start.cameras[c].error);
  }
  if (!messages.empty()) {
    messages.push_back(fmt::format("the take goes on with {} of {} cameras",
                                   at_start.cameras.size() - messages.size(),
                                   at_start.cameras.size()));
  }
  return messages;
}

std::vector<std::string> EndOfTakeReport(const CaptureSessionStats& stats,
                                         const std::vector<std::string>& notes,
                                         const std::vector<CameraId>& camera_ids,
                                         bool record_frames) {
  std::vector<std::string> messages;
  if (record_frames) {
    messages.push_back(
        fmt::format("{} raw frames recorded, {} left out (encoder behind), {} could not be written",
                    stats.frames_written, stats.frames_skipped, stats.frames_failed));
    if (!stats.frames_error.empty()) messages.push_back("error: " + stats.frames_error);
  }
  for (const std::string& note : notes) messages.push_back("warning: " + note);
  const PipelineStats& pipeline = stats.pipeline;
  for (std::size_t c = 0; c < pipeline.cameras.size() && c < camera_ids.size(); ++c) {
    if (!pipeline.cameras[c].error.empty() && !pipeline.cameras[c].failed_at_start) {
      messages.push_back("camera " + camera_ids[c].str() + ": " + pipeline.cameras[c].error);
    }
  }
  if (pipeline.sink_errors > 0) {
    messages.push_back(fmt::format("{} frame sets could not be recorded: {}", pipeline.sink_errors,
                                   pipeline.sink_error));
  }
  return messages;
}

std::string BriefReport(const CaptureSessionStats& stats, std::size_t num_cameras, double elapsed_s,
                        const std::string& take_dir, bool interrupted) {
  return fmt::format("recorded {} frame sets ({} partial) from {} cameras in {:.1f} s to {}{}",
                     stats.sets_recorded, stats.pipeline.sync.partial_sets, num_cameras, elapsed_s,
                     take_dir, interrupted ? " (interrupted)" : "");
}

}  // namespace mocap::capture
