// `mocap capture`'s options and the session it runs with them: the rig, the
// cameras --source names, the session until the take ends, and the report.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/calib/rig.h"
#include "mocap/capture/capture_session.h"
#include "mocap/capture/frame_source.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"

namespace mocap::apps {

struct CaptureArgs {
  std::string rig_path;
  bool default_rig = false;
  std::string source = "sim";
  std::string scene = "performer";
  double duration_s = 10.0;
  std::int64_t max_sets = 0;  // 0: --duration alone ends the take
  double fps = 120.0;
  std::string sync = "hardware";
  double drop_probability = 0.0;
  double set_timeout_ms = 5.0;
  bool fast = false;
  bool quiet = false;
  bool frames = false;
  std::uint32_t seed = 1;
  std::string out;
  // Real cameras.
  double exposure_us = 0.0;
  int gain = -1;
  std::string ps3eye_format = "raw";
};

inline constexpr std::string_view kCaptureCommand = "mocap capture";

// --source names real cameras (v4l2, ps3eye, auto).
bool IsHardware(const std::string& source);
// CLI11 check of --source: "" for sim, replay:DIR, v4l2, ps3eye or auto, else why not.
std::string CheckSource(const std::string& source);
// "mocap capture: warning: ..." on stderr.
void CaptureWarning(const std::string& warning);

// The rig (a file, a replayed take's own, or the built-in one), its text
// for the take, and the cameras --source names in session order (a
// replay's rig keeps only the take's cameras, in the take's order).
struct CaptureSetup {
  calib::Rig rig;
  std::string rig_text;
  std::vector<std::unique_ptr<capture::FrameSource>> cameras;
};
Result<CaptureSetup> SetUpCapture(const CaptureArgs& args);
capture::CaptureSessionConfig SessionConfig(const CaptureArgs& args, const calib::Rig& rig,
                                            std::string rig_text);
std::vector<CameraId> CameraIds(const calib::Rig& rig);

// Runs the session `args` describe (checked by the command line); the exit
// status.
int RunCapture(const CaptureArgs& args);

}  // namespace mocap::apps
