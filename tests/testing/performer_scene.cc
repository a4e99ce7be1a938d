#include "mocap/testing/performer_scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>
#include <utility>

#include "mocap/simulators/calisthenics.h"
#include "mocap/simulators/frame_source.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::testing {

reconstruct::MarkerSet MarkerSetFromPerformer(const simulators::Performer& performer,
                                              Axis up_axis) {
  reconstruct::MarkerSet set;
  set.name = "simulated performer";
  set.skeleton = performer.skeleton;
  set.up_axis = up_axis;
  for (const auto& marker : performer.markers) {
    set.markers.push_back(
        {marker.name, marker.segment, marker.offset_in_segment_m, marker.diameter_m});
  }
  return set;
}

Result<std::vector<FilmedSet>> FilmTrack(const calib::Rig& rig, const simulators::SceneTrack& track,
                                         const FilmOptions& options) {
  simulators::SimulationOptions sim;
  sim.timing.frame_rate_hz = options.fps;
  sim.timing.sync =
      options.free_running ? capture::SyncMode::kFreeRunning : capture::SyncMode::kHardwareTrigger;
  sim.timing.seed = options.seed;
  sim.render_images = false;
  sim.duration_s = options.start_s + options.seconds;
  auto source = simulators::SimulatedFrameSource::Create(rig, track, sim);
  if (!source.ok()) return source.status();
  // Group frames into sets by exposure slot (as detections.csv does).
  struct View {
    int camera;
    double mid_s;
    std::vector<simulators::MarkerTruth2d> markers;
  };
  std::map<std::int64_t, std::vector<View>> slots;
  simulators::SimulatedFrame frame;
  while (source.value()->Next(frame)) {
    if (frame.mid_exposure_host_s < options.start_s) continue;
    const auto slot =
        static_cast<std::int64_t>(std::llround(frame.mid_exposure_host_s * options.fps));
    slots[slot].push_back({frame.timing.camera, frame.mid_exposure_host_s, frame.truth.markers});
  }
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> noise(0.0, options.noise_px);
  std::vector<FilmedSet> sets;
  for (auto& [slot, views] : slots) {
    std::sort(views.begin(), views.end(),
              [](const View& a, const View& b) { return a.camera < b.camera; });
    FilmedSet& set = sets.emplace_back();
    set.slot = slot;
    for (const View& v : views) set.instant_s += v.mid_s;
    set.instant_s /= static_cast<double>(views.size());
    set.frame.frame = static_cast<std::int64_t>(sets.size() - 1);
    for (const View& v : views) {
      calib::CameraBlobs blobs;
      blobs.camera = v.camera;
      blobs.time_offset_s = v.mid_s - set.instant_s;
      std::vector<int> of_blob;
      for (const auto& m : v.markers) {
        blobs.blobs_px.push_back(m.centre_px + Eigen::Vector2d(noise(rng), noise(rng)));
        of_blob.push_back(m.marker);
      }
      set.frame.views.push_back(std::move(blobs));
      set.blob_marker.push_back(std::move(of_blob));
    }
  }
  return sets;
}

Result<PerformerScene> MakePerformerScene(const PerformerSceneOptions& options) {
  PerformerScene scene;
  auto rig = simulators::MakeVirtualRig();
  if (!rig.ok()) return rig.status();
  scene.rig = rig.value();

  simulators::RoutineOptions routine_options;
  routine_options.frame_rate_hz = std::clamp(options.fps, 120.0, 480.0);
  routine_options.seed = options.seed;
  auto routine = simulators::MakeCalisthenicsRoutine(routine_options);
  if (!routine.ok()) return routine.status();
  const Motion& motion = routine.value().motion;
  auto performer = simulators::MakePerformer(motion.skeleton(), motion.up_axis());
  if (!performer.ok()) return performer.status();
  scene.marker_set = MarkerSetFromPerformer(performer.value(), motion.up_axis());
  scene.truth_motion = motion;  // built-in routine: already Z up in the world
  auto track =
      simulators::MakePerformerTrack(performer.value(), motion, RigidTransform::Identity());
  if (!track.ok()) return track.status();
  const simulators::SceneTrack full_track = track.value();

  FilmOptions film;
  film.start_s = options.start_s;
  film.seconds = options.seconds;
  film.fps = options.fps;
  film.noise_px = options.noise_px;
  film.free_running = options.free_running;
  film.seed = options.seed;
  auto sets = FilmTrack(scene.rig, full_track, film);
  if (!sets.ok()) return sets.status();
  const int num_markers = scene.marker_set.num_markers();
  std::vector<std::string> names;
  for (const auto& m : scene.marker_set.markers) names.push_back(m.name);
  scene.truth =
      reconstruct::MakeEmptyTrajectories(names, options.fps, static_cast<int>(sets->size()));
  scene.truth.first_time_s = sets->empty() ? 0.0 : sets->front().slot / options.fps;
  simulators::SceneSnapshot snapshot;
  for (FilmedSet& set : *sets) {
    const int row = static_cast<int>(set.frame.frame);
    std::vector<int> seeing(static_cast<std::size_t>(num_markers), 0);
    for (const auto& of_blob : set.blob_marker) {
      for (int m : of_blob) ++seeing[static_cast<std::size_t>(m)];
    }
    full_track.SnapshotAt(set.instant_s, snapshot);
    for (int m = 0; m < num_markers; ++m) {
      scene.truth.At(row, m) = snapshot.marker_in_world_m[static_cast<std::size_t>(m)];
    }
    scene.frames.push_back(std::move(set.frame));
    scene.times_s.push_back(set.instant_s);
    scene.cameras_seeing.push_back(std::move(seeing));
    scene.blob_marker.push_back(std::move(set.blob_marker));
  }
  return scene;
}

const PerformerScene& SharedPerformerScene(double start_s, double seconds) {
  static std::map<std::pair<double, double>, std::unique_ptr<PerformerScene>> cache;
  std::unique_ptr<PerformerScene>& slot = cache[{start_s, seconds}];
  if (!slot) {
    PerformerSceneOptions options;
    options.start_s = start_s;
    options.seconds = seconds;
    Result<PerformerScene> scene = MakePerformerScene(options);
    if (!scene.ok()) {
      std::fprintf(stderr, "SharedPerformerScene(%g, %g): %s\n", start_s, seconds,
                   scene.status().ToString().c_str());
      std::abort();
    }
    slot = std::make_unique<PerformerScene>(std::move(scene).value());
  }
  return *slot;
}

}  // namespace mocap::testing
