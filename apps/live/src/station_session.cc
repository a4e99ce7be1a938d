// The station's capture session: a preview that loops (the simulator's
// scenes are finite) or a take being recorded, one at a time, and what the
// frames feed besides the recording (the console's reconstruction,
// thumbnails, mask learning).
#include <fmt/format.h>

#include "mocap/calib/rig.h"
#include "mocap/calib/wand.h"
#include "mocap/core/file_io.h"
#include "station_internal.h"
#include "station_messages.h"

namespace mocap::live {

namespace fs = std::filesystem;

LiveStation::Impl::Impl(LiveStationOptions station_options, CameraMaker maker)
    : options(std::move(station_options)),
      make_cameras(std::move(maker)),
      live_dir(options.sessions_dir / ".live"),
      frames(options.frame_queue_sets, options.frame_message_hz),
      scene(options.scene),
      rig(options.rig) {}

void LiveStation::Impl::AttachServer(LiveServer* attached) {
  server = attached;
  frames.set_server(attached);
}

Status LiveStation::Impl::Prepare() {
  rig_file = live_dir / "rig_current.yaml";
  MOCAP_RETURN_IF_ERROR(calib::WriteRig(rig, rig_file));
  if (options.true_rig) {
    true_rig_file = live_dir / "rig_true.yaml";
    MOCAP_RETURN_IF_ERROR(calib::WriteRig(*options.true_rig, true_rig_file));
  }
  if (!options.markerset_file.empty()) {
    MOCAP_ASSIGN_OR_RETURN(marker_set, reconstruct::ReadMarkerSet(options.markerset_file));
  }
  if (!options.wand_file.empty()) {
    MOCAP_ASSIGN_OR_RETURN(const calib::WandGeometry wand,
                           calib::ReadWandGeometry(options.wand_file));
    wand_markers = static_cast<int>(wand.marker_positions_m.size());
  }
  return PrepareRigidBodies();
}

std::unique_ptr<FrameSetup> LiveStation::Impl::MakeFrameSetup() const {
  auto setup = std::make_unique<FrameSetup>();
  setup->wand_markers = wand_markers;
  for (const calib::RigCamera& camera : rig.cameras) {
    setup->camera_ids.push_back(camera.id.str());
    setup->image_sizes_px.emplace_back(camera.model.width_px(), camera.model.height_px());
  }
  if (marker_set) {
    auto reconstructor = reconstruct::RealtimeReconstructor::Create(rig, *marker_set, {});
    if (reconstructor.ok()) setup->reconstructor.emplace(std::move(*reconstructor));
    setup->skeleton.emplace(*marker_set);
  }
  AddRigidBodySetup(setup.get());
  return setup;
}

void LiveStation::Impl::SetRig(calib::Rig new_rig, const fs::path& file) {
  {
    std::lock_guard lock(rig_mutex);
    rig = std::move(new_rig);
    rig_file = file;
  }
  frames.SetSetup(MakeFrameSetup());
  SendHello(-1);
}

Status LiveStation::Impl::StartSession(Mode new_mode, const std::string& take_name) {
  const fs::path dir =
      new_mode == Mode::kRecording ? options.sessions_dir / take_name : live_dir / "preview";
  if (new_mode == Mode::kPreview) {
    std::error_code error;
    fs::remove_all(dir, error);  // the preview is scratch: only kept takes matter
  }
  MOCAP_ASSIGN_OR_RETURN(auto cameras, make_cameras(scene, loop));
  auto next = std::make_unique<capture::CaptureSession>(std::move(cameras));
  capture::CaptureSessionConfig config;
  config.take_dir = dir;
  for (const calib::RigCamera& camera : rig.cameras) {
    capture::RecordedCamera recorded;
    recorded.id = camera.id;
    recorded.format = {camera.model.width_px(), camera.model.height_px(),
                       capture::PixelFormat::kGrey8, camera.model.width_px()};
    config.session.cameras.push_back(recorded);
  }
  config.session.nominal_rate_hz = options.frame_rate_hz;
  config.session.sync = capture::SyncMode::kHardwareTrigger;
  MOCAP_ASSIGN_OR_RETURN(config.session.rig_snapshot, calib::FormatRig(rig));
  config.set_timeout_s = options.set_timeout_s;
  config.real_cameras = !options.simulator && options.source.rfind("replay:", 0) != 0;
  config.exposure_us = exposure_us;
  config.detector = detector;
  if (masks.size() == rig.cameras.size()) config.static_masks = masks;
  config.frame_observer = [this](const capture::Frame& frame,
                                 const capture::FrameDetections& detections) {
    OnFrame(frame, detections);
  };
  MOCAP_RETURN_IF_ERROR(next->Configure(std::move(config)));
  MOCAP_RETURN_IF_ERROR(next->AddConsumer(
      [this](const capture::FrameSet& set) { frames.Offer(set, HostClock::now()); }));
  MOCAP_RETURN_IF_ERROR(next->Start());
  // The bodies the take is tracked with, from its first set (a take cut
  // short still has them): `mocap reconstruct` finds them there.
  if (new_mode == Mode::kRecording && !rigid_bodies.bodies.empty()) {
    if (Status s = reconstruct::WriteRigidBodies(dir / "rigidbodies.yaml", rigid_bodies); !s.ok()) {
      (void)next->Stop();
      return s;
    }
  }
  session = std::move(next);
  mode = new_mode;
  take = take_name;
  session_started = std::chrono::steady_clock::now();
  last_frames.clear();  // fps counts from this session's start
  frames.ResetCoverage();
  return Status::Ok();
}

Status LiveStation::Impl::StopSession() {
  if (!session) return Status::Ok();
  Status closed = session->Stop();
  const capture::PipelineStats last = session->Statistics().pipeline;
  for (const auto& camera : last.cameras) {
    frames_before += camera.frames;
    drops_before += camera.queue_drops;
  }
  for (const auto& sync : last.sync.cameras) drops_before += sync.dropped;
  pipeline_frames.store(frames_before);
  pipeline_drops.store(drops_before);
  session.reset();
  return closed;
}

Status LiveStation::Impl::RestartPreview() {
  MOCAP_RETURN_IF_ERROR(StopSession());
  preview_restarts.fetch_add(1);
  ++loop;
  frames.SetShowLabels(scene == "performer" || !options.simulator);
  frames.SetCoverageActive(scene == "wand" || !options.simulator);
  return StartSession(Mode::kPreview, "");
}

Result<fs::path> LiveStation::Impl::KeepPreview(const std::string& prefix) {
  if (mode != Mode::kPreview) return FailedPreconditionError("stop the recording first");
  MOCAP_RETURN_IF_ERROR(StopSession());
  const fs::path kept_dir = live_dir / fmt::format("{}-{}", prefix, ++kept);
  std::error_code error;
  fs::remove_all(kept_dir, error);
  // Only the last two kept takes stay: each is a whole wave or L-frame.
  if (kept > 2) {
    for (const char* old : {"wand", "lframe"}) {
      fs::remove_all(live_dir / fmt::format("{}-{}", old, kept - 2), error);
    }
  }
  fs::rename(live_dir / "preview", kept_dir, error);
  const Status restarted = RestartPreview();
  if (error) return InternalError("cannot keep the preview take: " + error.message());
  MOCAP_RETURN_IF_ERROR(restarted);
  return kept_dir;
}

Status LiveStation::Impl::FinishRecording(bool restart_preview) {
  if (mode != Mode::kRecording || !session) return FailedPreconditionError("not recording");
  const capture::CaptureSessionStats stats = session->Statistics();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - session_started).count();
  const std::string finished = take;
  const Status closed = StopSession();
  std::int64_t drops = 0;
  for (const auto& camera : stats.pipeline.cameras) drops += camera.queue_drops;
  const json summary = {{"sets", stats.sets_recorded},
                        {"seconds", std::round(seconds * 100) / 100},
                        {"scene", options.simulator ? scene : options.source},
                        {"drops", drops}};
  const Status written = WriteFileAtomically(options.sessions_dir / finished / "console.json",
                                             DumpJson(summary) + "\n");
  const Status preview = restart_preview ? RestartPreview() : Status::Ok();
  Broadcast({{"type", "takes"}, {"takes", TakesJson(options.sessions_dir)}});
  MOCAP_RETURN_IF_ERROR(closed);
  MOCAP_RETURN_IF_ERROR(written);
  return preview;
}

// Detection threads: cheap copies only; the PNG is made on the control thread.
void LiveStation::Impl::OnFrame(const capture::Frame& frame, const capture::FrameDetections&) {
  std::unique_lock lock(taps->mutex, std::try_to_lock);
  if (!lock.owns_lock()) return;  // the control thread is busy with them: skip this frame
  const std::size_t c = static_cast<std::size_t>(frame.camera);
  if (c < taps->thumbnail_for.size() && taps->thumbnail_for[c] >= 0 &&
      frame.format.pixel_format == capture::PixelFormat::kGrey8) {
    // Every 4th pixel of every 4th row: 160x120 from 640x480.
    FrameTaps::Thumbnail thumb;
    thumb.camera = frame.camera;
    thumb.client = taps->thumbnail_for[c];
    taps->thumbnail_for[c] = -1;
    thumb.width_px = frame.format.width_px / 4;
    thumb.height_px = frame.format.height_px / 4;
    thumb.pixels.resize(static_cast<std::size_t>(thumb.width_px) * thumb.height_px);
    for (int y = 0; y < thumb.height_px; ++y) {
      const std::uint8_t* row =
          frame.pixels.data() + static_cast<std::size_t>(y) * 4 * frame.format.stride_bytes;
      for (int x = 0; x < thumb.width_px; ++x) thumb.pixels[y * thumb.width_px + x] = row[x * 4];
    }
    taps->thumbnails.push_back(std::move(thumb));
  }
  if (c < taps->learners.size() && taps->learners[c] &&
      taps->learners[c]->frames() < taps->learn_frames) {
    (void)taps->learners[c]->Add(frame);
  }
}

}  // namespace mocap::live
