// The station's rigid bodies and streams: the bodies' file, new bodies
// from a static capture of markers picked in the 3-D view, the data
// clients' subscription to every frame set, and the stream outputs.
#include <fmt/format.h>

#include "mocap/reconstruct/rigid_body.h"
#include "station_internal.h"
#include "station_messages.h"

namespace mocap::live {

namespace fs = std::filesystem;

namespace {

constexpr double kDefaultRadiusM = 0.2;
constexpr double kDefaultHoldS = 1.0;

Result<Eigen::Vector3d> VectorField(const json& message, const char* key) {
  const json v = message.value(key, json());
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
      !v[2].is_number()) {
    return InvalidArgumentError(fmt::format("{}: [x, y, z] in metres", key));
  }
  Eigen::Vector3d out(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
  if (!out.allFinite() || out.cwiseAbs().maxCoeff() > 100.0) {
    return InvalidArgumentError(fmt::format("{}: within 100 m of the origin", key));
  }
  return out;
}

}  // namespace

Status LiveStation::Impl::PrepareRigidBodies() {
  // Saved where the user pointed, else beside the takes; a replayed take's
  // own file is read, never written.
  const fs::path sessions_file = options.sessions_dir / "rigidbodies.yaml";
  rigid_bodies_path = options.rigid_bodies_file.empty() ? sessions_file : options.rigid_bodies_file;
  std::error_code error;
  fs::path file = options.rigid_bodies_file;
  if (file.empty()) file = options.take_rigid_bodies_file;
  if (file.empty() && fs::exists(sessions_file, error)) file = sessions_file;
  if (file.empty()) file = options.default_rigid_bodies_file;
  if (!file.empty()) {
    MOCAP_ASSIGN_OR_RETURN(rigid_bodies, reconstruct::ReadRigidBodies(file));
  }
  for (const auto& problem : reconstruct::CheckRigidBodyGeometry(rigid_bodies)) {
    rigid_body_problems.push_back(problem.message);
  }
  frames.SetOutputs(options.outputs);
  return Status::Ok();
}

void LiveStation::Impl::AddRigidBodySetup(FrameSetup* setup) const {
  auto description = std::make_shared<StreamDescription>();
  if (marker_set) {
    for (const auto& marker : marker_set->markers) description->marker_names.push_back(marker.name);
    for (const auto& segment : marker_set->skeleton.segments()) {
      description->joint_names.push_back(segment.name);
    }
  } else {
    auto tracker = reconstruct::MarkerTracker::Create(rig, {});
    if (tracker.ok()) setup->tracker.emplace(std::move(*tracker));
  }
  for (const auto& body : rigid_bodies.bodies) description->body_names.push_back(body.name);
  setup->description = std::move(description);
  if (rigid_bodies.bodies.empty()) return;
  auto tracker = reconstruct::RigidBodyTracker::Create(rigid_bodies);
  if (tracker.ok()) setup->rigid_bodies.emplace(std::move(*tracker));
}

json LiveStation::Impl::RigidBodiesJson() const {
  json bodies = json::array();
  for (const auto& body : rigid_bodies.bodies) {
    json markers = json::array();
    for (const Eigen::Vector3d& m : body.markers_in_body_m) {
      markers.push_back({m.x() * 1e3, m.y() * 1e3, m.z() * 1e3});
    }
    bodies.push_back({{"name", body.name}, {"markers_mm", markers}});
  }
  return {{"bodies", bodies}, {"problems", rigid_body_problems}};
}

Result<std::string> LiveStation::Impl::RigidBodyCommand(const std::string& command,
                                                        const json& message, int client_id) {
  if (command == "subscribe") {
    const json every = message.value("every_frame", json());
    if (!every.is_boolean()) return InvalidArgumentError("subscribe: needs \"every_frame\": BOOL");
    if (server) server->SetEveryFrame(client_id, every.get<bool>());
    return fmt::format("client {}: {}", client_id,
                       every.get<bool>() ? "every frame set" : "frames at the display rate");
  }
  if (mode == Mode::kRecording) {  // a take is tracked with one set of bodies
    return FailedPreconditionError(command + ": stop the recording first");
  }
  if (command == "remove_rigid_body") {
    const json name = message.value("name", json());
    const int index = name.is_string() ? rigid_bodies.Find(name.get<std::string>()) : -1;
    if (index < 0) return NotFoundError("remove_rigid_body: no rigid body " + DumpJson(name));
    reconstruct::RigidBodySet next = rigid_bodies;
    next.bodies.erase(next.bodies.begin() + index);
    MOCAP_RETURN_IF_ERROR(SaveRigidBodies(std::move(next)));
    return "rigid body " + name.get<std::string>() + " removed";
  }
  // define_rigid_body
  if (defining) return FailedPreconditionError("define_rigid_body: already defining " + *defining);
  const json name = message.value("name", json());
  if (!name.is_string()) return InvalidArgumentError("define_rigid_body: needs \"name\": NAME");
  const std::string body_name = name.get<std::string>();
  MOCAP_RETURN_IF_ERROR(ValidateTakeName(body_name).WithContext("define_rigid_body"));
  if (rigid_bodies.Find(body_name) >= 0) {
    return FailedPreconditionError("define_rigid_body: '" + body_name +
                                   "' exists; remove it first or choose another name");
  }
  MOCAP_ASSIGN_OR_RETURN(const Eigen::Vector3d centre, VectorField(message, "centre_m"));
  const double radius = message.value("radius_m", kDefaultRadiusM);
  const double hold = message.value("seconds", kDefaultHoldS);
  if (!(radius >= 0.02 && radius <= 1.0)) {
    return InvalidArgumentError("define_rigid_body: radius_m in [0.02, 1]");
  }
  if (!(hold >= 0.1 && hold <= 10.0)) {
    return InvalidArgumentError("define_rigid_body: seconds in [0.1, 10]");
  }
  defining = body_name;
  defining_client = client_id;
  frames.StartStaticCapture(centre, radius, static_cast<int>(hold * options.frame_rate_hz));
  return fmt::format("defining '{}' from the markers within {:.0f} mm: hold it still for {:g} s",
                     body_name, radius * 1e3, hold);
}

// A finished static capture becomes a body, checked against the others.
void LiveStation::Impl::PollStaticCapture() {
  if (!defining) return;
  std::optional<std::vector<Eigen::Vector3d>> markers = frames.TakeStaticCapture();
  if (!markers) return;
  const std::string name = *defining;
  defining.reset();
  json reply = {{"type", "rigid_body_defined"}, {"name", name}};
  auto body = reconstruct::DefineRigidBody(name, *markers);
  Status saved = body.status();
  if (body.ok()) {
    reconstruct::RigidBodySet next = rigid_bodies;
    next.bodies.push_back(std::move(*body));
    saved = SaveRigidBodies(std::move(next));
  }
  reply["ok"] = saved.ok();
  reply["message"] = saved.ok() ? fmt::format("'{}' defined from {} markers, saved to {}", name,
                                              markers->size(), rigid_bodies_path.string())
                                : saved.message();
  reply["problems"] = rigid_body_problems;
  if (server) server->Send(defining_client, std::make_shared<const std::string>(DumpJson(reply)));
}

Status LiveStation::Impl::SaveRigidBodies(reconstruct::RigidBodySet next) {
  std::error_code error;
  if (fs::exists(rigid_bodies_path, error)) {  // the last one stays, in case
    fs::copy_file(rigid_bodies_path, live_dir / "rigidbodies.previous.yaml",
                  fs::copy_options::overwrite_existing, error);
  }
  MOCAP_RETURN_IF_ERROR(reconstruct::WriteRigidBodies(rigid_bodies_path, next));
  rigid_bodies = std::move(next);
  rigid_body_problems.clear();
  for (const auto& problem : reconstruct::CheckRigidBodyGeometry(rigid_bodies)) {
    rigid_body_problems.push_back(problem.message);
  }
  frames.SetSetup(MakeFrameSetup());
  SendHello(-1);
  return Status::Ok();
}

json LiveStation::Impl::StreamsJson() const {
  json streams = json::array();
  for (const auto& [name, c] : frames.OutputCounters()) {
    streams.push_back({{"name", name},
                       {"published", c.published},
                       {"sent", c.sent},
                       {"dropped", c.dropped},
                       {"errors", c.errors}});
  }
  return streams;
}

}  // namespace mocap::live
