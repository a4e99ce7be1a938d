// The station's control thread: commands from the page, in order, one at a
// time; the preview loop; the status twice a second; the jobs.
#include <fmt/format.h>

#include <algorithm>
#include <iterator>
#include <opencv2/imgcodecs.hpp>

#include "mocap/core/file_io.h"
#include "station_internal.h"
#include "station_messages.h"

namespace mocap::live {

namespace fs = std::filesystem;

namespace {

constexpr auto kStatusPeriod = std::chrono::milliseconds(500);
constexpr std::size_t kMaxQueuedCommands = 256;
constexpr double kCommandsPerSecond = 50.0;  // per client; a person clicks far fewer
constexpr double kCommandBurst = 100.0;
// The simulator's scenes, as the page offers them.
const char* const kSimulatorScenes[] = {"wand", "lframe", "props", "props-twins", "performer"};

json SimulatorScenes() {
  json scenes = json::array();
  for (const char* scene : kSimulatorScenes) scenes.push_back(scene);
  return scenes;
}

bool IsSimulatorScene(const json& value) {
  return value.is_string() && std::find(std::begin(kSimulatorScenes), std::end(kSimulatorScenes),
                                        value.get<std::string>()) != std::end(kSimulatorScenes);
}

std::string Base64(const std::vector<unsigned char>& bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = bytes[i] << 16 | bytes[i + 1] << 8 | bytes[i + 2];
    for (int k = 3; k >= 0; --k) out += kAlphabet[(v >> (6 * k)) & 63];
  }
  if (i < bytes.size()) {
    const unsigned v = bytes[i] << 16 | (i + 1 < bytes.size() ? bytes[i + 1] << 8 : 0);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

}  // namespace

Status LiveStation::Impl::Start() {
  if (started) return FailedPreconditionError("live station: already started");
  frames.SetShowLabels(scene == "performer" || !options.simulator);
  frames.SetCoverageActive(scene == "wand" || !options.simulator);
  frames.SetSetup(MakeFrameSetup());
  frames.Start();
  {
    std::lock_guard lock(taps->mutex);
    taps->thumbnail_for.assign(rig.cameras.size(), -1);
  }
  if (Status s = StartSession(Mode::kPreview, ""); !s.ok()) {
    frames.Stop();
    return s;
  }
  started = true;
  control = std::thread([this] { ControlLoop(); });
  return Status::Ok();
}

void LiveStation::Impl::Stop() {
  if (!started) return;
  {
    std::lock_guard lock(queue_mutex);
    stopping = true;
  }
  queue_wake.notify_one();
  if (control.joinable()) control.join();
  if (job && job->job) job->job->Kill();
  job.reset();
  if (mode == Mode::kRecording) {
    (void)FinishRecording(/*restart_preview=*/false);  // the take is closed and summarised
  }
  (void)StopSession();
  frames.Stop();
  started = false;
}

void LiveStation::Impl::Post(int client_id, std::string text) {
  bool refused = false, tell = false;
  {
    std::lock_guard lock(queue_mutex);
    // A client flooding commands is refused, not queued: a command budget
    // per client that refills at kCommandsPerSecond, and a bound on all.
    CommandBudget& budget = budgets[client_id];
    const auto now = std::chrono::steady_clock::now();
    budget.tokens = std::min(
        kCommandBurst, budget.tokens + kCommandsPerSecond *
                                           std::chrono::duration<double>(now - budget.at).count());
    budget.at = now;
    if (budget.tokens >= 1.0 && queue.size() < kMaxQueuedCommands) {
      budget.tokens -= 1.0;
      queue.emplace_back(client_id, std::move(text));
    } else {
      refused = true;
      tell = now - budget.told >= std::chrono::seconds(1);  // one reply a second, not one each
      if (tell) budget.told = now;
    }
  }
  if (refused) {
    bad_commands.fetch_add(1);
    if (tell) {
      Reply(client_id, nullptr, false,
            fmt::format("too many commands: at most {:g} a second, the rest refused",
                        kCommandsPerSecond));
    }
    return;
  }
  queue_wake.notify_one();
}

void LiveStation::Impl::PostHello(int client_id) {
  {
    std::lock_guard lock(queue_mutex);
    hellos.push_back(client_id);
  }
  queue_wake.notify_one();
}

void LiveStation::Impl::ControlLoop() {
  last_status = std::chrono::steady_clock::now();
  for (;;) {
    std::optional<std::pair<int, std::string>> next;
    std::vector<int> greet;
    {
      std::unique_lock lock(queue_mutex);
      queue_wake.wait_for(lock, std::chrono::milliseconds(20),
                          [&] { return stopping || !queue.empty() || !hellos.empty(); });
      if (stopping) return;
      greet.swap(hellos);
      if (!queue.empty()) {
        next = std::move(queue.front());
        queue.pop_front();
      }
    }
    for (int client : greet) {
      SendHello(client);
      if (last_status_text) server->Send(client, last_status_text);
      // A page opened (or reloaded) after a solve still shows its reports.
      for (const json* report : {&last_calibration, &last_floor}) {
        if (report->is_object()) {
          server->Send(client, std::make_shared<const std::string>(DumpJson(*report)));
        }
      }
    }
    if (next) Handle(next->first, next->second);
    // A finite source (the simulator's scene, a replay) has ended: a
    // recording is complete, a preview starts again.
    if (session && session->Wait(std::chrono::nanoseconds(0))) {
      const Status s = mode == Mode::kRecording ? FinishRecording() : RestartPreview();
      if (!s.ok()) AddEvent("session: " + s.message());
    }
    if (!session) {  // a failed restart: try again, slowly
      if (const Status s = RestartPreview(); !s.ok()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
      }
    }
    PollJob();
    PollFloor();
    PollStaticCapture();
    SendThumbnails();
    FinishMaskLearning();
    const auto now = std::chrono::steady_clock::now();
    if (now - last_status >= kStatusPeriod) {
      BroadcastStatus();
      last_status = now;
    }
  }
}

void LiveStation::Impl::Handle(int client_id, const std::string& text) {
  commands.fetch_add(1);
  const json message = json::parse(text, nullptr, false);
  if (!message.is_object() || !message.contains("type") || message["type"] != "command" ||
      !message.contains("command") || !message["command"].is_string()) {
    bad_commands.fetch_add(1);
    Reply(client_id, nullptr, false,
          R"(expected {"type":"command","id":N,"command":NAME,...} (docs/live-protocol.md))");
    return;
  }
  const json id = message.contains("id") ? message["id"] : json(nullptr);
  Result<std::string> done = InternalError("command failed");
  try {
    done = Run(message["command"].get<std::string>(), message, client_id);
  } catch (const json::exception& e) {  // a field of the wrong type
    done = InvalidArgumentError(std::string("malformed command: ") + e.what());
  }
  if (!done.ok()) bad_commands.fetch_add(1);
  Reply(client_id, id, done.ok(), done.ok() ? *done : done.status().message());
}

Result<std::string> LiveStation::Impl::SceneCommand(const json& message) {
  if (!options.simulator) return FailedPreconditionError("scene: only the simulator has scenes");
  const json value = message.value("scene", json());
  if (!IsSimulatorScene(value)) {
    return InvalidArgumentError("scene: wand, lframe, props, props-twins or performer");
  }
  if (mode == Mode::kRecording) return FailedPreconditionError("scene: stop the recording first");
  scene = value.get<std::string>();
  floor_pending = false;
  MOCAP_RETURN_IF_ERROR(RestartPreview());
  BroadcastStatus();
  return "scene " + scene;
}

Result<std::string> LiveStation::Impl::Run(const std::string& command, const json& message,
                                           int client_id) {
  if (command == "scene") return SceneCommand(message);
  if (command == "camera") return CameraCommand(message);
  if (command == "record") return RecordCommand(message);
  if (command == "stop") {
    MOCAP_RETURN_IF_ERROR(FinishRecording());
    return std::string("take stopped");
  }
  if (command == "takes") {
    if (server) {
      server->Send(client_id,
                   std::make_shared<const std::string>(
                       DumpJson({{"type", "takes"}, {"takes", TakesJson(options.sessions_dir)}})));
    }
    return std::string("takes");
  }
  if (command == "thumbnail") {
    const json camera = message.value("camera", json());
    std::lock_guard lock(taps->mutex);
    for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
      if (camera.is_string() && rig.cameras[c].id.str() == camera.get<std::string>()) {
        taps->thumbnail_for[c] = client_id;
        return "thumbnail of " + rig.cameras[c].id.str() + " on its way";
      }
    }
    return NotFoundError("thumbnail: no camera " + DumpJson(camera));
  }
  if (command == "mask") {
    if (mode == Mode::kRecording) return FailedPreconditionError("mask: stop the recording first");
    std::lock_guard lock(taps->mutex);
    taps->learners.clear();
    for (const calib::RigCamera& camera : rig.cameras) {
      MOCAP_ASSIGN_OR_RETURN(auto learner,
                             capture::StaticMaskLearner::Create(
                                 {camera.model.width_px(), camera.model.height_px(),
                                  capture::PixelFormat::kGrey8, camera.model.width_px()},
                                 detector));
      taps->learners.emplace_back(std::move(learner));
    }
    taps->learn_frames = static_cast<int>(options.frame_rate_hz);  // about a second
    return std::string("learning the static reflections for 1 s: keep the volume empty");
  }
  if (command == "clear_mask") {
    if (mode == Mode::kRecording)
      return FailedPreconditionError("clear_mask: stop the recording first");
    masks.clear();
    masked_px.store(0);
    MOCAP_RETURN_IF_ERROR(RestartPreview());
    return std::string("masks cleared");
  }
  if (command == "reset_coverage") {
    if (mode == Mode::kRecording)
      return FailedPreconditionError("reset_coverage: stop the recording first");
    MOCAP_RETURN_IF_ERROR(RestartPreview());  // the wave starts again in a new preview take
    return std::string("coverage reset");
  }
  if (command == "subscribe" || command == "define_rigid_body" || command == "remove_rigid_body") {
    return RigidBodyCommand(command, message, client_id);
  }
  if (command == "calibrate") return Calibrate();
  if (command == "floor") return SetFloor();
  if (command == "save_rig") return SaveRig();
  if (command == "reconstruct") {
    const json name = message.value("take", json());
    if (!name.is_string()) return InvalidArgumentError("reconstruct: needs \"take\": NAME");
    return Reconstruct(name.get<std::string>());
  }
  return InvalidArgumentError("unknown command '" + command + "' (docs/live-protocol.md)");
}

Result<std::string> LiveStation::Impl::CameraCommand(const json& message) {
  if (mode == Mode::kRecording) return FailedPreconditionError("camera: stop the recording first");
  // The pipeline applies one detector and one exposure to every camera.
  std::string changed;
  if (message.contains("threshold")) {
    const json& t = message["threshold"];
    capture::DetectorOptions next = detector;
    if (t == "auto") {
      next.threshold_mode = capture::ThresholdMode::kAutomatic;
    } else if (t.is_number() && t.get<double>() >= 1 && t.get<double>() <= 255) {
      next.threshold_mode = capture::ThresholdMode::kFixed;
      next.threshold_dn = t.get<double>();
    } else {
      return InvalidArgumentError("camera: threshold is 1..255 (DN, fixed) or \"auto\"");
    }
    MOCAP_RETURN_IF_ERROR(capture::ValidateDetectorOptions(next));
    detector = next;
    changed += next.threshold_mode == capture::ThresholdMode::kAutomatic
                   ? std::string(" threshold automatic")
                   : fmt::format(" threshold {:g} DN", next.threshold_dn);
  }
  if (message.contains("exposure_us")) {
    const json& e = message["exposure_us"];
    if (!e.is_number() || e.get<double>() < 0 || e.get<double>() > 1e6) {
      return InvalidArgumentError("camera: exposure_us is 0 (the camera's own) .. 1000000");
    }
    exposure_us = e.get<double>();
    changed += fmt::format(" exposure {:g} us", exposure_us);
  }
  if (changed.empty())
    return InvalidArgumentError("camera: nothing to change (threshold, exposure_us)");
  MOCAP_RETURN_IF_ERROR(RestartPreview());
  return "every camera:" + changed +
         (options.simulator && message.contains("exposure_us")
              ? " (the simulator's cameras ignore exposure)"
              : "");
}

Result<std::string> LiveStation::Impl::RecordCommand(const json& message) {
  if (mode == Mode::kRecording) return FailedPreconditionError("record: already recording " + take);
  const json name = message.value("take", json());
  if (!name.is_string()) return InvalidArgumentError("record: needs \"take\": NAME");
  const std::string take_name = name.get<std::string>();
  MOCAP_RETURN_IF_ERROR(ValidateTakeName(take_name));
  std::error_code error;
  if (fs::exists(options.sessions_dir / take_name, error)) {
    return FailedPreconditionError("record: take '" + take_name + "' exists; choose another name");
  }
  {
    std::lock_guard lock(taps->mutex);
    taps->learners.clear();  // a mask is learnt from the preview, not a take
  }
  MOCAP_RETURN_IF_ERROR(StopSession());
  if (Status s = StartSession(Mode::kRecording, take_name); !s.ok()) {
    (void)RestartPreview();
    return s;
  }
  BroadcastStatus();
  return "recording " + take_name;
}

void LiveStation::Impl::SendThumbnails() {
  std::vector<FrameTaps::Thumbnail> ready;
  {
    std::lock_guard lock(taps->mutex);
    ready.swap(taps->thumbnails);
  }
  for (FrameTaps::Thumbnail& thumb : ready) {
    const cv::Mat image(thumb.height_px, thumb.width_px, CV_8UC1, thumb.pixels.data());
    std::vector<unsigned char> png;
    if (!cv::imencode(".png", image, png)) continue;
    if (server == nullptr) continue;
    server->Send(thumb.client, std::make_shared<const std::string>(
                                   DumpJson({{"type", "thumbnail"},
                                             {"camera", rig.cameras[thumb.camera].id.str()},
                                             {"width_px", thumb.width_px},
                                             {"height_px", thumb.height_px},
                                             {"png_base64", Base64(png)}})));
  }
}

void LiveStation::Impl::FinishMaskLearning() {
  std::vector<capture::StaticMask> learned;
  {
    std::lock_guard lock(taps->mutex);
    if (taps->learners.empty()) return;
    for (const auto& learner : taps->learners) {
      if (!learner || learner->frames() < taps->learn_frames) return;  // still learning
    }
    for (const auto& learner : taps->learners) {
      auto mask = learner->Finish();
      if (!mask.ok()) {
        AddEvent("mask: " + mask.status().message());
        taps->learners.clear();
        return;
      }
      learned.push_back(std::move(*mask));
    }
    taps->learners.clear();
  }
  masks = std::move(learned);
  std::int64_t hidden = 0;
  for (const capture::StaticMask& mask : masks) hidden += mask.masked_count();
  masked_px.store(hidden);
  if (mode == Mode::kRecording) return;  // applied when the preview starts again
  if (const Status s = RestartPreview(); !s.ok()) AddEvent("mask: " + s.message());
}

void LiveStation::Impl::SendHello(int client_id) {
  json hello;
  {
    std::lock_guard lock(rig_mutex);
    hello = {{"type", "hello"},
             {"version", 1},
             {"source", options.source},
             {"scene", scene},
             {"scenes", options.simulator ? SimulatorScenes() : json::array()},
             {"rig", RigJson(rig)}};
  }
  AddMarkerSetJson(marker_set ? &*marker_set : nullptr, &hello);
  hello["rigid_bodies"] = RigidBodiesJson();
  hello["schema"] = kStreamSchemaVersion;
  if (server == nullptr) return;
  auto text = std::make_shared<const std::string>(DumpJson(hello));
  if (client_id < 0) {
    server->Broadcast(text);
  } else {
    server->Send(client_id, text);
  }
}

HttpResponse LiveStation::Impl::Api(std::string_view path) {
  // takes/<take>/playback.json, takes/<take>/files/<file>
  HttpResponse response;
  const auto fail = [&](int status, const std::string& message) {
    response.status = status;
    response.body = DumpJson({{"error", message}});
    return response;
  };
  if (path == "status") {  // the last status message, for programs that do not keep a WebSocket
    std::shared_ptr<const std::string> text;
    {
      std::lock_guard lock(status_mutex);
      text = last_status_text;
    }
    if (!text) return fail(503, "no status yet");
    response.body = *text;
    return response;
  }
  if (path.starts_with("calibration/")) {  // the last wand solve's coverage pictures
    const std::string file = SafeRelativePath(path.substr(12));
    if (file.empty() || file.find('/') != std::string::npos || !file.ends_with(".png")) {
      return fail(404, "not found");
    }
    Result<std::string> body =
        ReadInputFile(live_dir / "rig_wand_report" / file, "coverage picture");
    if (!body.ok()) return fail(404, body.status().message());
    response.content_type = "image/png";
    response.body = std::move(*body);
    return response;
  }
  if (!path.starts_with("takes/")) return fail(404, "not found");
  path.remove_prefix(6);
  const std::size_t slash = path.find('/');
  if (slash == std::string_view::npos) return fail(404, "not found");
  const std::string take_name(path.substr(0, slash));
  if (const Status s = ValidateTakeName(take_name); !s.ok()) return fail(400, s.message());
  const fs::path dir = options.sessions_dir / take_name;
  const std::string_view rest = path.substr(slash + 1);
  if (rest == "playback.json") {
    Result<std::string> body = PlaybackJson(dir, take_name);
    if (!body.ok()) return fail(404, body.status().message());
    response.body = std::move(*body);
    return response;
  }
  for (const char* file : {"take.c3d", "take.trc", "take.htr", "rigidbodies.csv"}) {
    if (rest == std::string("files/") + file) {
      Result<std::string> body = ReadInputFile(dir / file, "take file");
      if (!body.ok()) return fail(404, body.status().message());
      response.content_type = "application/octet-stream";
      response.body = std::move(*body);
      response.download_name = fs::path(file).stem() == "take"
                                   ? take_name + fs::path(file).extension().string()
                                   : take_name + "_" + file;
      return response;
    }
  }
  return fail(404, "not found");
}

StationCounters LiveStation::Impl::Counters() const {
  StationCounters c;
  c.sets_seen = frames.sets_seen();
  c.sets_dropped = frames.sets_dropped();
  c.frames_sent = frames.frames_sent();
  c.commands = commands.load();
  c.bad_commands = bad_commands.load();
  c.preview_restarts = preview_restarts.load();
  c.pipeline_frames = pipeline_frames.load();
  c.pipeline_drops = pipeline_drops.load();
  c.masked_px = masked_px.load();
  frames.Latency(&c.console_latency_median_us, &c.console_latency_p99_us);
  return c;
}

}  // namespace mocap::live
