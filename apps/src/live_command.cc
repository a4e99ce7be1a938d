#include "live_command.h"

#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include "cli_args.h"
#include "cli_output.h"
#include "live_setup.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

std::atomic<bool> g_stop{false};
extern "C" void OnStopSignal(int) { g_stop.store(true); }

int RunLive(const LiveArgs& args, const std::string& self) {
  auto station_options = StationOptions(args, self);
  if (!station_options.ok()) return Fail(kLiveCommand, station_options.status());
  auto server_options = ServerOptions(args);
  if (!server_options.ok()) return Fail(kLiveCommand, server_options.status());
  auto station = live::LiveStation::Create(std::move(*station_options), CameraMakerFor(args));
  if (!station.ok()) return Fail(kLiveCommand, station.status());
  live::LiveStation* raw = station->get();
  live::LiveServerHandlers handlers;
  handlers.connected = [raw](int client) { raw->OnConnect(client); };
  handlers.message = [raw](int client, std::string_view text) { raw->OnMessage(client, text); };
  handlers.disconnected = [raw](int client) { raw->OnDisconnect(client); };
  handlers.api = [raw](std::string_view path) { return raw->Api(path); };
  auto server = live::LiveServer::Start(*server_options, std::move(handlers));
  if (!server.ok()) return Fail(kLiveCommand, server.status());
  (*station)->AttachServer(server->get());
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
  if (Status s = (*station)->Start(); !s.ok()) return Fail(kLiveCommand, s);
  // The one line a person (or a test) needs: where to point the browser.
  std::cout << "mocap live: open " << (*server)->Url() << "\n" << std::flush;
  std::cerr << "mocap live: " << args.capture.source << " cameras, takes in "
            << fs::absolute(args.sessions).string() << "; Ctrl-C stops\n";
  while (!g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  (*station)->Stop();  // a take being recorded is closed first
  const live::StationCounters counters = (*station)->Counters();
  std::cerr << "mocap live: stopped; " << counters.sets_seen << " frame sets, "
            << counters.frames_sent << " frame messages, " << counters.sets_dropped
            << " sets the console skipped\n";
  return kExitOk;
}

// Rigid bodies and the streams they go out on (docs/streams.md).
void AddStreamOptions(CLI::App* cmd, LiveArgs* args) {
  cmd->add_option("--rigid-bodies", args->rigid_bodies,
                  "rigid bodies to track (rigidbodies.yaml; default: <sessions>/rigidbodies.yaml, "
                  "on the simulator its props)")
      ->check(InputFile());
  cmd->add_option("--osc", args->osc,
                  "stream every frame set as OSC bundles over UDP to HOST:PORT (docs/streams.md)");
  cmd->add_option("--zmq", args->zmq,
                  "stream every frame set on a ZeroMQ PUB socket bound here, e.g. "
                  "tcp://127.0.0.1:5555 (docs/streams.md)");
}

}  // namespace

void AddLiveCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<LiveArgs>();
  CLI::App* cmd = app.add_subcommand(
      "live",
      "The live console: a capture session with real-time reconstruction, served to a browser "
      "(cameras, 3-D markers and skeleton, guided calibration, takes, health). Prints the "
      "address to open; every asset is served locally. Ctrl-C stops (a take being recorded is "
      "closed first).");
  auto* rig =
      cmd->add_option("--rig", args->capture.rig_path, "rig file (YAML)")->check(InputFile());
  auto* default_rig =
      cmd->add_flag("--default-rig", args->capture.default_rig, "the built-in six-camera rig");
  rig->excludes(default_rig);
  cmd->add_option("--source", args->capture.source,
                  "sim (the simulator; scenes switch from the page), replay:DIR, v4l2, ps3eye "
                  "or auto")
      ->check(CheckSource)
      ->capture_default_str();
  cmd->add_option("--scene", args->capture.scene, "simulator: the first scene")
      ->check(CLI::IsMember({"wand", "lframe", "props", "props-twins", "performer"}))
      ->capture_default_str();
  cmd->add_option("--port", args->port, "HTTP port (0: any free one)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  cmd->add_option("--listen", args->listen,
                  "address to listen on; anything but 127.0.0.1 needs the token the printed "
                  "address carries")
      ->capture_default_str();
  cmd->add_option("--sessions", args->sessions, "folder of the session's takes and rigs")
      ->capture_default_str();
  cmd->add_option("--fps", args->capture.fps, "frame rate, Hz")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  cmd->add_option("--seed", args->capture.seed, "simulator random seed")->capture_default_str();
  cmd->add_option("--wand-seconds", args->wand_s,
                  "simulator: length of one wand wave before it starts again")
      ->check(CLI::Range(5.0, 3600.0))
      ->capture_default_str();
  cmd->add_option("--wand-frames", args->wand_frames,
                  "frames in which a camera must see the whole wand before Calibrate")
      ->check(CLI::Range(20, 1000000))
      ->capture_default_str();
  cmd->add_option("--wand", args->wand, "wand file (simulator: its own)")->check(InputFile());
  cmd->add_option("--lframe", args->lframe, "L-frame file (simulator: its own)")
      ->check(InputFile());
  cmd->add_option("--markerset", args->markerset,
                  "the performer's marker set, for labels and the skeleton (simulator: its own)")
      ->check(InputFile());
  AddStreamOptions(cmd, args.get());
  cmd->add_option("--exposure-us", args->capture.exposure_us,
                  "real cameras: exposure in microseconds (0: the camera's own)")
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_option("--gain", args->capture.gain, "real cameras: sensor gain (-1 leaves it)")
      ->check(CLI::Range(-1, 100000));
  cmd->add_option("--web-dir", args->web_dir, "the page's folder (default: the installed one)");
  cmd->add_option("--vendor-dir", args->vendor_dir,
                  "the page's npm modules (default: the installed ones)");
  cmd->callback([args, exit_code, rig, default_rig] {
    const bool replay = args->capture.source.rfind("replay:", 0) == 0;
    if (rig->count() == 0 && default_rig->count() == 0 && !replay) {
      std::cerr << "mocap live: error: give --rig RIG.yaml or --default-rig\n";
      *exit_code = kExitUsage;
      return;
    }
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    if (ec) {
      std::cerr << "mocap live: error: cannot find the mocap executable: " << ec.message() << "\n";
      *exit_code = kExitError;
      return;
    }
    *exit_code = RunLive(*args, self.string());
  });
}

}  // namespace mocap::apps
