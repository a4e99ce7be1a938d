#include "mocap/simulators/take_writer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <fstream>
#include <map>
#include <system_error>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mocap/calib/rig.h"
#include "mocap/capture/frame_files.h"
#include "mocap/core/file_io.h"
#include "mocap/core/htr.h"

namespace mocap::simulators {
namespace {

namespace fs = std::filesystem;

Status WriteBytes(const fs::path& path, const std::vector<unsigned char>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return IoError("cannot write " + path.string());
  return Status::Ok();
}

std::string FormatLabels(const std::vector<analysis::LabelInterval>& labels) {
  // The core's label CSV: end frame inclusive (analysis/labels.h).
  std::string text = "start_frame,end_frame,name\n";
  for (const auto& label : labels) {
    text += fmt::format("{},{},{}\n", label.frames.begin, label.frames.end - 1, label.name);
  }
  return text;
}

nlohmann::json TransformJson(const RigidTransform& t) {
  const Eigen::Quaterniond& q = t.rotation();
  return {{"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}},
          {"translation_m", {t.translation_m().x(), t.translation_m().y(), t.translation_m().z()}}};
}

// Results of one frame, kept until it is its turn to be appended in order.
struct FrameRecord {
  std::string truth_rows;
  std::string frame_row;
  std::uintmax_t image_bytes = 0;
  Status status;
};

}  // namespace

Result<TakeSummary> WriteSimulatedTake(const fs::path& dir, const SimulatedFrameSource& source,
                                       const SceneTruth& truth, const TakeWriteOptions& options) {
  if (options.png_compression < 0 || options.png_compression > 9) {
    return InvalidArgumentError("take: png_compression must be 0-9");
  }
  if (options.write_frames && !source.options().render_images) {
    return InvalidArgumentError("take: frames requested but the source renders no images");
  }
  std::error_code ec;
  if (fs::exists(dir, ec) && !(fs::is_directory(dir, ec) && fs::is_empty(dir, ec))) {
    return FailedPreconditionError("take folder " + dir.string() +
                                   " already exists and is not empty; nothing was written "
                                   "(choose another --out, or remove it)");
  }
  const calib::Rig& rig = source.rig();
  std::vector<std::string> camera_folders;
  for (const auto& camera : rig.cameras) camera_folders.push_back(capture::FrameFolderName(camera.id));
  fs::create_directories(dir, ec);
  if (ec) return IoError("cannot create take folder " + dir.string() + ": " + ec.message());
  if (options.write_frames) {
    for (const std::string& folder : camera_folders) {
      fs::create_directories(dir / "frames" / folder, ec);
      if (ec) return IoError("cannot create " + (dir / "frames" / folder).string() + ": " + ec.message());
    }
  }

  MOCAP_RETURN_IF_ERROR(calib::WriteRig(rig, dir / "rig.yaml"));

  // 3-D truth at the hardware trigger instants' mid-exposure, one row per
  // present marker.
  const SceneTrack& scene = source.scene();
  const double fps = source.options().timing.frame_rate_hz;
  const double exposure_s = source.options().timing.exposure_us * 1e-6;
  {
    std::string text = "frame,time_s,marker,x_m,y_m,z_m\n";
    SceneSnapshot snapshot;
    const auto frames = static_cast<std::int64_t>(std::ceil(source.duration_s() * fps - 1e-9));
    for (std::int64_t k = 0; k < frames; ++k) {
      const double time_s = static_cast<double>(k) / fps + 0.5 * exposure_s;
      scene.SnapshotAt(time_s, snapshot);
      for (int m = 0; m < scene.num_markers(); ++m) {
        const Eigen::Vector3d& p = snapshot.marker_in_world_m[static_cast<std::size_t>(m)];
        if (!p.allFinite()) continue;
        text += fmt::format("{},{:.6f},{},{:.6f},{:.6f},{:.6f}\n", k, time_s,
                            scene.marker_names[static_cast<std::size_t>(m)], p.x(), p.y(), p.z());
      }
    }
    MOCAP_RETURN_IF_ERROR(WriteFileAtomically(dir / "markers.csv", text));
  }
  if (truth.motion) MOCAP_RETURN_IF_ERROR(WriteHtr(*truth.motion, dir / "motion.htr"));
  if (!truth.labels.empty()) {
    MOCAP_RETURN_IF_ERROR(WriteFileAtomically(dir / "labels.csv", FormatLabels(truth.labels)));
  }
  if (!truth.repetitions.empty()) {
    MOCAP_RETURN_IF_ERROR(
        WriteFileAtomically(dir / "repetitions.csv", FormatLabels(truth.repetitions)));
  }

  std::ofstream truth_csv(dir / "truth_2d.csv");
  std::ofstream frames_csv(dir / "frames.csv");
  truth_csv << "camera,sequence,mid_exposure_host_s,marker,x_px,y_px,radius_px,depth_m\n";
  frames_csv << "camera,sequence,exposure_start_host_s,sensor_timestamp_s,arrival_host_s,"
                "markers,image\n";

  const int threads = std::max(
      1, options.threads > 0 ? options.threads : static_cast<int>(std::thread::hardware_concurrency()));
  const std::int64_t total = source.frames_total();
  const std::int64_t chunk = 32 * threads;
  TakeSummary summary;
  summary.frames = total;
  summary.dropped = source.plan().dropped;
  summary.seconds = source.duration_s();
  std::vector<FrameRecord> records(static_cast<std::size_t>(std::min<std::int64_t>(chunk, total)));
  for (std::int64_t begin = 0; begin < total; begin += chunk) {
    const std::int64_t end = std::min(total, begin + chunk);
    std::atomic<std::int64_t> next{begin};
    auto work = [&] {
      SimulatedFrame frame;
      for (std::int64_t i = next++; i < end; i = next++) {
        FrameRecord& record = records[static_cast<std::size_t>(i - begin)];
        record = FrameRecord{};
        source.RenderPlanned(i, frame);
        const std::string& camera_id = rig.cameras[static_cast<std::size_t>(frame.timing.camera)].id.str();
        std::string image_name;
        if (options.write_frames) {
          image_name = fmt::format("frames/{}/{:08d}.png",
                                   camera_folders[static_cast<std::size_t>(frame.timing.camera)],
                                   frame.timing.sequence);
          const capture::FrameFormat format{frame.image.width_px, frame.image.height_px,
                                            frame.image.format, frame.image.stride_bytes()};
          auto png = capture::EncodeFramePng(frame.image.data, format, options.png_compression);
          if (!png.ok()) {
            record.status = png.status();
            continue;
          }
          record.image_bytes = png.value().size();
          record.status = WriteBytes(dir / image_name, png.value());
        }
        for (const MarkerTruth2d& m : frame.truth.markers) {
          record.truth_rows += fmt::format(
              "{},{},{:.9f},{},{:.6f},{:.6f},{:.4f},{:.6f}\n", camera_id, frame.timing.sequence,
              frame.mid_exposure_host_s, scene.marker_names[static_cast<std::size_t>(m.marker)],
              m.centre_px.x(), m.centre_px.y(), m.radius_px, m.depth_m);
        }
        const double sensor_s =
            std::chrono::duration<double>(frame.timing.exposure_start_sensor.time_since_epoch())
                .count();
        record.frame_row = fmt::format("{},{},{:.9f},{:.9f},{:.9f},{},{}\n", camera_id,
                                       frame.timing.sequence, frame.timing.exposure_start_host_s,
                                       sensor_s, frame.timing.arrival_host_s,
                                       frame.truth.markers.size(), image_name);
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& thread : pool) thread.join();
    for (std::int64_t i = begin; i < end; ++i) {
      FrameRecord& record = records[static_cast<std::size_t>(i - begin)];
      if (!record.status.ok()) return record.status.WithContext("take " + dir.string());
      truth_csv << record.truth_rows;
      frames_csv << record.frame_row;
      summary.observations += std::count(record.truth_rows.begin(), record.truth_rows.end(), '\n');
      if (options.write_frames) {
        ++summary.images_written;
        summary.image_bytes += record.image_bytes;
      }
    }
  }
  truth_csv.close();
  frames_csv.close();
  if (!truth_csv) return IoError("cannot write " + (dir / "truth_2d.csv").string());
  if (!frames_csv) return IoError("cannot write " + (dir / "frames.csv").string());

  nlohmann::json take;
  take["format"] = "mocap-sim-take";
  take["version"] = kTakeFormatVersion;
  take["scene"] = {{"kind", scene.kind}, {"description", truth.description}};
  take["seed"] = truth.seed;
  if (!truth.command_line.empty()) take["command_line"] = truth.command_line;
  take["duration_s"] = source.duration_s();
  const SimulationOptions& sim = source.options();
  take["timing"] = {{"sync", capture::SyncModeName(sim.timing.sync)},
                    {"frame_rate_hz", sim.timing.frame_rate_hz},
                    {"exposure_us", sim.timing.exposure_us},
                    {"drop_probability", sim.timing.drop_probability},
                    {"delivery_latency_s", sim.timing.delivery_latency_s},
                    {"delivery_jitter_s", sim.timing.delivery_jitter_s}};
  nlohmann::json clocks = nlohmann::json::array();
  for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
    const CameraClock& clock = source.plan().clocks[c];
    clocks.push_back({{"camera", rig.cameras[c].id.str()},
                      {"sensor_offset_s", clock.offset_s},
                      {"sensor_drift_ppm", clock.drift_ppm},
                      {"rate_hz", clock.rate_hz},
                      {"first_exposure_host_s", clock.phase_s},
                      {"frames_folder", options.write_frames ? "frames/" + camera_folders[c] : ""}});
  }
  take["cameras"] = clocks;
  const RenderOptions& render = sim.render;
  take["images"] = {{"written", options.write_frames},
                    {"pixel_format", capture::PixelFormatName(render.format)},
                    {"bits", BitsPerPixel(render.format)},
                    {"black_level_dn", render.noise.enabled ? render.noise.black_level_dn : 0.0},
                    {"read_noise_dn", render.noise.enabled ? render.noise.read_noise_dn : 0.0},
                    {"psf_sigma_px", render.psf_sigma_px},
                    {"motion_blur_samples", render.motion_blur_samples},
                    {"strobe_ring_radius_m", render.strobe_ring_radius_m},
                    {"static_reflections_per_camera", render.static_reflections_per_camera}};
  nlohmann::json markers = nlohmann::json::array();
  for (int m = 0; m < scene.num_markers(); ++m) {
    markers.push_back({{"name", scene.marker_names[static_cast<std::size_t>(m)]},
                       {"diameter_m", scene.marker_diameter_m[static_cast<std::size_t>(m)]}});
  }
  take["markers"] = markers;
  if (truth.world_from_lframe) {
    nlohmann::json lframe = TransformJson(*truth.world_from_lframe);
    nlohmann::json in_lframe = nlohmann::json::array();
    for (const auto& p : truth.lframe_markers_in_lframe_m) {
      in_lframe.push_back(nlohmann::json::array({p.x(), p.y(), p.z()}));
    }
    take["lframe"] = {{"world_from_lframe", lframe}, {"markers_in_lframe_m", in_lframe}};
  }
  if (!truth.wand_marker_positions_m.empty()) {
    take["wand"] = {{"marker_positions_m", truth.wand_marker_positions_m}};
  }
  take["counts"] = {{"frames", summary.frames},
                    {"dropped", summary.dropped},
                    {"observations_2d", summary.observations},
                    {"images", summary.images_written}};
  nlohmann::json files = {{"rig", "rig.yaml"}, {"markers_3d", "markers.csv"},
                          {"truth_2d", "truth_2d.csv"}, {"frames", "frames.csv"}};
  if (truth.motion) files["motion"] = "motion.htr";
  if (!truth.labels.empty()) files["labels"] = "labels.csv";
  if (!truth.repetitions.empty()) files["repetitions"] = "repetitions.csv";
  take["files"] = files;
  MOCAP_RETURN_IF_ERROR(WriteFileAtomically(dir / "take.json", take.dump(2) + "\n"));
  return summary;
}

}  // namespace mocap::simulators
