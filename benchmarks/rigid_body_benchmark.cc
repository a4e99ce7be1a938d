// The rigid bodies' cost per frame set: tracking three drones (the real-time
// path, markers already triangulated), finding all three from nothing among
// a performer's markers (the search a lost body costs), and a stream frame
// set encoded for ZeroMQ.
#include <benchmark/benchmark.h>

#include <random>

#include "mocap/live/stream.h"
#include "mocap/reconstruct/rigid_body_take.h"
#include "mocap/testing/props_scene.h"

namespace {

using namespace mocap;

struct Frames {
  reconstruct::RigidBodySet bodies;
  std::vector<std::vector<reconstruct::TrackedPoint>> points;  // per frame set
  std::vector<double> times_s;
};

// Three drones filmed for 2 s, triangulated once, plus `clutter` unrelated
// markers per set (a performer).
const Frames& DroneFrames(int clutter) {
  static std::map<int, Frames> cache;
  auto it = cache.find(clutter);
  if (it != cache.end()) return it->second;
  testing::PropsSceneOptions options;
  options.film.seconds = 2.0;
  auto scene = testing::MakePropsScene(options);
  Frames frames;
  frames.bodies = scene->bodies;
  auto tracker = reconstruct::MarkerTracker::Create(scene->rig, {});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (std::size_t i = 0; i < scene->frames.size(); ++i) {
    std::vector<reconstruct::TrackedPoint> points;
    tracker->Process(scene->frames[i], scene->times_s[i], points);
    for (int c = 0; c < clutter; ++c) {
      reconstruct::TrackedPoint p;
      p.track_id = 1000000 + c;
      p.position_in_world_m = {u(rng), u(rng), 1.0 + 0.6 * u(rng)};
      points.push_back(p);
    }
    frames.points.push_back(std::move(points));
    frames.times_s.push_back(scene->times_s[i]);
  }
  return cache.emplace(clutter, std::move(frames)).first->second;
}

void BM_TrackThreeDrones(benchmark::State& state) {
  const Frames& frames = DroneFrames(static_cast<int>(state.range(0)));
  auto tracker = reconstruct::RigidBodyTracker::Create(frames.bodies);
  std::vector<reconstruct::RigidBodyPose> poses;
  std::size_t i = 0;
  double offset_s = 0.0;
  for (auto _ : state) {
    if (i == frames.points.size()) {  // loop the take on: time goes forwards
      i = 0;
      offset_s += frames.times_s.back() + 1.0;
      tracker->Reset();
    }
    tracker->Process(frames.points[i], {}, offset_s + frames.times_s[i], poses);
    benchmark::DoNotOptimize(poses.data());
    ++i;
  }
  state.SetLabel(std::to_string(state.range(0)) + " other markers");
}
BENCHMARK(BM_TrackThreeDrones)->Arg(0)->Arg(40);

void BM_IdentifyThreeDrones(benchmark::State& state) {
  const Frames& frames = DroneFrames(static_cast<int>(state.range(0)));
  auto tracker = reconstruct::RigidBodyTracker::Create(frames.bodies);
  std::vector<reconstruct::RigidBodyPose> poses;
  for (auto _ : state) {
    tracker->Reset();  // every body lost: each set is a search from nothing
    tracker->Process(frames.points[10], {}, 0.0, poses);
    benchmark::DoNotOptimize(poses.data());
  }
  state.SetLabel(std::to_string(state.range(0)) + " other markers");
}
BENCHMARK(BM_IdentifyThreeDrones)->Arg(0)->Arg(40);

void BM_EncodeZmqFrame(benchmark::State& state) {
  live::StreamFrame frame;
  for (int m = 0; m < 53; ++m) frame.markers.push_back({{0.1 * m, 0.2, 1.0}, m % 40, m / 40});
  for (int b = 0; b < 3; ++b) {
    frame.bodies.push_back(
        {b, 1, 4, {0.1, 0.2, 1.0}, Eigen::Quaterniond(0.5, 0.5, 0.5, 0.5), 0.0002});
  }
  for (int j = 0; j < 20; ++j) frame.joints.push_back({j, {0.0, 0.1 * j, 1.0}});
  std::string out;
  for (auto _ : state) {
    live::EncodeZmqFrame(frame, 123, &out);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_EncodeZmqFrame);

}  // namespace

BENCHMARK_MAIN();
