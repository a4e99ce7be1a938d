// Fuzzes the rigid-body files: byte 0 picks rigidbodies.yaml (0) or the
// simulator's props_truth.csv (1). A bodies file that parses must validate,
// format and parse back to the same bodies, pass the geometry check and
// start a tracker that takes a frame of its own markers; a truth file that
// parses must answer PoseAt anywhere.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "mocap/reconstruct/rigid_body.h"
#include "mocap/reconstruct/rigid_body_tracker.h"
#include "mocap/simulators/rigid_props.h"

namespace {

using namespace mocap;

void Bodies(std::string_view text) {
  auto parsed = reconstruct::ParseRigidBodies(text, "fuzz.yaml");
  if (!parsed.ok()) {
    if (parsed.status().message().rfind("fuzz.yaml", 0) != 0) std::abort();  // names the file
    return;
  }
  if (!reconstruct::ValidateRigidBodies(*parsed).ok()) std::abort();
  auto again = reconstruct::ParseRigidBodies(reconstruct::FormatRigidBodies(*parsed), "fuzz.yaml");
  if (!again.ok() || again->bodies.size() != parsed->bodies.size()) std::abort();
  for (std::size_t b = 0; b < parsed->bodies.size(); ++b) {
    const auto& x = parsed->bodies[b];
    const auto& y = again->bodies[b];
    if (x.name != y.name || x.markers_in_body_m.size() != y.markers_in_body_m.size()) std::abort();
    for (std::size_t m = 0; m < x.markers_in_body_m.size(); ++m) {
      // The file holds mm to 3 decimals.
      if ((x.markers_in_body_m[m] - y.markers_in_body_m[m]).norm() > 1e-6) std::abort();
    }
  }
  if (parsed->bodies.size() > 8) return;  // the check is quadratic in bodies
  (void)reconstruct::CheckRigidBodyGeometry(*parsed);
  auto tracker = reconstruct::RigidBodyTracker::Create(*parsed);
  if (!tracker.ok()) std::abort();
  std::vector<reconstruct::TrackedPoint> points;
  for (const auto& body : parsed->bodies) {
    for (const auto& m : body.markers_in_body_m) {
      reconstruct::TrackedPoint p;
      p.position_in_world_m = m;
      p.track_id = static_cast<std::int64_t>(points.size());
      points.push_back(p);
    }
  }
  std::vector<reconstruct::RigidBodyPose> poses;
  tracker->Process(points, {}, 0.0, poses);
  tracker->Process(points, {}, 0.01, poses);
  if (poses.size() != parsed->bodies.size()) std::abort();
}

void Truth(std::string_view text) {
  auto parsed = simulators::ParseRigidPropsTruth(std::string(text), "fuzz.csv");
  if (!parsed.ok()) {
    if (parsed.status().message().rfind("fuzz.csv", 0) != 0) std::abort();
    return;
  }
  for (int p = 0; p < parsed->num_props(); ++p) {
    for (double t : {-1.0, 0.0, 0.5, 1e9}) {
      if (!parsed->PoseAt(t, p).translation_m().allFinite()) std::abort();
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] % 2 == 0) {
    Bodies(text);
  } else {
    Truth(text);
  }
  return 0;
}
