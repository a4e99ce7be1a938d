#include "live_setup.h"

#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <random>

#include "mocap/core/text.h"
#include "mocap/live/stream.h"
#include "mocap/simulators/virtual_rig.h"

#ifndef MOCAP_LIVE_WEB_DIR
#define MOCAP_LIVE_WEB_DIR ""
#endif
#ifndef MOCAP_LIVE_VENDOR_DIR
#define MOCAP_LIVE_VENDOR_DIR ""
#endif

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

// `mocap simulate` for one scene's props and truth (no frames), quietly.
Status SimulateProps(const std::string& self, const LiveArgs& args, const std::string& scene,
                     const fs::path& out) {
  std::string command = text::ShellQuote(self) + " simulate";
  command += args.capture.rig_path.empty() ? " --default-rig"
                                           : " --rig " + text::ShellQuote(args.capture.rig_path);
  command += " --scene " + scene + " --seconds 0.1 --no-frames --seed " +
             std::to_string(args.capture.seed) + " --out " + text::ShellQuote(out.string()) +
             " > " + text::ShellQuote((out.string() + ".log")) + " 2>&1";
  std::error_code error;
  fs::remove_all(out, error);
  if (std::system(command.c_str()) != 0) {
    return InternalError("cannot make the simulator's " + scene + " props (see " + out.string() +
                         ".log)");
  }
  return Status::Ok();
}

std::string RandomToken() {
  std::random_device device;  // /dev/urandom
  std::string token;
  for (int i = 0; i < 4; ++i) token += fmt::format("{:08x}", device());
  return token;
}

}  // namespace

Result<live::LiveStationOptions> StationOptions(const LiveArgs& args, const std::string& self) {
  live::LiveStationOptions options;
  options.simulator = args.capture.source == "sim";
  options.source = args.capture.source;
  options.sessions_dir = args.sessions;
  options.mocap_binary = self;
  options.frame_rate_hz = args.capture.fps;
  options.scene = args.capture.scene;
  options.coverage_samples_needed = args.wand_frames;
  options.wand_file = args.wand;
  options.lframe_file = args.lframe;
  options.markerset_file = args.markerset;
  options.rigid_bodies_file = args.rigid_bodies;
  if (!args.osc.empty()) {
    MOCAP_ASSIGN_OR_RETURN(auto osc, live::MakeOscOutput(args.osc));
    options.outputs.push_back(std::move(osc));
  }
  if (!args.zmq.empty()) {
    MOCAP_ASSIGN_OR_RETURN(auto zmq, live::MakeZmqOutput(args.zmq));
    options.outputs.push_back(std::move(zmq));
  }
  CaptureArgs probe = args.capture;  // the rig as `mocap capture` would load it
  probe.duration_s = 0.1;
  probe.fast = true;
  MOCAP_ASSIGN_OR_RETURN(CaptureSetup setup, SetUpCapture(probe));
  options.rig = setup.rig;
  // A replayed take is tracked with the bodies it was recorded with.
  const std::string replay =
      args.capture.source.rfind("replay:", 0) == 0 ? args.capture.source.substr(7) : std::string();
  std::error_code exists_error;
  if (!replay.empty() && fs::exists(fs::path(replay) / "rigidbodies.yaml", exists_error)) {
    options.take_rigid_bodies_file = fs::path(replay) / "rigidbodies.yaml";
  }
  // A replay decodes every camera's images as it goes: a frame set waits
  // longer for its last camera than live cameras' would (a slow machine
  // then lags behind real time instead of losing cameras from sets).
  if (!replay.empty()) options.set_timeout_s = 0.05;
  if (!options.simulator) return options;
  options.true_rig = setup.rig;
  std::error_code error;
  const fs::path live = fs::path(args.sessions) / ".live";
  fs::create_directories(live, error);
  if (error) return InvalidArgumentError("--sessions " + args.sessions + ": " + error.message());
  if (options.wand_file.empty()) {
    MOCAP_RETURN_IF_ERROR(SimulateProps(self, args, "wand", live / "props_wand"));
    options.wand_file = live / "props_wand" / "wand.yaml";
  }
  if (options.lframe_file.empty()) {
    MOCAP_RETURN_IF_ERROR(SimulateProps(self, args, "lframe", live / "props_lframe"));
    options.lframe_file = live / "props_lframe" / "lframe.yaml";
  }
  if (options.markerset_file.empty()) {
    MOCAP_RETURN_IF_ERROR(SimulateProps(self, args, "performer", live / "props_performer"));
    options.markerset_file = live / "props_performer" / "markerset.yaml";
  }
  // The drones of the props scene, tracked in every scene (they are only
  // in that one).
  MOCAP_RETURN_IF_ERROR(SimulateProps(self, args, "props", live / "props_props"));
  options.default_rigid_bodies_file = live / "props_props" / "rigidbodies.yaml";
  return options;
}

live::CameraMaker CameraMakerFor(const LiveArgs& args) {
  return [args](const std::string& scene,
                std::uint32_t loop) -> Result<std::vector<std::unique_ptr<capture::FrameSource>>> {
    CaptureArgs capture = args.capture;
    capture.scene = scene;
    capture.seed = args.capture.seed + loop;  // each pass of the wand is another path
    // The drones' flight is planned whole (and held in memory): a minute
    // a pass, each pass another path.
    const bool props = scene == "props" || scene == "props-twins";
    capture.duration_s = scene == "wand"     ? args.wand_s
                         : scene == "lframe" ? 30.0
                         : props             ? 60.0
                                             : 1000.0;
    capture.fast = false;  // the console is live: the simulator runs in real time
    MOCAP_ASSIGN_OR_RETURN(CaptureSetup setup, SetUpCapture(capture));
    return std::move(setup.cameras);
  };
}

Result<live::LiveServerOptions> ServerOptions(const LiveArgs& args) {
  live::LiveServerOptions options;
  options.listen_address = args.listen;
  options.port = args.port;
  if (args.listen != "127.0.0.1") options.token = RandomToken();
  options.web_dir = args.web_dir.empty() ? fs::path(MOCAP_LIVE_WEB_DIR) : fs::path(args.web_dir);
  options.vendor_dir =
      args.vendor_dir.empty() ? fs::path(MOCAP_LIVE_VENDOR_DIR) : fs::path(args.vendor_dir);
  MOCAP_RETURN_IF_ERROR(live::ValidateLiveServerOptions(options));
  return options;
}

}  // namespace mocap::apps
