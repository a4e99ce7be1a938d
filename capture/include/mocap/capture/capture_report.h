// What a front end of a CaptureSession (`mocap capture`, the live console)
// tells its user: the live status line, the cameras that failed at start,
// and the end-of-take report. Messages come without the front end's name:
// it prefixes each with "<name>: ".
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "mocap/capture/capture_session.h"
#include "mocap/core/ids.h"

namespace mocap::capture {

// One line of live figures: seconds since the start, frame sets (partial
// ones), then per camera its frame rate, blobs per frame, frames dropped
// (queue and sync), worst skew in ms and ERR after an error, then the
// median/p99 latency in ms and the megabytes of detections recorded.
std::string StatusLine(const CaptureSessionStats& stats, double elapsed_s);

// Right after Start: one message per camera that failed at start, then how
// many cameras the take goes on with; nothing when all started.
// `camera_ids` are the session's cameras in session order.
std::vector<std::string> FailedAtStartReport(const PipelineStats& at_start,
                                             const std::vector<CameraId>& camera_ids);

// After Stop, beside the status line: the raw-frame counts and the
// encoder's error (`record_frames`), the session's notes as warnings, the
// cameras that failed during the take, the frame sets that could not be
// recorded.
std::vector<std::string> EndOfTakeReport(const CaptureSessionStats& stats,
                                         const std::vector<std::string>& notes,
                                         const std::vector<CameraId>& camera_ids,
                                         bool record_frames);

// The take in one sentence: "recorded 1200 frame sets (3 partial) from 6
// cameras in 10.0 s to take" (and " (interrupted)").
std::string BriefReport(const CaptureSessionStats& stats, std::size_t num_cameras, double elapsed_s,
                        const std::string& take_dir, bool interrupted);

}  // namespace mocap::capture
