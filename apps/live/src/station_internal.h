// LiveStation's inside, shared by its parts: the session and preview
// (station_session.cc), the commands (station_commands.cc), the jobs
// (station_jobs.cc) and the status (station_status.cc).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "frame_processor.h"
#include "mocap/capture/capture_session.h"
#include "mocap/capture/marker_detector.h"
#include "mocap/live/job.h"
#include "mocap/live/live_station.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/rigid_body.h"

namespace mocap::live {

using json = nlohmann::json;

enum class Mode { kPreview, kRecording };

// One step of a job: a `mocap` command, what its JSON report is for.
struct JobStep {
  std::string what;                    // "calibrate", "compare", "floor", "reconstruct"
  std::vector<std::string> arguments;  // after the executable
  std::filesystem::path report;        // its stdout
};

struct RunningJob {
  std::string kind;  // "calibrate", "floor", "reconstruct"
  std::string take;
  std::vector<JobStep> steps;
  std::size_t step = 0;
  std::unique_ptr<Job> job;
  std::string state = "running";  // "done", "failed"
  std::string message;
  std::vector<json> reports;  // per finished step
};

// Greyscale thumbnails and static-mask learning, fed on detection threads.
struct FrameTaps {
  std::mutex mutex;
  std::vector<int> thumbnail_for;  // per camera: the client that asked, or -1
  struct Thumbnail {
    int camera = 0;
    int client = -1;
    int width_px = 0, height_px = 0;
    std::vector<std::uint8_t> pixels;
  };
  std::vector<Thumbnail> thumbnails;                                // taken, waiting to be sent
  std::vector<std::optional<capture::StaticMaskLearner>> learners;  // while learning
  int learn_frames = 0;                                             // per camera, to learn from
};

struct LiveStation::Impl {
  Impl(LiveStationOptions station_options, CameraMaker maker);

  Status Prepare();  // the props, the marker set and the rig file
  void AttachServer(LiveServer* attached);
  Status Start();
  void Stop();
  void Post(int client_id, std::string text);
  void PostHello(int client_id);  // sent from the control thread
  void SendHello(int client_id);
  HttpResponse Api(std::string_view path);
  StationCounters Counters() const;

  // Session (station_session.cc); control thread only.
  Status StartSession(Mode mode, const std::string& take);
  Status StopSession();
  Status RestartPreview();
  // Closes the preview and keeps its take as .live/<prefix>-N (for a job).
  Result<std::filesystem::path> KeepPreview(const std::string& prefix);
  Status FinishRecording(bool restart_preview = true);
  void SetRig(calib::Rig new_rig, const std::filesystem::path& file);
  std::unique_ptr<FrameSetup> MakeFrameSetup() const;
  void OnFrame(const capture::Frame& frame, const capture::FrameDetections& detections);
  void SendThumbnails();
  void FinishMaskLearning();

  // Commands (station_commands.cc).
  void ControlLoop();
  void Handle(int client_id, const std::string& text);
  Result<std::string> Run(const std::string& command, const json& message, int client_id);
  Result<std::string> CameraCommand(const json& message);
  Result<std::string> SceneCommand(const json& message);
  Result<std::string> RecordCommand(const json& message);

  // Jobs (station_jobs.cc).
  Result<std::string> StartJob(RunningJob job);
  void PollJob();
  void FinishJob();
  Result<std::string> Calibrate();
  Result<std::string> SetFloor();
  void PollFloor();  // a floor asked for before the L-frame was filmed long enough
  Result<std::string> SaveRig();
  Result<std::string> Reconstruct(const std::string& take);

  // Rigid bodies and streams (station_rigid_bodies.cc).
  Status PrepareRigidBodies();
  void AddRigidBodySetup(FrameSetup* setup) const;
  json RigidBodiesJson() const;
  Result<std::string> RigidBodyCommand(const std::string& command, const json& message,
                                       int client_id);
  void PollStaticCapture();
  Status SaveRigidBodies(reconstruct::RigidBodySet next);
  json StreamsJson() const;

  // Status (station_status.cc).
  json StatusJson();
  json CamerasJson(const capture::PipelineStats& pipeline,
                   std::chrono::steady_clock::time_point now, std::vector<std::string>* warnings);
  json CoverageJson() const;
  json JobJson() const;
  void AddServerJson(json* status) const;
  void BroadcastStatus();
  void Broadcast(const json& message);
  void AddEvent(std::string warning);  // shown among the warnings for 10 s
  void Reply(int client_id, const json& id, bool ok, const std::string& message);

  LiveStationOptions options;
  CameraMaker make_cameras;
  LiveServer* server = nullptr;
  std::filesystem::path live_dir;  // sessions/.live
  std::optional<reconstruct::MarkerSet> marker_set;
  reconstruct::RigidBodySet rigid_bodies;  // control thread
  std::vector<std::string> rigid_body_problems;
  std::filesystem::path rigid_bodies_path;  // <sessions>/rigidbodies.yaml
  std::optional<std::string> defining;      // a body being captured
  int defining_client = -1;
  std::filesystem::path rig_file;  // the station's rig on disk (for jobs)
  std::filesystem::path true_rig_file;
  int wand_markers = 3;  // from the wand file

  std::thread control;
  std::mutex queue_mutex;
  std::condition_variable queue_wake;
  std::deque<std::pair<int, std::string>> queue;
  struct CommandBudget {  // per client, under queue_mutex
    double tokens = 100.0;
    std::chrono::steady_clock::time_point at = std::chrono::steady_clock::now();
    std::chrono::steady_clock::time_point told;
  };
  std::map<int, CommandBudget> budgets;
  std::vector<int> hellos;  // clients waiting for their hello
  // The last status, for a client that just came and GET /api/status (the
  // server's threads read it).
  mutable std::mutex status_mutex;
  std::shared_ptr<const std::string> last_status_text;
  bool stopping = false;
  bool started = false;

  FrameProcessor frames;
  std::shared_ptr<FrameTaps> taps = std::make_shared<FrameTaps>();

  // The control thread's own.
  std::unique_ptr<capture::CaptureSession> session;
  Mode mode = Mode::kPreview;
  std::string scene;
  std::string take;  // recording
  std::chrono::steady_clock::time_point session_started;
  std::uint32_t loop = 0;
  int kept = 0;  // previews kept for jobs
  capture::DetectorOptions detector;
  double exposure_us = 0.0;
  std::vector<capture::StaticMask> masks;
  std::optional<std::filesystem::path> wand_rig_file, floor_rig_file;
  bool rig_saved = false;
  bool floor_pending = false;
  std::optional<RunningJob> job;
  json last_calibration, last_floor;
  std::vector<std::int64_t> last_frames;  // per camera, at the last status
  std::vector<std::int64_t> last_clock_jumps;
  std::vector<std::int64_t> last_late;
  std::vector<double> fps;
  std::chrono::steady_clock::time_point last_status;
  std::chrono::steady_clock::time_point last_fps_at;  // the frame counts' instant
  std::vector<std::string> events;                    // warnings that stay a while (clock jump)
  std::chrono::steady_clock::time_point events_until;

  std::atomic<std::int64_t> commands{0}, bad_commands{0}, preview_restarts{0};
  // Pipeline totals: sessions before this one, and this one as of the last status.
  std::int64_t frames_before = 0, drops_before = 0;
  std::atomic<std::int64_t> pipeline_frames{0}, pipeline_drops{0};
  std::atomic<std::int64_t> masked_px{0};
  mutable std::mutex rig_mutex;  // rig and hello, read by the server's threads
  calib::Rig rig;
};

}  // namespace mocap::live
