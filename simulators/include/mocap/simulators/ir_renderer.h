// The IR image a camera with a ring of IR LEDs records: a dark frame with
// read and shot noise, each visible retro-reflective marker a bright disc
// (the projection of a sphere) softened by the lens and smeared by motion
// during the exposure, brighter the closer it is; markers hidden by the body
// or by nearer markers are not drawn; optionally static reflections and the
// strobes of other cameras in view. Alongside, the exact 2-D truth.
// Rendering is sparse: the background comes from a pre-generated noise
// field, and only pixels near blobs are computed.
//
// The model, in short:
// - Dark frame: black level + Gaussian read noise, rounded and clamped,
//   pre-generated once per image size (a little more than one frame's
//   worth, shared by the cameras of that size); a frame copies consecutive
//   stretches of it from a base and per-row shifts picked by the frame seed
//   and the camera, so it costs about a memcpy yet frames and cameras differ.
// - Blob: a disc of the sphere's apparent radius centred on the distorted
//   projection of its centre, blurred by the Gaussian PSF (the pixel's area
//   folded in as extra variance, supersampled when the PSF is sharp) with a
//   radial profile whose flux is exactly that of the disc; symmetric, so its
//   intensity-weighted centroid is the projected centre. Motion blur = the
//   mean over the exposure samples. The disc stays round: the perspective
//   and distortion stretch of a real sphere image is not modelled.
// - Compositing: signals add where blobs overlap (light adds), shot noise
//   (Gaussian, variance proportional to the signal) on every lit pixel, then
//   the sum saturates at the format's maximum.
// - Deterministic: an image depends only on the options, the rig, the scene
//   and the frame seed (own SplitMix64 generator, the same on every platform).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "mocap/calib/rig.h"
#include "mocap/capture/frame.h"
#include "mocap/core/status.h"
#include "mocap/simulators/scene.h"

namespace mocap::simulators {

// Pixel formats are the capture module's (what a V4L2 driver reports).
using capture::BitsPerPixel;
using capture::BytesPerPixel;
using capture::PixelFormat;

// Row-major image, pixel (0,0) = centre of the top-left pixel.
struct IrImage {
  int width_px = 0;
  int height_px = 0;
  PixelFormat format = PixelFormat::kGrey8;
  std::vector<std::uint8_t> data;  // height_px * width_px * BytesPerPixel
  int stride_bytes() const { return width_px * BytesPerPixel(format); }
  // Pixel value in digital numbers (DN) of the format's bit depth.
  int At(int x, int y) const;
};

// Sensor noise in DN at 8-bit scale (scaled by 2^(bits-8) for deeper formats).
struct NoiseOptions {
  double black_level_dn = 2.0;  // mean of a dark pixel
  double read_noise_dn = 0.8;   // standard deviation of a dark pixel
  // Shot noise: variance of a lit pixel grows by this many DN^2 per DN of
  // signal (the inverse of the electrons-per-DN gain).
  double shot_noise_dn2_per_dn = 0.25;
  bool enabled = true;  // false: exact, noise-free images (the black level stays)
};

struct RenderOptions {
  PixelFormat format = PixelFormat::kGrey8;
  NoiseOptions noise;
  // Lens and sensor blur (Gaussian point-spread function), pixels.
  double psf_sigma_px = 0.6;
  // Signal at the centre of a marker image 1 m from the camera, DN at 8-bit
  // scale, before saturation; it falls with distance as 1/d^2 (the strobe's
  // light spreads out and so does the returned light).
  double brightness_at_1m_dn = 2400.0;
  // Positions sampled across the exposure for motion blur (1 = none), at
  // most 64. The caller builds the samples (Render's exposure_samples).
  int motion_blur_samples = 4;
  // Other cameras' LED rings seen as bright discs of this radius (0 = off),
  // where the other camera faces this one (this one is in front of it).
  // A resolved light source: the brightness does not fall with distance.
  double strobe_ring_radius_m = 0.04;
  double strobe_brightness_dn = 255.0;
  // Static reflections per camera: bright spots at fixed pixels (0 = none),
  // radius range in pixels, and their brightness (DN at 8-bit scale).
  int static_reflections_per_camera = 0;
  double reflection_radius_min_px = 1.5;
  double reflection_radius_max_px = 4.0;
  double reflection_brightness_dn = 255.0;
  // Marker sphere diameters, metres: per marker in SceneTrack::marker_names
  // order (pass SceneTrack::marker_diameter_m), or empty to give every marker
  // `marker_diameter_m`. SceneSnapshot carries positions only.
  std::vector<double> marker_diameters_m;
  double marker_diameter_m = 0.014;
  std::uint32_t seed = 1;  // noise field and reflection placement
};
// Checks every field's range; the message names the field.
Status ValidateRenderOptions(const RenderOptions& options);

// One marker seen by one camera.
struct MarkerTruth2d {
  int marker = 0;             // index into SceneTrack::marker_names
  Eigen::Vector2d centre_px;  // projection of the sphere centre at mid-exposure
  // Apparent radius of the disc: the equal-area circle of the sphere's
  // silhouette through the local projection (distortion included); on the
  // axis f tan(asin(r / d)).
  double radius_px = 0.0;
  double depth_m = 0.0;  // distance along the optical axis
};

// Exact truth for one camera frame. Markers are listed (in marker order)
// when their centre is in front of the camera, inside the image and not
// hidden at mid-exposure: the line of sight from the camera centre to the
// marker centre meets no capsule and no nearer marker's sphere; exactly
// those are drawn. Strobes are hidden by capsules only.
struct CameraFrameTruth {
  std::vector<MarkerTruth2d> markers;
  std::vector<Eigen::Vector2d> strobes_px;      // other cameras in view
  std::vector<Eigen::Vector2d> reflections_px;  // this camera's static spots
};

class IrRenderer {
 public:
  // Precomputes the noise field(s) and, per camera, the static reflections
  // and the strobes in view. Fails on invalid options, an invalid rig or one with no
  // cameras. (A camera index out of range, or snapshots that disagree with
  // each other or with options.marker_diameters_m, are programming errors
  // and abort.)
  static Result<IrRenderer> Create(const calib::Rig& rig, const RenderOptions& options);

  const RenderOptions& options() const { return options_; }

  // Truth only (for takes without frames): visibility and projection of the
  // scene at mid-exposure for camera `camera` (index into the rig).
  void ComputeTruth(int camera, const SceneSnapshot& mid_exposure, CameraFrameTruth& truth) const;

  // Renders camera `camera`. Truth and visibility come from `mid_exposure`;
  // the blobs are the mean over `exposure_samples`, the scene at the centres
  // of equal sub-intervals of the exposure (size >= 1; one sample = no
  // motion blur; at most 64, each with mid_exposure's marker count).
  // `frame_seed` picks this frame's noise, so a frame renders the same
  // whatever the order. Reuses the storage of `image` and `truth`: no
  // allocation once they have grown. Thread-safe (const, no shared state).
  // Brightness per sample: brightness_at_1m_dn / d^2, d the distance (m).
  void Render(int camera, const SceneSnapshot& mid_exposure,
              std::span<const SceneSnapshot> exposure_samples, std::uint64_t frame_seed,
              IrImage& image, CameraFrameTruth& truth) const;

 private:
  IrRenderer() = default;
  struct CameraState;  // defined in the .cc: model, pose, noise field, reflections
  RenderOptions options_;
  std::vector<std::shared_ptr<const CameraState>> cameras_;
};

}  // namespace mocap::simulators
