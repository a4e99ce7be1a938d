// The live console's cost (benchmarks, not timed tests):
//  - BM_FrameSetToMessage: a frame set handed to the console (from the
//    pipeline's set thread) to its `frame` message received by a WebSocket
//    client on loopback: real-time reconstruction of the performer (six
//    1280x1024 cameras, 39 markers), the skeleton, JSON encoding, the
//    client's queue, the socket. Median and 99th percentile, microseconds.
//  - BM_SixCamerasWithConsole: the whole station on the simulator in real
//    time at 120 fps with one browser-like client reading every message:
//    frames the capture pipeline dropped, sets the console skipped.
#include <arpa/inet.h>
#include <benchmark/benchmark.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include "frame_processor.h"
#include "mocap/capture/pipeline.h"
#include "mocap/live/live_server.h"
#include "mocap/live/live_station.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/simulators/calisthenics.h"
#include "mocap/simulators/performer.h"
#include "mocap/simulators/simulated_capture.h"
#include "mocap/simulators/virtual_rig.h"

namespace {

using namespace mocap;
namespace fs = std::filesystem;

live::LiveServerOptions ServerOptions() {
  const fs::path root = fs::temp_directory_path() / "mocap_live_benchmark";
  fs::create_directories(root / "web");
  fs::create_directories(root / "vendor/three/build");
  std::ofstream(root / "web/index.html") << "<html></html>";
  std::ofstream(root / "vendor/three/build/three.module.js") << "export {};";
  live::LiveServerOptions options;
  options.port = 0;
  options.web_dir = root / "web";
  options.vendor_dir = root / "vendor";
  options.client_queue_messages = 1024;
  return options;
}

// A WebSocket client on a plain socket that reads every message and notes
// when each `frame` message (by its set index) arrived.
class ReadingClient {
 public:
  explicit ReadingClient(int port) : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) return;
    const std::string request = "GET /ws HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                                "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                                "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                                "Sec-WebSocket-Version: 13\r\n\r\n";
    if (send(fd_, request.data(), request.size(), 0) < 0) return;
    reader_ = std::thread([this] { Read(); });
  }
  ~ReadingClient() {
    shutdown(fd_, SHUT_RDWR);
    if (reader_.joinable()) reader_.join();
    close(fd_);
  }
  // Arrival of the frame message for set `index`, waiting for it.
  std::optional<HostTime> ArrivalOf(std::int64_t index) {
    std::unique_lock lock(mutex_);
    arrived_.wait_for(lock, std::chrono::seconds(5), [&] { return arrivals_.count(index) > 0; });
    auto it = arrivals_.find(index);
    if (it == arrivals_.end()) return std::nullopt;
    return it->second;
  }
  std::int64_t messages() const { return messages_.load(); }

 private:
  void Read() {
    std::string buffer;
    char chunk[65536];
    bool upgraded = false;
    for (;;) {
      const ssize_t n = recv(fd_, chunk, sizeof chunk, 0);
      if (n <= 0) return;
      buffer.append(chunk, static_cast<std::size_t>(n));
      if (!upgraded) {
        const std::size_t end = buffer.find("\r\n\r\n");
        if (end == std::string::npos) continue;
        buffer.erase(0, end + 4);
        upgraded = true;
      }
      // Server frames: unmasked; 7-, 16- or 64-bit lengths.
      for (;;) {
        if (buffer.size() < 2) break;
        std::size_t length = static_cast<unsigned char>(buffer[1]) & 0x7f, header = 2;
        if (length == 126) {
          if (buffer.size() < 4) break;
          length =
              (static_cast<unsigned char>(buffer[2]) << 8) | static_cast<unsigned char>(buffer[3]);
          header = 4;
        } else if (length == 127) {
          if (buffer.size() < 10) break;
          length = 0;
          for (int i = 0; i < 8; ++i)
            length = (length << 8) | static_cast<unsigned char>(buffer[2 + i]);
          header = 10;
        }
        if (buffer.size() < header + length) break;
        const std::string_view payload(buffer.data() + header, length);
        const auto now = HostClock::now();
        messages_.fetch_add(1);
        if (payload.starts_with(R"({"type":"frame","frame":)")) {
          const std::int64_t index = std::atoll(payload.data() + 24);
          std::lock_guard lock(mutex_);
          arrivals_[index] = now;
          arrived_.notify_all();
        }
        buffer.erase(0, header + length);
      }
    }
  }

  int fd_;
  std::thread reader_;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::map<std::int64_t, HostTime> arrivals_;
  std::atomic<std::int64_t> messages_{0};
};

reconstruct::MarkerSet PerformerMarkerSet(const simulators::Performer& performer) {
  reconstruct::MarkerSet set;
  set.name = "performer";
  set.skeleton = performer.skeleton;
  for (const auto& m : performer.markers) {
    set.markers.push_back({m.name, m.segment, m.offset_in_segment_m, m.diameter_m});
  }
  return set;
}

// The performer's first seconds through the pipeline, as frame sets.
std::vector<capture::FrameSet> CaptureSets(const calib::Rig& rig, double seconds) {
  simulators::SimulatedCaptureOptions sim;
  sim.scene = simulators::StandardScene::kPerformer;
  sim.duration_s = seconds;
  auto cameras = simulators::MakeSimulatedCaptureCameras(rig, sim);
  std::vector<capture::FrameSet> sets;
  if (!cameras.ok()) return sets;
  std::mutex mutex;
  capture::PipelineOptions options;
  options.simulated_time = true;
  auto pipeline = capture::CapturePipeline::Create(std::move(*cameras), options,
                                                   [&](const capture::FrameSet& set) {
                                                     std::lock_guard lock(mutex);
                                                     sets.push_back(set);
                                                     return Status::Ok();
                                                   });
  if (!pipeline.ok() || !(*pipeline)->Start().ok()) return sets;
  while (!(*pipeline)->finished()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  (*pipeline)->Stop();
  return sets;
}

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  return values[std::min(values.size() - 1, static_cast<std::size_t>(p * values.size()))];
}

void BM_FrameSetToMessage(benchmark::State& state) {
  const calib::Rig rig = *simulators::MakeVirtualRig();
  // The routine's performer, as the simulator dresses it (seed 1).
  auto routine = simulators::MakeCalisthenicsRoutine({});
  if (!routine.ok()) {
    state.SkipWithError("no routine");
    return;
  }
  auto performer = simulators::MakePerformer(routine->motion.skeleton(), routine->motion.up_axis());
  const std::vector<capture::FrameSet> sets = CaptureSets(rig, 3.0);
  if (sets.empty() || !performer.ok()) {
    state.SkipWithError("no frame sets");
    return;
  }
  auto server = live::LiveServer::Start(ServerOptions(), {});
  if (!server.ok()) {
    state.SkipWithError(server.status().ToString().c_str());
    return;
  }
  ReadingClient client((*server)->port());
  while ((*server)->Stats().clients.empty())
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  live::FrameProcessor frames(8, 1e6);  // every set becomes a message
  frames.set_server(server->get());
  auto setup = std::make_unique<live::FrameSetup>();
  for (const auto& camera : rig.cameras) {
    setup->camera_ids.push_back(camera.id.str());
    setup->image_sizes_px.emplace_back(camera.model.width_px(), camera.model.height_px());
  }
  const reconstruct::MarkerSet set = PerformerMarkerSet(*performer);
  setup->reconstructor.emplace(*reconstruct::RealtimeReconstructor::Create(rig, set, {}));
  setup->skeleton.emplace(set);
  frames.SetSetup(std::move(setup));
  frames.Start();
  std::vector<double> latencies_us;
  std::size_t next = 0;
  for (auto _ : state) {
    const capture::FrameSet& frame_set = sets[next++ % sets.size()];
    const HostTime ready = HostClock::now();
    frames.Offer(frame_set, ready);
    const auto arrival = client.ArrivalOf(frame_set.index);
    if (arrival)
      latencies_us.push_back(std::chrono::duration<double, std::micro>(*arrival - ready).count());
    if (next % sets.size() == 0) break;  // one pass: set indices stay unique
  }
  frames.Stop();
  state.counters["median_us"] = Percentile(latencies_us, 0.5);
  state.counters["p99_us"] = Percentile(latencies_us, 0.99);
  state.counters["sets"] = static_cast<double>(latencies_us.size());
  state.counters["dropped"] = static_cast<double>(frames.sets_dropped());
}
BENCHMARK(BM_FrameSetToMessage)->Iterations(300)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_SixCamerasWithConsole(benchmark::State& state) {
  const calib::Rig rig = *simulators::MakeVirtualRig();
  const double seconds = 10.0;
  live::StationCounters counters;
  std::int64_t received = 0;
  for (auto _ : state) {
    live::LiveStationOptions options;
    options.rig = rig;
    options.sessions_dir = fs::temp_directory_path() / "mocap_live_benchmark_sessions";
    fs::remove_all(options.sessions_dir);
    options.mocap_binary = "/bin/false";
    options.scene = "performer";
    live::CameraMaker cameras = [&](const std::string&, std::uint32_t) {
      simulators::SimulatedCaptureOptions sim;
      sim.scene = simulators::StandardScene::kPerformer;
      sim.duration_s = 1000.0;
      sim.real_time = true;
      return simulators::MakeSimulatedCaptureCameras(rig, sim);
    };
    auto station = live::LiveStation::Create(options, cameras);
    if (!station.ok()) {
      state.SkipWithError(station.status().ToString().c_str());
      return;
    }
    live::LiveStation* raw = station->get();
    live::LiveServerHandlers handlers;
    handlers.connected = [raw](int client) { raw->OnConnect(client); };
    auto server = live::LiveServer::Start(ServerOptions(), handlers);
    if (!server.ok()) {
      state.SkipWithError(server.status().ToString().c_str());
      return;
    }
    (*station)->AttachServer(server->get());
    if (!(*station)->Start().ok()) {
      state.SkipWithError("station did not start");
      return;
    }
    ReadingClient client((*server)->port());
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    (*station)->Stop();
    counters = (*station)->Counters();
    received = client.messages();
  }
  state.counters["pipeline_frames"] = static_cast<double>(counters.pipeline_frames);
  state.counters["pipeline_drops"] = static_cast<double>(counters.pipeline_drops);
  state.counters["console_sets"] = static_cast<double>(counters.sets_seen);
  state.counters["console_skipped"] = static_cast<double>(counters.sets_dropped);
  state.counters["messages_received"] = static_cast<double>(received);
  state.counters["console_p99_us"] = counters.console_latency_p99_us;
}
BENCHMARK(BM_SixCamerasWithConsole)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
