#include "mocap/capture/capture_session.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <thread>

#include "mocap/core/file_io.h"
#include "mocap/core/json_text.h"

namespace mocap::capture {

std::string_view SessionStateName(SessionState state) {
  switch (state) {
    case SessionState::kCreated:
      return "created";
    case SessionState::kConfigured:
      return "configured";
    case SessionState::kRunning:
      return "running";
    case SessionState::kStopped:
      return "stopped";
  }
  return "?";
}

CaptureSession::CaptureSession(std::vector<std::unique_ptr<FrameSource>> cameras)
    : cameras_(std::move(cameras)) {
  for (const auto& camera : cameras_) {
    sources_.push_back(camera.get());
    kinds_.push_back(camera->kind());
    devices_.push_back(camera->device());
  }
}

CaptureSession::~CaptureSession() {
  if (state_ == SessionState::kRunning) {
    (void)Stop();
  } else if (state_ == SessionState::kConfigured) {
    // Configured, never started: close the take so it does not read as killed.
    (void)recording_->Close();
    if (frames_) (void)frames_->Close();
    const PipelineStats stats = pipeline_->Stats();
    WriteCameraReport(&stats);
  }
}

Status CaptureSession::Require(SessionState wanted, std::string_view call) const {
  if (state_ == wanted) return Status::Ok();
  return FailedPreconditionError("capture session: " + std::string(call) + " needs a " +
                                 std::string(SessionStateName(wanted)) + " session, this one is " +
                                 std::string(SessionStateName(state_)));
}

Status CaptureSession::Configure(CaptureSessionConfig config) {
  MOCAP_RETURN_IF_ERROR(Require(SessionState::kCreated, "Configure"));
  if (config.session.cameras.size() != cameras_.size()) {
    return InvalidArgumentError("capture session: " + std::to_string(cameras_.size()) +
                                " cameras but " + std::to_string(config.session.cameras.size()) +
                                " in the session info");
  }
  for (std::size_t c = 0; c < cameras_.size(); ++c) {
    if (config.session.cameras[c].id != cameras_[c]->id()) {
      return InvalidArgumentError("capture session: camera " + std::to_string(c) + " is " +
                                  cameras_[c]->id().str() + ", the session info says " +
                                  config.session.cameras[c].id.str());
    }
  }
  config_ = std::move(config);
  config_.session.start = HostClock::now();
  MOCAP_ASSIGN_OR_RETURN(recording_, RecordingWriter::Create(config_.take_dir, config_.session));
  if (config_.record_frames) {
    std::vector<CameraId> ids;
    std::size_t max_bytes = 0;
    for (const RecordedCamera& camera : config_.session.cameras) {
      ids.push_back(camera.id);
      max_bytes = std::max(max_bytes, static_cast<std::size_t>(camera.format.width_px) *
                                          static_cast<std::size_t>(camera.format.height_px) * 2);
    }
    // Live: frames the encoder cannot keep up with are left out; sources
    // that are not live wait for it instead, so every frame is kept.
    auto recorder =
        FrameRecorder::Create(config_.take_dir, ids, max_bytes, 32, config_.simulated_time);
    if (!recorder.ok()) {
      (void)recording_->Close();
      return recorder.status();
    }
    frames_ = std::move(recorder).value();
  }
  if (Status s = CreatePipeline(); !s.ok()) {
    (void)recording_->Close();
    if (frames_) (void)frames_->Close();
    WriteCameraReport(nullptr);
    return s;
  }
  // The sources live as long as the pipeline: read what their drivers
  // adjusted now.
  for (const FrameSource* source : sources_) camera_warnings_.push_back(source->warnings());
  state_ = SessionState::kConfigured;
  return Status::Ok();
}

Status CaptureSession::CreatePipeline() {
  PipelineOptions options;
  options.sync.frame_rate_hz = config_.session.nominal_rate_hz;
  options.sync.mode = config_.session.sync;
  options.sync.set_timeout_s = config_.set_timeout_s;
  options.simulated_time = config_.simulated_time;
  options.detector = config_.detector;
  options.static_masks = config_.static_masks;
  FrameRecorder* recorder = frames_.get();
  const HostTime zero = config_.session.start;
  if (recorder != nullptr || config_.frame_observer) {
    options.frame_tap = [recorder, zero, observer = config_.frame_observer](
                            const Frame& frame, const FrameDetections& detections) {
      if (recorder != nullptr)
        recorder->Offer(frame, zero, static_cast<int>(detections.blobs.size()));
      if (observer) observer(frame, detections);
    };
  }
  if (config_.real_cameras) {
    options.continue_without_failed_cameras = true;
    options.exposure_us = config_.exposure_us;
    for (const RecordedCamera& camera : config_.session.cameras) {
      options.camera_formats.push_back(
          {camera.format.width_px, camera.format.height_px, PixelFormat::kGrey8, 0});
    }
  }
  RecordingWriter* recording = recording_.get();
  const std::vector<FrameSetConsumer>* consumers = &consumers_;
  // The sink runs on the pipeline's set thread only.
  MOCAP_ASSIGN_OR_RETURN(pipeline_,
                         CapturePipeline::Create(std::move(cameras_), options,
                                                 [recording, consumers](const FrameSet& set) {
                                                   Status s = recording->Append(set);
                                                   for (const auto& consumer : *consumers)
                                                     consumer(set);
                                                   return s;
                                                 }));
  return Status::Ok();
}

Status CaptureSession::AddConsumer(FrameSetConsumer consumer) {
  if (state_ != SessionState::kCreated && state_ != SessionState::kConfigured) {
    return FailedPreconditionError(
        "capture session: AddConsumer needs a session not yet started, this one is " +
        std::string(SessionStateName(state_)));
  }
  consumers_.push_back(std::move(consumer));
  return Status::Ok();
}

Status CaptureSession::Start() {
  MOCAP_RETURN_IF_ERROR(Require(SessionState::kConfigured, "Start"));
  if (Status s = pipeline_->Start(); !s.ok()) {
    const PipelineStats failed = pipeline_->Stats();
    (void)recording_->Close();
    if (frames_) (void)frames_->Close();
    WriteCameraReport(&failed);
    state_ = SessionState::kStopped;
    return s;
  }
  state_ = SessionState::kRunning;
  return Status::Ok();
}

bool CaptureSession::Wait(std::chrono::nanoseconds timeout) const {
  if (!pipeline_) return false;
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!pipeline_->finished()) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= until) return false;
    std::this_thread::sleep_for(
        std::min<std::chrono::nanoseconds>(until - now, std::chrono::milliseconds(5)));
  }
  return true;
}

Status CaptureSession::Stop() {
  MOCAP_RETURN_IF_ERROR(Require(SessionState::kRunning, "Stop"));
  pipeline_->Stop();
  state_ = SessionState::kStopped;
  const PipelineStats stats = pipeline_->Stats();
  const Status closed = recording_->Close();
  if (frames_) {
    const Status frames_closed = frames_->Close();
    if (!frames_closed.ok()) frames_error_ = frames_closed.ToString();
  }
  WriteCameraReport(&stats);
  return closed;
}

CaptureSessionStats CaptureSession::Statistics() const {
  CaptureSessionStats out;
  if (pipeline_) out.pipeline = pipeline_->Stats();
  if (recording_) {
    out.sets_recorded = recording_->written_sets();
    out.bytes_recorded = recording_->written_bytes();
  }
  if (frames_) {
    out.frames_written = frames_->written();
    out.frames_skipped = frames_->skipped();
    out.frames_failed = frames_->failed();
  }
  out.frames_error = frames_error_;
  return out;
}

// cameras.json: per camera its id, kind, device, status ("ok", "failed at
// start", "failed during take"), error, frames delivered, dropped (gaps in
// its counter: lost on the bus, in the driver or in the pipeline) and
// rejected (delivered but in no set: late or held out), the pipeline's own
// drops among the dropped, the driver's warnings and the synchroniser's view.
void CaptureSession::WriteCameraReport(const PipelineStats* stats) {
  nlohmann::json list = nlohmann::json::array();
  for (std::size_t c = 0; c < config_.session.cameras.size(); ++c) {
    CameraPipelineStats camera;
    CameraSyncStats sync;
    std::int64_t dropped = 0, rejected = 0;
    if (stats != nullptr && c < stats->cameras.size()) {
      camera = stats->cameras[c];
      if (c < stats->sync.cameras.size()) {
        sync = stats->sync.cameras[c];
        dropped = sync.dropped;
        rejected = sync.late + sync.held_out + sync.displaced;
      }
    }
    const std::string status = camera.failed_at_start  ? "failed at start"
                               : !camera.error.empty() ? "failed during take"
                                                       : "ok";
    list.push_back({{"id", config_.session.cameras[c].id.str()},
                    {"kind", c < kinds_.size() ? kinds_[c] : ""},
                    {"device", c < devices_.size() ? devices_[c] : ""},
                    {"status", status},
                    {"error", camera.error},
                    {"frames", camera.frames},
                    {"dropped", dropped},
                    {"rejected", rejected},
                    {"pipeline_drops", camera.queue_drops},
                    {"warnings", c < camera_warnings_.size() ? camera_warnings_[c]
                                                             : std::vector<std::string>{}},
                    {"sync",
                     {{"frames_in_sets", sync.frames_in_sets},
                      {"sets_missed", sync.sets_missed},
                      {"late", sync.late},
                      {"held_out", sync.held_out},
                      {"displaced", sync.displaced},
                      {"out_of_order", sync.out_of_order},
                      {"repeated", sync.repeated},
                      {"realignments", sync.realignments},
                      {"clock_jumps", sync.clock_jumps}}}});
  }
  JsonText json = DumpJson(nlohmann::json{{"version", 1}, {"cameras", list}});
  if (json.repaired_strings > 0) notes_.push_back(RepairedStringsNote(json.repaired_strings));
  const Status written = WriteFileAtomically(config_.take_dir / "cameras.json", json.text);
  if (!written.ok()) notes_.push_back("cameras.json: " + written.ToString());
}

}  // namespace mocap::capture
