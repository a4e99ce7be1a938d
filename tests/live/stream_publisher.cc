// A test program for tests/live/stream_clients_test.py: publishes known
// synthetic frame sets through the real stream outputs (stream.h), for
// independent clients (pyzmq, liblo's oscdump) to check.
//
//   live_stream_publisher [--osc HOST:PORT] [--zmq ENDPOINT] [--frames N] [--rate HZ]
//
// On stdout: one line "output <name>" per output, then "ready". Until a line
// "start" comes on stdin it publishes a warm-up frame set (frame -1) every
// 20 ms: a subscriber that has one knows its subscription is in place (ZeroMQ
// PUB/SUB drops what is sent before). Then frame sets 0..N-1 at HZ; once the
// queues are empty, "done <name> published=P sent=S dropped=D errors=E" per
// output, counting those N frame sets only; then it waits for stdin to close (at most 120 s),
// keeping the sockets open while the client reads, and exits.
//
// Frame set f (the client computes the same, in the same double arithmetic):
//   markers: 1500 if f % 150 == 75 (several OSC bundles), else 20; marker i at
//     (0.01 i + 0.001 f, -0.02 i, 1 + 0.0001 f), label -1 if i % 5 == 4 else i,
//     body i % 4 - 1;
//   bodies k = 0, 1, 2: state (f + k) % 4, markers_used 3 + k, position
//     (0.5 k + 0.001 f, 1 - 0.25 k, 0.002 f), orientation (w, x, y, z) =
//     (1, (f % 100) / 100, 0.5 k, -(f % 50) / 50) / its norm, residual
//     0.0001 k + 1e-6 f;
//   joints j = 0..4 at (0.1 j, 0.001 f, 2 - 0.3 j);
//   exposure_us = now - 1000, complete_us = exposure_us + 700.
// The warm-up frame set is frame set 0's content numbered -1.
#include <poll.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "mocap/live/stream.h"

namespace {

using mocap::live::StreamFrame;
using mocap::live::StreamOutput;

std::shared_ptr<const mocap::live::StreamDescription> Description() {
  auto description = std::make_shared<mocap::live::StreamDescription>();
  for (int i = 0; i < 1500; ++i) {
    char name[16];
    std::snprintf(name, sizeof(name), "M%04d", i);
    description->marker_names.emplace_back(name);
  }
  description->body_names = {"wand", "head", "hand"};
  description->joint_names = {"hips", "spine", "neck", "head", "l_hand"};
  return description;
}

void AddMarkers(std::int64_t f, StreamFrame& frame) {
  const int count = f % 150 == 75 ? 1500 : 20;
  for (int i = 0; i < count; ++i) {
    mocap::live::StreamMarker& marker = frame.markers.emplace_back();
    marker.position_m = {i * 0.01 + f * 0.001, -i * 0.02, 1.0 + f * 0.0001};
    marker.label = i % 5 == 4 ? -1 : i;
    marker.body = i % 4 - 1;
  }
}

void AddBodies(std::int64_t f, StreamFrame& frame) {
  for (int k = 0; k < 3; ++k) {
    mocap::live::StreamRigidBody& body = frame.bodies.emplace_back();
    body.id = k;
    body.state = static_cast<int>((f + k) % 4);
    body.markers_used = 3 + k;
    body.position_m = {k * 0.5 + f * 0.001, 1.0 - k * 0.25, 0.002 * f};
    const double w = 1.0;
    const double x = static_cast<double>(f % 100) / 100.0;
    const double y = 0.5 * k;
    const double z = static_cast<double>(-(f % 50)) / 50.0;
    const double norm = std::sqrt(w * w + x * x + y * y + z * z);
    body.orientation = Eigen::Quaterniond(w / norm, x / norm, y / norm, z / norm);
    body.residual_m = 0.0001 * k + 1e-6 * f;
  }
}

std::shared_ptr<StreamFrame> Synthetic(
    std::int64_t f, const std::shared_ptr<const mocap::live::StreamDescription>& description) {
  auto frame = std::make_shared<StreamFrame>();
  frame->frame = f;
  frame->exposure_us = mocap::live::MonotonicMicros() - 1000;
  frame->complete_us = frame->exposure_us + 700;
  AddMarkers(f, *frame);
  AddBodies(f, *frame);
  for (int j = 0; j < 5; ++j) {
    mocap::live::StreamJoint& joint = frame->joints.emplace_back();
    joint.id = j;
    joint.position_m = {j * 0.1, f * 0.001, 2.0 - j * 0.3};
  }
  frame->description = description;
  return frame;
}

enum class Input { kLine, kTimeout, kClosed };

// The next line on stdin, waiting at most `timeout_ms`.
Input ReadLine(int timeout_ms, std::string* line) {
  static std::string pending;
  for (;;) {
    const std::size_t end = pending.find('\n');
    if (end != std::string::npos) {
      *line = pending.substr(0, end);
      pending.erase(0, end + 1);
      return Input::kLine;
    }
    pollfd in{STDIN_FILENO, POLLIN, 0};
    if (poll(&in, 1, timeout_ms) <= 0) return Input::kTimeout;
    char buffer[256];
    const ssize_t got = read(STDIN_FILENO, buffer, sizeof(buffer));
    if (got <= 0) return Input::kClosed;
    pending.append(buffer, static_cast<std::size_t>(got));
  }
}

void Publish(const std::vector<std::unique_ptr<StreamOutput>>& outputs,
             const std::shared_ptr<const StreamFrame>& frame) {
  for (const auto& output : outputs) output->Publish(frame);
}

bool WaitUntilSent(const std::vector<std::unique_ptr<StreamOutput>>& outputs) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (const auto& output : outputs) {
    for (;;) {
      const mocap::live::StreamCounters c = output->Counters();
      if (c.sent + c.dropped + c.errors == c.published) break;
      if (std::chrono::steady_clock::now() > until) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  return true;
}

// Publishes warm-up frame sets until "start" comes; false when stdin closes.
bool WarmUp(const std::vector<std::unique_ptr<StreamOutput>>& outputs,
            const std::shared_ptr<const mocap::live::StreamDescription>& description) {
  std::string line;
  for (;;) {
    const std::shared_ptr<StreamFrame> warm_up = Synthetic(0, description);
    warm_up->frame = -1;
    Publish(outputs, warm_up);
    const Input input = ReadLine(20, &line);
    if (input == Input::kClosed) return false;
    if (input == Input::kLine && line == "start") return true;
  }
}

int Run(const std::vector<std::unique_ptr<StreamOutput>>& outputs, int frames, double rate_hz) {
  for (const auto& output : outputs) std::printf("output %s\n", output->name().c_str());
  std::printf("ready\n");
  std::fflush(stdout);
  const auto description = Description();
  if (!WarmUp(outputs, description) || !WaitUntilSent(outputs)) return 1;
  std::vector<mocap::live::StreamCounters> before;
  for (const auto& output : outputs) before.push_back(output->Counters());
  // A camera's pace: after a stall (a loaded machine) the schedule moves on
  // rather than catching up in a burst.
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / rate_hz));
  auto next = std::chrono::steady_clock::now();
  for (int f = 0; f < frames; ++f) {
    std::this_thread::sleep_until(next);
    next = std::max(next + period, std::chrono::steady_clock::now());
    Publish(outputs, Synthetic(f, description));
  }
  const bool sent = WaitUntilSent(outputs);
  for (std::size_t i = 0; i < outputs.size(); ++i) {  // the counts of frame sets 0..N-1 only
    const mocap::live::StreamCounters c = outputs[i]->Counters();
    std::printf("done %s published=%lld sent=%lld dropped=%lld errors=%lld\n",
                outputs[i]->name().c_str(),
                static_cast<long long>(c.published - before[i].published),
                static_cast<long long>(c.sent - before[i].sent),
                static_cast<long long>(c.dropped - before[i].dropped),
                static_cast<long long>(c.errors - before[i].errors));
  }
  std::fflush(stdout);
  std::string line;
  while (ReadLine(120'000, &line) == Input::kLine) {
  }
  return sent ? 0 : 1;
}

bool Add(mocap::Result<std::unique_ptr<StreamOutput>> output,
         std::vector<std::unique_ptr<StreamOutput>>& outputs) {
  if (!output.ok()) {
    std::fprintf(stderr, "%s\n", output.status().ToString().c_str());
    return false;
  }
  outputs.push_back(std::move(output).value());
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("Publishes known synthetic frame sets to OSC and ZeroMQ (a test program)");
  std::string osc;
  std::string zmq;
  int frames = 600;
  double rate_hz = 200.0;
  app.add_option("--osc", osc, "HOST:PORT");
  app.add_option("--zmq", zmq, "ZeroMQ endpoint to bind, e.g. tcp://127.0.0.1:*");
  app.add_option("--frames", frames, "frame sets to publish after \"start\"")
      ->check(CLI::PositiveNumber);
  app.add_option("--rate", rate_hz, "frame sets a second")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  std::vector<std::unique_ptr<StreamOutput>> outputs;
  if (!osc.empty() && !Add(mocap::live::MakeOscOutput(osc), outputs)) return 2;
  if (!zmq.empty() && !Add(mocap::live::MakeZmqOutput(zmq), outputs)) return 2;
  return Run(outputs, frames, rate_hz);
}
