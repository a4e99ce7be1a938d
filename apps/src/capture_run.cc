#include "capture_run.h"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli_output.h"
#include "mocap/calib/rig.h"
#include "mocap/capture/capture_report.h"
#include "mocap/capture/capture_session.h"

namespace mocap::apps {
namespace {

std::atomic<bool> g_interrupted{false};
extern "C" void OnInterrupt(int) { g_interrupted.store(true); }

// What the session says once stopped; the exit status.
int Report(const capture::CaptureSession& session, const CaptureArgs& args, const Status& closed,
           double elapsed_s, const calib::Rig& rig) {
  const capture::CaptureSessionStats stats = session.Statistics();
  if (!args.quiet) {
    std::cerr << (isatty(STDERR_FILENO) != 0 ? "\r" : "") << capture::StatusLine(stats, elapsed_s)
              << "\n";
  }
  for (const std::string& message :
       capture::EndOfTakeReport(stats, session.notes(), CameraIds(rig), args.frames)) {
    std::cerr << kCaptureCommand << ": " << message << "\n";
  }
  if (!closed.ok()) return Fail(kCaptureCommand, closed);
  std::cout << capture::BriefReport(stats, rig.cameras.size(), elapsed_s, args.out,
                                    g_interrupted.load())
            << "\n";
  return stats.pipeline.sink_errors > 0 ? kExitError : kExitOk;
}

// Until the take ends (finite sources), Ctrl-C, --duration of wall time for
// real cameras or --sets; the live status line meanwhile.
void WaitForTheTake(const capture::CaptureSession& session, const CaptureArgs& args,
                    std::chrono::steady_clock::time_point started) {
  const bool tty = isatty(STDERR_FILENO) != 0;
  auto last_status = started;
  while (!g_interrupted.load() && !session.Wait(std::chrono::milliseconds(20))) {
    const auto now = std::chrono::steady_clock::now();
    // Real cameras stream until told to stop: --duration of wall time.
    if (IsHardware(args.source) && now - started >= std::chrono::duration<double>(args.duration_s))
      break;
    // A take of a fixed length in frames (QTM's capture period in frames).
    if (args.max_sets > 0 && session.Statistics().pipeline.sets >= args.max_sets) break;
    if (!args.quiet && now - last_status >= std::chrono::milliseconds(tty ? 250 : 1000)) {
      last_status = now;
      const double elapsed_s = std::chrono::duration<double>(now - started).count();
      std::cerr << (tty ? "\r" : "") << capture::StatusLine(session.Statistics(), elapsed_s)
                << (tty ? "" : "\n") << std::flush;
    }
  }
}

}  // namespace

int RunCapture(const CaptureArgs& args) {
  auto setup = SetUpCapture(args);
  if (!setup.ok()) return Fail(kCaptureCommand, setup.status());
  const calib::Rig& rig = setup->rig;
  capture::CaptureSession session(std::move(setup->cameras));
  const Status configured = session.Configure(SessionConfig(args, rig, std::move(setup->rig_text)));
  for (const auto& warnings : session.camera_warnings()) {
    for (const std::string& warning : warnings) CaptureWarning(warning);
  }
  if (!configured.ok()) return Fail(kCaptureCommand, configured);
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  const auto started = std::chrono::steady_clock::now();
  if (Status s = session.Start(); !s.ok()) return Fail(kCaptureCommand, s);
  for (const std::string& message :
       capture::FailedAtStartReport(session.Statistics().pipeline, CameraIds(rig))) {
    std::cerr << kCaptureCommand << ": " << message << "\n";
  }
  std::cerr << fmt::format("capturing {} cameras at {:g} fps ({} sync, {}) into {}; Ctrl-C stops\n",
                           rig.cameras.size(), args.fps, args.sync,
                           args.fast ? "as fast as possible" : "real time", args.out);
  WaitForTheTake(session, args, started);
  const Status closed = session.Stop();
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return Report(session, args, closed, elapsed_s, rig);
}

}  // namespace mocap::apps
