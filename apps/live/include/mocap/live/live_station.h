// The station behind the live console: one capture session at a time
// (a looping preview, or a take being recorded), real-time reconstruction of
// every frame set for the browsers, the wand's coverage, and the guided
// calibration, floor and reconstruction jobs. Commands arrive from the
// server's threads and run in order on the station's control thread; frame
// sets are processed on a thread of their own, so neither a browser nor a
// job ever holds the capture pipeline.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/calib/rig.h"
#include "mocap/capture/frame_source.h"
#include "mocap/core/status.h"
#include "mocap/live/live_server.h"
#include "mocap/live/stream.h"

namespace mocap::live {

struct LiveStationOptions {
  bool simulator = true;               // scenes can be switched (wand, lframe, performer)
  std::string source = "sim";          // as given to --source, for the page
  calib::Rig rig;                      // what reconstruction uses until a new rig is saved
  std::optional<calib::Rig> true_rig;  // simulator: the rig it films, to grade calibration
  std::filesystem::path sessions_dir;  // takes, the preview and the rigs live here
  std::filesystem::path mocap_binary;  // runs the calibration and reconstruction jobs
  // The props and the performer's marker set ("": none; the simulator's
  // are written by `mocap simulate` at start when empty).
  std::filesystem::path wand_file, lframe_file, markerset_file;
  // Rigid bodies, the first there is of: rigid_bodies_file (given by the
  // user: bodies defined or removed in the console are saved to it), a
  // replayed take's own (read only), <sessions>/rigidbodies.yaml (where they
  // are saved otherwise), the default (the simulator's props); "" for none.
  std::filesystem::path rigid_bodies_file, take_rigid_bodies_file, default_rigid_bodies_file;
  // Where every frame set goes out besides the console (docs/streams.md):
  // OSC, ZeroMQ (MakeOscOutput, MakeZmqOutput, in mocap_live_streams).
  std::vector<std::shared_ptr<StreamOutput>> outputs;
  double frame_rate_hz = 120.0;
  std::string scene = "performer";  // the simulator's first scene
  // Wand frames (every wand marker seen) a camera needs before "Calibrate".
  int coverage_samples_needed = 1500;
  double frame_message_hz = 60.0;  // frames sent to each browser, at most per second
  double set_timeout_s = 0.005;    // how long a frame set waits for a late camera
  int frame_queue_sets = 8;        // sets waiting for the console's reconstruction
};

// The cameras for a scene (the simulator's; other sources ignore it), in the
// rig's order, closed. `loop` counts restarts of the preview (a new seed).
using CameraMaker = std::function<Result<std::vector<std::unique_ptr<capture::FrameSource>>>(
    const std::string& scene, std::uint32_t loop)>;

// Letters, digits, '_', '-', '.', 1 to 64 characters, not starting with '.'
// or '-': a take's folder name, never a path.
Status ValidateTakeName(std::string_view name);

struct StationCounters {
  std::int64_t sets_seen = 0;     // frame sets handed to the console
  std::int64_t sets_dropped = 0;  // left out: the console's reconstruction was behind
  std::int64_t frames_sent = 0;   // frame messages broadcast
  std::int64_t commands = 0;      // handled, good or bad
  std::int64_t bad_commands = 0;
  std::int64_t preview_restarts = 0;
  // The capture pipeline's, summed over cameras and sessions so far (as of
  // the last status): frames delivered, and frames dropped (detection
  // behind, or lost on the way: sequence gaps).
  std::int64_t pipeline_frames = 0;
  std::int64_t pipeline_drops = 0;
  std::int64_t masked_px = 0;  // pixels the static masks hide, all cameras
  // From a set leaving the pipeline to its frame message being queued for
  // the browsers, recent sets, microseconds.
  double console_latency_median_us = 0.0;
  double console_latency_p99_us = 0.0;
};

class LiveStation {
 public:
  static Result<std::unique_ptr<LiveStation>> Create(LiveStationOptions options,
                                                     CameraMaker make_cameras);
  ~LiveStation();  // stops
  LiveStation(const LiveStation&) = delete;
  LiveStation& operator=(const LiveStation&) = delete;

  // The server the messages go to; set before Start, outlives the station's
  // Stop.
  void AttachServer(LiveServer* server);
  // Starts the preview and the station's threads.
  Status Start();
  // Ends a recording properly (the take is closed) and stops everything.
  void Stop();

  // From the server's threads.
  void OnConnect(int client_id);
  void OnMessage(int client_id, std::string_view text);
  void OnDisconnect(int client_id);
  HttpResponse Api(std::string_view path);

  StationCounters Counters() const;

  struct Impl;

 private:
  explicit LiveStation(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap::live
