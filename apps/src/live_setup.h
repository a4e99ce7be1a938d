// What `mocap live` wires together: the station's options from the command
// line (the rig, the props, the sessions folder) and the cameras for each
// scene, from the same setup `mocap capture` uses.
#pragma once

#include <cstdint>
#include <string>

#include "capture_run.h"
#include "mocap/core/status.h"
#include "mocap/live/live_server.h"
#include "mocap/live/live_station.h"

namespace mocap::apps {

struct LiveArgs {
  CaptureArgs capture;  // rig, source, fps, seed, device options
  std::string sessions = "sessions";
  std::string listen = "127.0.0.1";
  int port = 8080;
  std::string web_dir;     // "" = the installed page
  std::string vendor_dir;  // "" = the installed node_modules
  std::string wand, lframe, markerset;
  std::string rigid_bodies;  // "": <sessions>/rigidbodies.yaml, else the simulator's props
  std::string osc, zmq;      // stream targets, "" for none
  double wand_s = 60.0;      // simulator: seconds of wand wave before it starts again
  int wand_frames = 1500;    // wand frames each camera needs before "Calibrate"
};

inline constexpr std::string_view kLiveCommand = "mocap live";

// The station's options; on the simulator, the props and the marker set
// are made by `mocap simulate` into <sessions>/.live/ when not given.
Result<live::LiveStationOptions> StationOptions(const LiveArgs& args, const std::string& self);
live::CameraMaker CameraMakerFor(const LiveArgs& args);
Result<live::LiveServerOptions> ServerOptions(const LiveArgs& args);

}  // namespace mocap::apps
