#include "mocap/live/live_station.h"

#include <fmt/format.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "frame_processor.h"
#include "mocap/core/file_io.h"
#include "station_internal.h"
#include "station_messages.h"

namespace mocap::live {

namespace fs = std::filesystem;

Status ValidateTakeName(std::string_view name) {
  if (name.empty() || name.size() > 64) {
    return InvalidArgumentError("take name: 1 to 64 characters, got " +
                                std::to_string(name.size()));
  }
  if (name[0] == '.' || name[0] == '-') {
    return InvalidArgumentError("take name: may not start with '.' or '-'");
  }
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) {
      return InvalidArgumentError(
          "take name: only letters, digits, '_', '-' and '.' (a name, not a path)");
    }
  }
  return Status::Ok();
}

Result<std::unique_ptr<LiveStation>> LiveStation::Create(LiveStationOptions options,
                                                         CameraMaker make_cameras) {
  MOCAP_RETURN_IF_ERROR(calib::ValidateRig(options.rig));
  if (options.sessions_dir.empty()) return InvalidArgumentError("--sessions: no folder given");
  std::error_code error;
  fs::create_directories(options.sessions_dir / ".live", error);
  if (error) {
    return InvalidArgumentError("--sessions " + options.sessions_dir.string() +
                                ": cannot create it: " + error.message());
  }
  if (options.frame_rate_hz <= 0 || options.frame_message_hz <= 0 ||
      options.coverage_samples_needed < 1 || options.frame_queue_sets < 1) {
    return InvalidArgumentError("live station: rates, coverage and queue must be positive");
  }
  auto impl = std::make_unique<Impl>(std::move(options), std::move(make_cameras));
  MOCAP_RETURN_IF_ERROR(impl->Prepare());
  return std::unique_ptr<LiveStation>(new LiveStation(std::move(impl)));
}

LiveStation::LiveStation(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LiveStation::~LiveStation() { Stop(); }

void LiveStation::AttachServer(LiveServer* server) { impl_->AttachServer(server); }
Status LiveStation::Start() { return impl_->Start(); }
void LiveStation::Stop() { impl_->Stop(); }
void LiveStation::OnConnect(int client_id) { impl_->PostHello(client_id); }
void LiveStation::OnMessage(int client_id, std::string_view text) {
  impl_->Post(client_id, std::string(text));
}
void LiveStation::OnDisconnect(int client_id) {
  std::lock_guard lock(impl_->queue_mutex);
  impl_->budgets.erase(client_id);
}
HttpResponse LiveStation::Api(std::string_view path) { return impl_->Api(path); }
StationCounters LiveStation::Counters() const { return impl_->Counters(); }

}  // namespace mocap::live
