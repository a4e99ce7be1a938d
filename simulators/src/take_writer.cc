#include "mocap/simulators/take_writer.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <system_error>
#include <thread>
#include <vector>

#include "mocap/calib/rig.h"
#include "mocap/calib/wand.h"
#include "mocap/capture/frame_files.h"
#include "mocap/capture/recording.h"
#include "mocap/core/file_io.h"
#include "mocap/core/htr.h"
#include "mocap/core/json_text.h"

namespace mocap::simulators {
namespace {

namespace fs = std::filesystem;

Status WriteBytes(const fs::path& path, const std::vector<unsigned char>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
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

// SplitMix64's finaliser: a good 64-bit mix.
std::uint64_t Mix(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// SplitMix64 with Box-Muller: the same numbers on every platform (the
// standard distributions are implementation-defined).
class DetectionRng {
 public:
  explicit DetectionRng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next() { return Mix(state_ += 0x9E3779B97F4A7C15ull); }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  double Gaussian() {
    const double u = 1.0 - Uniform();  // (0, 1]: log is finite
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * M_PI * Uniform());
  }

 private:
  std::uint64_t state_;
};

// One delivered frame's simulated detections and timing.
struct DetectedFrame {
  int camera = 0;
  std::int64_t slot = 0;       // exposure slot = frame-set index
  double slot_offset_s = 0.0;  // |mid-exposure - slot instant|, to settle collisions
  double exposure_start_host_s = 0.0;
  capture::FrameDetections detections;
  std::int64_t outliers = 0;
};

// A blob as the detector would report a disc of `radius_px` whose centre
// pixel gets `signal_dn` (DN of the format): plausible, not rendered.
capture::Blob MakeBlob(const Eigen::Vector2d& centre_px, double radius_px, double signal_dn,
                       double max_dn, double psf_sigma_px) {
  capture::Blob blob;
  blob.centroid_px = centre_px;
  const double r = std::max(radius_px, 0.5) + psf_sigma_px;  // the PSF widens the lit area
  blob.area_px = static_cast<float>(std::max(1.0, M_PI * r * r));
  blob.roundness = 1.0f;  // the renderer draws round discs
  blob.peak = static_cast<float>(std::min(signal_dn, max_dn));
  blob.sum = static_cast<float>(std::min(signal_dn, max_dn) * M_PI * std::max(radius_px, 0.5) *
                                std::max(radius_px, 0.5));
  return blob;
}

Eigen::Vector2d ClampToImage(const Eigen::Vector2d& p, const calib::CameraModel& model) {
  return {std::clamp(p.x(), -0.5, model.width_px() - 0.5 - 1e-6),
          std::clamp(p.y(), -0.5, model.height_px() - 0.5 - 1e-6)};
}

// Noisy blobs (and outliers) for the markers of one frame, in raster order.
void SimulateDetections(const SimulatedFrame& frame, const calib::CameraModel& model,
                        const RenderOptions& render, const TakeWriteOptions::DetectionNoise& noise,
                        std::uint64_t frame_seed, DetectedFrame& out) {
  DetectionRng rng(frame_seed);
  const double scale = std::ldexp(1.0, BitsPerPixel(render.format) - 8);
  const double max_dn = std::ldexp(1.0, BitsPerPixel(render.format)) - 1.0;
  out.detections.blobs.clear();
  out.outliers = 0;
  for (const MarkerTruth2d& m : frame.truth.markers) {
    const double signal_dn =
        render.brightness_at_1m_dn * scale / std::max(1e-6, m.depth_m * m.depth_m);
    Eigen::Vector2d centre_px =
        m.centre_px + noise.noise_px * Eigen::Vector2d(rng.Gaussian(), rng.Gaussian());
    double radius_px = m.radius_px;
    double brightness_dn = signal_dn;
    if (rng.Uniform() < noise.outlier_fraction) {
      ++out.outliers;
      if (rng.Uniform() < 0.5) {
        // Moved: a merged or split blob, a partly hidden marker.
        const double angle = rng.Uniform(0.0, 2.0 * M_PI);
        const Eigen::Vector2d step =
            rng.Uniform(3.0, 30.0) * Eigen::Vector2d(std::cos(angle), std::sin(angle));
        const Eigen::Vector2d moved = m.centre_px + step;
        centre_px = model.InImage(moved) ? moved : Eigen::Vector2d(m.centre_px - step);
      } else {
        // Spurious: a reflection somewhere, the marker itself not seen.
        centre_px = {rng.Uniform(-0.5, model.width_px() - 0.5),
                     rng.Uniform(-0.5, model.height_px() - 0.5)};
        radius_px = rng.Uniform(render.reflection_radius_min_px, render.reflection_radius_max_px);
        brightness_dn = render.reflection_brightness_dn * scale;
      }
    }
    out.detections.blobs.push_back(MakeBlob(ClampToImage(centre_px, model), radius_px,
                                            brightness_dn, max_dn, render.psf_sigma_px));
  }
  std::sort(out.detections.blobs.begin(), out.detections.blobs.end(),
            [](const capture::Blob& a, const capture::Blob& b) {
              return std::pair(a.centroid_px.y(), a.centroid_px.x()) <
                     std::pair(b.centroid_px.y(), b.centroid_px.x());
            });
}

HostTime HostAt(double host_s) {
  return HostTime(std::chrono::duration_cast<HostClock::duration>(
      std::chrono::nanoseconds(std::llround(host_s * 1e9))));
}

// Groups the frames into frame sets by exposure slot, sorted by index, and
// counts the blobs and outliers kept. A camera with two frames in one slot (a
// free-running camera slower than nominal) keeps the one nearer the slot's
// instant.
std::vector<capture::FrameSet> AssembleFrameSets(std::vector<DetectedFrame>& frames, int cameras,
                                                 TakeSummary& summary) {
  std::map<std::int64_t, std::vector<DetectedFrame*>> slots;
  for (DetectedFrame& f : frames) {
    auto& slot = slots[f.slot];
    if (slot.empty()) slot.assign(static_cast<std::size_t>(cameras), nullptr);
    DetectedFrame*& held = slot[static_cast<std::size_t>(f.camera)];
    if (held == nullptr || f.slot_offset_s < held->slot_offset_s) held = &f;
  }
  std::vector<capture::FrameSet> sets;
  sets.reserve(slots.size());
  for (auto& [index, slot] : slots) {
    capture::FrameSet set;
    set.index = index;
    double sum_s = 0.0;
    int present = 0;
    for (const DetectedFrame* f : slot) {
      if (f == nullptr) continue;
      sum_s += f->exposure_start_host_s;
      ++present;
    }
    const double set_s = sum_s / present;
    set.time = HostAt(set_s);
    set.cameras.resize(static_cast<std::size_t>(cameras));
    for (int c = 0; c < cameras; ++c) {
      DetectedFrame* f = slot[static_cast<std::size_t>(c)];
      capture::CameraSlot& out = set.cameras[static_cast<std::size_t>(c)];
      out.detections.camera = c;
      if (f == nullptr) continue;
      out.present = true;
      out.skew_s = f->exposure_start_host_s - set_s;
      summary.detections += static_cast<std::int64_t>(f->detections.blobs.size());
      summary.outliers += f->outliers;
      out.detections = std::move(f->detections);
    }
    sets.push_back(std::move(set));
  }
  return sets;
}

Status CheckTakeOptions(const SimulatedFrameSource& source, const TakeWriteOptions& options) {
  if (options.png_compression < 0 || options.png_compression > 9) {
    return InvalidArgumentError("take: png_compression must be 0-9");
  }
  if (options.write_frames && !source.options().render_images) {
    return InvalidArgumentError("take: frames requested but the source renders no images");
  }
  const TakeWriteOptions::DetectionNoise& detection = options.detections;
  if (detection.write) {
    if (!(detection.noise_px >= 0.0 && detection.noise_px <= 10.0)) {
      return InvalidArgumentError("take: detection noise must be 0-10 px");
    }
    if (!(detection.outlier_fraction >= 0.0 && detection.outlier_fraction <= 1.0)) {
      return InvalidArgumentError("take: detection outlier fraction must be 0-1");
    }
  }
  return Status::Ok();
}

// The calibration props the take carries (wand.yaml, lframe.yaml), if any.
struct TakeProps {
  std::optional<calib::WandGeometry> wand;
  std::optional<calib::LFrameGeometry> lframe;
};

// Built and checked before anything is written.
Result<TakeProps> MakeTakeProps(const SceneTrack& scene, const SceneTruth& truth) {
  auto prop_diameter_m = [&](const char* kind) {
    return scene.kind == kind && !scene.marker_diameter_m.empty() ? scene.marker_diameter_m.front()
                                                                  : 0.014;
  };
  TakeProps props;
  if (!truth.wand_marker_positions_m.empty()) {
    calib::WandGeometry& wand = props.wand.emplace();
    wand.name = "simulated wand";
    wand.marker_positions_m = truth.wand_marker_positions_m;
    wand.marker_diameter_m = prop_diameter_m("wand");
    MOCAP_RETURN_IF_ERROR(calib::ValidateWandGeometry(wand).WithContext("take: wand.yaml"));
  }
  if (!truth.lframe_markers_in_lframe_m.empty()) {
    calib::LFrameGeometry& lframe = props.lframe.emplace();
    lframe.name = "simulated L-frame";
    for (const Eigen::Vector3d& p : truth.lframe_markers_in_lframe_m) {
      lframe.markers_m.push_back(p + Eigen::Vector3d(0.0, 0.0, truth.lframe_marker_lift_m));
    }
    lframe.marker_diameter_m = prop_diameter_m("lframe");
    MOCAP_RETURN_IF_ERROR(calib::ValidateLFrameGeometry(lframe).WithContext("take: lframe.yaml"));
  }
  return props;
}

// The take folder (new or empty) and, when frames are written, frames/<camera>.
Status CreateTakeFolders(const fs::path& dir, const TakeWriteOptions& options,
                         const std::vector<std::string>& camera_folders) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !(fs::is_directory(dir, ec) && fs::is_empty(dir, ec))) {
    return FailedPreconditionError("take folder " + dir.string() +
                                   " already exists and is not empty; nothing was written "
                                   "(choose another --out, or remove it)");
  }
  fs::create_directories(dir, ec);
  if (ec) return IoError("cannot create take folder " + dir.string() + ": " + ec.message());
  if (options.write_frames) {
    for (const std::string& folder : camera_folders) {
      fs::create_directories(dir / "frames" / folder, ec);
      if (ec)
        return IoError("cannot create " + (dir / "frames" / folder).string() + ": " + ec.message());
    }
  }
  return Status::Ok();
}

// rig.yaml, the prop files and the scene's extra files.
Status WriteSetupFiles(const fs::path& dir, const calib::Rig& rig, const TakeProps& props,
                       const SceneTruth& truth) {
  MOCAP_RETURN_IF_ERROR(calib::WriteRig(rig, dir / "rig.yaml"));
  if (props.wand) MOCAP_RETURN_IF_ERROR(calib::WriteWandGeometry(*props.wand, dir / "wand.yaml"));
  if (props.lframe) {
    MOCAP_RETURN_IF_ERROR(calib::WriteLFrameGeometry(*props.lframe, dir / "lframe.yaml"));
  }
  for (const auto& [name, content] : truth.extra_files) {
    const fs::path file(name);
    if (name.empty() || file.has_parent_path() || name == "take.json" || name == "." ||
        name == "..") {
      return InvalidArgumentError("take: extra file name \"" + name +
                                  "\" must be a plain file name other than take.json");
    }
    MOCAP_RETURN_IF_ERROR(WriteFileAtomically(dir / file, content));
  }
  return Status::Ok();
}

// markers.csv: 3-D truth at the hardware trigger instants' mid-exposure, one
// row per present marker.
Status WriteMarkersCsv(const fs::path& dir, const SimulatedFrameSource& source) {
  const SceneTrack& scene = source.scene();
  const double fps = source.options().timing.frame_rate_hz;
  const double exposure_s = source.options().timing.exposure_us * 1e-6;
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
  return WriteFileAtomically(dir / "markers.csv", text);
}

// markers.csv, motion.htr, labels.csv, repetitions.csv and props_truth.csv.
Status WriteTruthFiles(const fs::path& dir, const SimulatedFrameSource& source,
                       const SceneTruth& truth) {
  MOCAP_RETURN_IF_ERROR(WriteMarkersCsv(dir, source));
  if (truth.rigid_props) {
    // At each frame's mid-exposure, k / frame rate + exposure / 2 (what the
    // cameras see, as markers.csv): sample k is frame set k. One pose per
    // frame is enough to judge a tracker, and PoseAt interpolates it to any
    // instant; the scene's own rate (480 Hz) would make the file several
    // times larger for nothing.
    const auto& timing = source.options().timing;
    const RigidPropsTruth at_frames = ResampleRigidPropsTruth(
        *truth.rigid_props, timing.frame_rate_hz, 0.5 * timing.exposure_us * 1e-6);
    MOCAP_RETURN_IF_ERROR(
        WriteFileAtomically(dir / "props_truth.csv", FormatRigidPropsTruth(at_frames)));
  }
  if (truth.motion) MOCAP_RETURN_IF_ERROR(WriteHtr(*truth.motion, dir / "motion.htr"));
  if (!truth.labels.empty()) {
    MOCAP_RETURN_IF_ERROR(WriteFileAtomically(dir / "labels.csv", FormatLabels(truth.labels)));
  }
  if (!truth.repetitions.empty()) {
    MOCAP_RETURN_IF_ERROR(
        WriteFileAtomically(dir / "repetitions.csv", FormatLabels(truth.repetitions)));
  }
  return Status::Ok();
}

// What rendering one planned frame needs; shared by the worker threads.
struct FrameRenderContext {
  const fs::path& dir;
  const SimulatedFrameSource& source;
  const TakeWriteOptions& options;
  const std::vector<std::string>& camera_folders;
  std::vector<DetectedFrame>& detected;  // per planned frame, when detections are written
};

// The frame's simulated detections, into ctx.detected[i].
void DetectFrame(const FrameRenderContext& ctx, std::int64_t i, const SimulatedFrame& frame) {
  const TakeWriteOptions::DetectionNoise& detection = ctx.options.detections;
  const double fps = ctx.source.options().timing.frame_rate_hz;
  DetectedFrame& d = ctx.detected[static_cast<std::size_t>(i)];
  const double slot = frame.mid_exposure_host_s * fps;
  d.camera = frame.timing.camera;
  d.slot = std::llround(slot);
  d.slot_offset_s = std::abs(slot - static_cast<double>(d.slot)) / fps;
  d.exposure_start_host_s = frame.timing.exposure_start_host_s;
  d.detections.camera = frame.timing.camera;
  d.detections.sequence = frame.timing.sequence;
  d.detections.exposure_start = frame.timing.exposure_start_sensor;
  d.detections.arrival = HostAt(frame.timing.arrival_host_s);
  // Per camera and sequence, so the numbers do not depend on threads.
  const std::uint64_t frame_seed =
      Mix(Mix(Mix(detection.seed) ^ static_cast<std::uint64_t>(frame.timing.camera)) ^
          static_cast<std::uint64_t>(frame.timing.sequence));
  SimulateDetections(frame,
                     ctx.source.rig().cameras[static_cast<std::size_t>(frame.timing.camera)].model,
                     ctx.source.options().render, detection, frame_seed, d);
}

// Renders planned frame i: its PNG, truth_2d and frames.csv rows, detections.
void RenderFrameRecord(const FrameRenderContext& ctx, std::int64_t i, SimulatedFrame& frame,
                       FrameRecord& record) {
  record = FrameRecord{};
  ctx.source.RenderPlanned(i, frame);
  const auto camera = static_cast<std::size_t>(frame.timing.camera);
  const std::string& camera_id = ctx.source.rig().cameras[camera].id.str();
  std::string image_name;
  if (ctx.options.write_frames) {
    image_name =
        fmt::format("frames/{}/{:08d}.png", ctx.camera_folders[camera], frame.timing.sequence);
    const capture::FrameFormat format{frame.image.width_px, frame.image.height_px,
                                      frame.image.format, frame.image.stride_bytes()};
    auto png = capture::EncodeFramePng(frame.image.data, format, ctx.options.png_compression);
    if (!png.ok()) {
      record.status = png.status();
      return;
    }
    record.image_bytes = png.value().size();
    record.status = WriteBytes(ctx.dir / image_name, png.value());
  }
  const SceneTrack& scene = ctx.source.scene();
  for (const MarkerTruth2d& m : frame.truth.markers) {
    record.truth_rows += fmt::format("{},{},{:.9f},{},{:.6f},{:.6f},{:.4f},{:.6f}\n", camera_id,
                                     frame.timing.sequence, frame.mid_exposure_host_s,
                                     scene.marker_names[static_cast<std::size_t>(m.marker)],
                                     m.centre_px.x(), m.centre_px.y(), m.radius_px, m.depth_m);
  }
  if (ctx.options.detections.write) DetectFrame(ctx, i, frame);
  const double sensor_s =
      std::chrono::duration<double>(frame.timing.exposure_start_sensor.time_since_epoch()).count();
  record.frame_row =
      fmt::format("{},{},{:.9f},{:.9f},{:.9f},{},{}\n", camera_id, frame.timing.sequence,
                  frame.timing.exposure_start_host_s, sensor_s, frame.timing.arrival_host_s,
                  frame.truth.markers.size(), image_name);
}

// Renders every planned frame, in chunks over the worker threads, writing
// truth_2d.csv, frames.csv and the PNGs in plan order.
Status RenderFrames(const FrameRenderContext& ctx, TakeSummary& summary) {
  const fs::path& dir = ctx.dir;
  std::ofstream truth_csv(dir / "truth_2d.csv");
  std::ofstream frames_csv(dir / "frames.csv");
  truth_csv << "camera,sequence,mid_exposure_host_s,marker,x_px,y_px,radius_px,depth_m\n";
  frames_csv << "camera,sequence,exposure_start_host_s,sensor_timestamp_s,arrival_host_s,"
                "markers,image\n";

  const int threads =
      std::max(1, ctx.options.threads > 0 ? ctx.options.threads
                                          : static_cast<int>(std::thread::hardware_concurrency()));
  const std::int64_t total = ctx.source.frames_total();
  const std::int64_t chunk = 32 * threads;
  std::vector<FrameRecord> records(static_cast<std::size_t>(std::min<std::int64_t>(chunk, total)));
  for (std::int64_t begin = 0; begin < total; begin += chunk) {
    const std::int64_t end = std::min(total, begin + chunk);
    std::atomic<std::int64_t> next{begin};
    auto work = [&] {
      SimulatedFrame frame;
      for (std::int64_t i = next++; i < end; i = next++) {
        RenderFrameRecord(ctx, i, frame, records[static_cast<std::size_t>(i - begin)]);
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
      if (ctx.options.write_frames) {
        ++summary.images_written;
        summary.image_bytes += record.image_bytes;
      }
    }
  }
  truth_csv.close();
  frames_csv.close();
  if (!truth_csv) return IoError("cannot write " + (dir / "truth_2d.csv").string());
  if (!frames_csv) return IoError("cannot write " + (dir / "frames.csv").string());
  return Status::Ok();
}

Status WriteDetections(const fs::path& dir, const calib::Rig& rig,
                       std::vector<DetectedFrame>& detected, TakeSummary& summary) {
  const std::vector<capture::FrameSet> sets =
      AssembleFrameSets(detected, static_cast<int>(rig.cameras.size()), summary);
  std::vector<CameraId> ids;
  for (const auto& camera : rig.cameras) ids.push_back(camera.id);
  return capture::WriteDetectionsCsv(dir / "detections.csv", sets, ids, HostTime{});
}

// take.json "cameras": each camera's clock and frames folder.
nlohmann::json CamerasJson(const SimulatedFrameSource& source, const TakeWriteOptions& options,
                           const std::vector<std::string>& camera_folders) {
  const calib::Rig& rig = source.rig();
  nlohmann::json clocks = nlohmann::json::array();
  for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
    const CameraClock& clock = source.plan().clocks[c];
    clocks.push_back(
        {{"camera", rig.cameras[c].id.str()},
         {"sensor_offset_s", clock.offset_s},
         {"sensor_drift_ppm", clock.drift_ppm},
         {"rate_hz", clock.rate_hz},
         {"first_exposure_host_s", clock.phase_s},
         {"frames_folder", options.write_frames ? "frames/" + camera_folders[c] : ""}});
  }
  return clocks;
}

// take.json "images": how the frames were rendered.
nlohmann::json ImagesJson(const TakeWriteOptions& options, const RenderOptions& render) {
  return {{"written", options.write_frames},
          {"pixel_format", capture::PixelFormatName(render.format)},
          {"bits", BitsPerPixel(render.format)},
          {"black_level_dn", render.noise.enabled ? render.noise.black_level_dn : 0.0},
          {"read_noise_dn", render.noise.enabled ? render.noise.read_noise_dn : 0.0},
          {"psf_sigma_px", render.psf_sigma_px},
          {"motion_blur_samples", render.motion_blur_samples},
          {"strobe_ring_radius_m", render.strobe_ring_radius_m},
          {"static_reflections_per_camera", render.static_reflections_per_camera}};
}

// take.json "files": the take's files by role.
nlohmann::json FilesJson(const SceneTruth& truth, const TakeProps& props, bool detections) {
  nlohmann::json files = {{"rig", "rig.yaml"},
                          {"markers_3d", "markers.csv"},
                          {"truth_2d", "truth_2d.csv"},
                          {"frames", "frames.csv"}};
  if (truth.motion) files["motion"] = "motion.htr";
  if (!truth.labels.empty()) files["labels"] = "labels.csv";
  if (!truth.repetitions.empty()) files["repetitions"] = "repetitions.csv";
  if (truth.rigid_props) files["props_truth"] = "props_truth.csv";
  if (props.wand) files["wand"] = "wand.yaml";
  if (props.lframe) files["lframe"] = "lframe.yaml";
  if (detections) files["detections"] = "detections.csv";
  for (const auto& extra : truth.extra_files)
    files[fs::path(extra.first).stem().string()] = extra.first;
  return files;
}

// take.json "markers", "lframe" and "wand": the scene's markers and props.
void AddMarkersAndProps(const SceneTrack& scene, const SceneTruth& truth, const TakeProps& props,
                        nlohmann::json& take) {
  nlohmann::json markers = nlohmann::json::array();
  for (int m = 0; m < scene.num_markers(); ++m) {
    markers.push_back({{"name", scene.marker_names[static_cast<std::size_t>(m)]},
                       {"diameter_m", scene.marker_diameter_m[static_cast<std::size_t>(m)]}});
  }
  take["markers"] = markers;
  if (truth.world_from_lframe) {
    nlohmann::json in_lframe = nlohmann::json::array();
    for (const auto& p : truth.lframe_markers_in_lframe_m) {
      in_lframe.push_back(nlohmann::json::array({p.x(), p.y(), p.z()}));
    }
    take["lframe"] = {{"world_from_lframe", TransformJson(*truth.world_from_lframe)},
                      {"markers_in_lframe_m", in_lframe},
                      {"marker_lift_m", truth.lframe_marker_lift_m}};
  }
  if (!truth.wand_marker_positions_m.empty()) {
    take["wand"] = {{"marker_positions_m", truth.wand_marker_positions_m},
                    {"marker_diameter_m", props.wand->marker_diameter_m}};
  }
}

nlohmann::json TakeJson(const SimulatedFrameSource& source, const SceneTruth& truth,
                        const TakeWriteOptions& options, const TakeProps& props,
                        const std::vector<std::string>& camera_folders,
                        const TakeSummary& summary) {
  const TakeWriteOptions::DetectionNoise& detection = options.detections;
  nlohmann::json take;
  take["format"] = "mocap-sim-take";
  take["version"] = kTakeFormatVersion;
  take["scene"] = {{"kind", source.scene().kind}, {"description", truth.description}};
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
  take["cameras"] = CamerasJson(source, options, camera_folders);
  take["images"] = ImagesJson(options, sim.render);
  AddMarkersAndProps(source.scene(), truth, props, take);
  if (detection.write) {
    take["detections"] = {
        {"noise_px", detection.noise_px}, {"outlier_fraction", detection.outlier_fraction},
        {"seed", detection.seed},         {"blobs", summary.detections},
        {"outliers", summary.outliers},   {"host_time_origin_s", 0.0}};
  }
  take["counts"] = {{"frames", summary.frames},
                    {"dropped", summary.dropped},
                    {"observations_2d", summary.observations},
                    {"images", summary.images_written}};
  take["files"] = FilesJson(truth, props, detection.write);
  return take;
}

}  // namespace

Result<TakeSummary> WriteSimulatedTake(const fs::path& dir, const SimulatedFrameSource& source,
                                       const SceneTruth& truth, const TakeWriteOptions& options) {
  MOCAP_RETURN_IF_ERROR(CheckTakeOptions(source, options));
  MOCAP_ASSIGN_OR_RETURN(const TakeProps props, MakeTakeProps(source.scene(), truth));
  const calib::Rig& rig = source.rig();
  std::vector<std::string> camera_folders;
  for (const auto& camera : rig.cameras)
    camera_folders.push_back(capture::FrameFolderName(camera.id));
  MOCAP_RETURN_IF_ERROR(CreateTakeFolders(dir, options, camera_folders));
  MOCAP_RETURN_IF_ERROR(WriteSetupFiles(dir, rig, props, truth));
  MOCAP_RETURN_IF_ERROR(WriteTruthFiles(dir, source, truth));

  TakeSummary summary;
  summary.frames = source.frames_total();
  summary.dropped = source.plan().dropped;
  summary.seconds = source.duration_s();
  std::vector<DetectedFrame> detected(
      options.detections.write ? static_cast<std::size_t>(summary.frames) : 0);
  const FrameRenderContext ctx{dir, source, options, camera_folders, detected};
  MOCAP_RETURN_IF_ERROR(RenderFrames(ctx, summary));
  if (options.detections.write) MOCAP_RETURN_IF_ERROR(WriteDetections(dir, rig, detected, summary));
  const nlohmann::json take = TakeJson(source, truth, options, props, camera_folders, summary);
  MOCAP_RETURN_IF_ERROR(WriteFileAtomically(dir / "take.json", DumpJson(take).text));
  return summary;
}

}  // namespace mocap::simulators
