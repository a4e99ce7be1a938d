// How the rigid-body tracker's defaults were chosen (docs/rigid-bodies.md):
// the real-time filter's process noise and the offline low-pass cut-off
// swept over simulated drone flights, chosen on the first half of the
// seeds and reported on the other half. Not a test: run by
// scripts/rigid-body-sweep.sh.
#include <cstdio>
#include <cstdlib>
#include <map>
#include <vector>

#include "mocap/reconstruct/rigid_body_take.h"
#include "mocap/testing/props_scene.h"

namespace {

using namespace mocap;
using namespace mocap::reconstruct;

struct Score {
  double position_mm = 0, orientation_deg = 0, tracked = 1;
  std::int64_t swaps = 0;
};

// Live (real-time filter) and offline (smoothed) accuracy of one flight.
std::pair<Score, Score> Evaluate(const testing::PropsScene& scene,
                                 const RigidBodyTakeOptions& options) {
  auto tracked = testing::TrackPropsScene(scene, options);
  if (!tracked.ok()) {
    std::fprintf(stderr, "%s\n", tracked.status().ToString().c_str());
    std::exit(1);
  }
  const auto score = [](const RigidBodyAccuracy& a) {
    return Score{a.position_rms_m * 1e3, a.orientation_rms_deg, a.TrackedShare(), a.identity_swaps};
  };
  return {score(tracked->live), score(tracked->smoothed)};
}

Score Mean(const std::vector<Score>& scores) {
  Score m;
  m.tracked = 0;
  for (const Score& s : scores) {
    m.position_mm += s.position_mm / scores.size();
    m.orientation_deg += s.orientation_deg / scores.size();
    m.tracked += s.tracked / scores.size();
    m.swaps += s.swaps;
  }
  return m;
}

// Lower is better: both errors against the aims.
double Cost(const Score& s) { return s.position_mm / 0.3 + s.orientation_deg / 0.1; }

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 8;
  const double seconds = argc > 2 ? std::atof(argv[2]) : 20.0;
  std::vector<testing::PropsScene> scenes;
  for (int s = 1; s <= seeds; ++s) {
    testing::PropsSceneOptions options;
    options.film.seconds = seconds;
    options.film.seed = static_cast<std::uint32_t>(s);
    options.flight_seed = static_cast<std::uint32_t>(s);
    // From a slow hover to a brisk flight, both halves alike.
    options.speed_m_per_s = std::vector<double>{0.5, 1.0, 1.5, 2.0}[(s - 1) % 4];
    auto scene = testing::MakePropsScene(options);
    if (!scene.ok()) {
      std::fprintf(stderr, "%s\n", scene.status().ToString().c_str());
      return 1;
    }
    scenes.push_back(std::move(*scene));
  }
  const int half = seeds / 2;
  std::printf(
      "%d flights of %g s at 0.5, 1, 1.5 and 2 m/s; choose on seeds 1-%d, report on %d-%d\n\n",
      seeds, seconds, half, half + 1, seeds);
  std::printf("| accel m/s^2 | ang. accel rad/s^2 | pos mm (choose) | orient deg (choose) |\n");
  std::printf("|---|---|---|---|\n");
  double best_cost = 1e300;
  RigidBodyTrackerOptions best;
  for (double a : {0.1, 0.3, 1.0, 3.0}) {
    for (double w : {0.05, 0.1, 0.3, 1.0, 3.0}) {
      RigidBodyTakeOptions options;
      options.bodies.acceleration_noise_m_per_s2 = a;
      options.bodies.angular_acceleration_noise_rad_per_s2 = w;
      options.lowpass_cutoff_hz = 0.0;
      std::vector<Score> scores;
      for (int s = 0; s < half; ++s) scores.push_back(Evaluate(scenes[s], options).first);
      const Score m = Mean(scores);
      std::printf("| %g | %g | %.3f | %.4f |%s\n", a, w, m.position_mm, m.orientation_deg,
                  m.swaps > 0 || m.tracked < 0.995 ? " swaps or losses" : "");
      if (m.swaps == 0 && m.tracked >= 0.995 && Cost(m) < best_cost) {
        best_cost = Cost(m);
        best = options.bodies;
      }
    }
  }
  std::printf("\nchosen: accel %g, angular accel %g\n\n", best.acceleration_noise_m_per_s2,
              best.angular_acceleration_noise_rad_per_s2);
  std::printf("| cut-off Hz | pos mm (choose) | orient deg (choose) |\n|---|---|---|\n");
  double best_cutoff = 0.0;
  best_cost = 1e300;
  for (double cutoff : {4.0, 6.0, 8.0, 10.0, 15.0, 20.0}) {
    RigidBodyTakeOptions options;
    options.bodies = best;
    options.lowpass_cutoff_hz = cutoff;
    std::vector<Score> scores;
    for (int s = 0; s < half; ++s) scores.push_back(Evaluate(scenes[s], options).second);
    const Score m = Mean(scores);
    std::printf("| %g | %.3f | %.4f |\n", cutoff, m.position_mm, m.orientation_deg);
    if (Cost(m) < best_cost) {
      best_cost = Cost(m);
      best_cutoff = cutoff;
    }
  }
  std::printf("\nchosen cut-off: %g Hz\n\nheld-out seeds, chosen settings and the defaults:\n",
              best_cutoff);
  std::printf(
      "| seed | speed m/s | settings | live pos mm | live orient deg | offline pos mm | offline "
      "orient deg | tracked | swaps |\n|---|---|---|---|---|---|---|---|---|\n");
  for (int s = half; s < seeds; ++s) {
    for (int which = 0; which < 2; ++which) {
      RigidBodyTakeOptions options;
      if (which == 0) {
        options.bodies = best;
        options.lowpass_cutoff_hz = best_cutoff;
      }
      const auto [live, offline] = Evaluate(scenes[s], options);
      std::printf("| %d | %g | %s | %.3f | %.4f | %.3f | %.4f | %.2f%% | %lld |\n", s + 1,
                  std::vector<double>{0.5, 1.0, 1.5, 2.0}[s % 4],
                  which == 0 ? "chosen" : "defaults", live.position_mm, live.orientation_deg,
                  offline.position_mm, offline.orientation_deg, 100.0 * live.tracked,
                  static_cast<long long>(live.swaps + offline.swaps));
    }
  }
  return 0;
}
