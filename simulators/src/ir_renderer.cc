#include "mocap/simulators/ir_renderer.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>

#include "mocap/core/text.h"

namespace mocap::simulators {
namespace {

// Exposure samples one blob can average (a fixed array on the stack keeps
// Render free of allocation).
constexpr int kMaxExposureSamples = 64;
constexpr double kSqrt2 = 1.41421356237309505;
constexpr double kPiD = 3.14159265358979324;

// SplitMix64 finaliser: turns counters and seeds into well-mixed 64 bits.
std::uint64_t Mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// A SplitMix64 stream: fast, seedable, and the same on every platform (the
// <random> distributions are not), so a frame renders identically everywhere.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next() { return Mix(state_++); }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)

 private:
  std::uint64_t state_;
};

// Standard normal deviates as the quantiles Phi^-1((i + 0.5) / N): a draw is
// one table read at a random index (no log, sqrt or cos per pixel). The
// table's tails end at 3.9 sigma, far enough for sensor noise.
constexpr int kGaussianBits = 14;
const std::array<float, 1 << kGaussianBits>& GaussianTable() {
  static const auto table = [] {
    constexpr int n = 1 << kGaussianBits;
    std::array<float, n> t{};
    // Newton on Phi(x) = p from the centre outwards, each root starting from
    // its inner neighbour; on either side Phi is concave towards the tail,
    // so the iteration approaches the root monotonically.
    double x = 0.0;
    for (int i = n / 2; i < n; ++i) {
      const double p = (i + 0.5) / n;
      for (int iteration = 0; iteration < 50; ++iteration) {
        const double cdf = 0.5 * std::erfc(-x / kSqrt2);
        const double pdf = std::exp(-0.5 * x * x) / std::sqrt(2.0 * kPiD);
        const double step = (p - cdf) / pdf;
        x += step;
        if (std::abs(step) < 1e-12) break;
      }
      t[static_cast<std::size_t>(i)] = static_cast<float>(x);
      t[static_cast<std::size_t>(n - 1 - i)] = static_cast<float>(-x);
    }
    return t;
  }();
  return table;
}

float Gaussian(const std::array<float, 1 << kGaussianBits>& table, Rng& rng) {
  return table[static_cast<std::size_t>(rng.Next() >> (64 - kGaussianBits))];
}

// erf on [-kErfRange, kErfRange] with linear interpolation (error < 4e-5),
// +-1 beyond. Blob pixels cost one or two lookups instead of libm calls.
constexpr double kErfRange = 6.0;
constexpr int kErfSteps = 128;  // per unit of the argument
constexpr int kErfSize = static_cast<int>(2 * kErfRange * kErfSteps) + 2;
const std::array<float, kErfSize>& ErfTable() {
  static const auto table = [] {
    std::array<float, kErfSize> t{};
    for (int i = 0; i < kErfSize; ++i) {
      t[static_cast<std::size_t>(i)] =
          static_cast<float>(std::erf(i / double(kErfSteps) - kErfRange));
    }
    return t;
  }();
  return table;
}

// `u` is the argument already in table units: t * kErfSteps + kErfRange * kErfSteps.
inline float ErfLookup(const float* table, float u) {
  u = std::clamp(u, 0.0f, static_cast<float>(kErfSize - 2));
  const int i = static_cast<int>(u);
  const float f = u - static_cast<float>(i);
  return table[i] + f * (table[i + 1] - table[i]);
}

double SquaredDistancePointSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                   const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double length2 = ab.squaredNorm();
  const double t = length2 > 0.0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).squaredNorm();
}

// Closest approach of segments p0-p1 and q0-q1 (Ericson, Real-Time Collision
// Detection, 5.1.9), squared.
double SquaredDistanceSegmentSegment(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                     const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0;
  const Eigen::Vector3d d2 = q1 - q0;
  const Eigen::Vector3d r = p0 - q0;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  constexpr double kTiny = 1e-18;
  double s = 0.0;
  double t = 0.0;
  if (a <= kTiny && e <= kTiny) return r.squaredNorm();
  if (a <= kTiny) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kTiny) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denominator = a * e - b * b;
      s = denominator > kTiny ? std::clamp((b * f - c * e) / denominator, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p0 + s * d1 - (q0 + t * d2)).squaredNorm();
}

bool CapsulesBlock(const Eigen::Vector3d& from_in_world, const Eigen::Vector3d& to_in_world,
                   const std::vector<Capsule>& capsules) {
  for (const Capsule& capsule : capsules) {
    if (SquaredDistanceSegmentSegment(from_in_world, to_in_world, capsule.a_in_world_m,
                                      capsule.b_in_world_m) < capsule.radius_m * capsule.radius_m) {
      return true;
    }
  }
  return false;
}

// Radius of the circle with the area of a sphere's silhouette, linearised at
// its centre: the tangent cone's cross-section (radius r d / sqrt(d^2 - r^2)
// at distance d) mapped through the projection Jacobian, distortion
// included. On the optical axis of a pinhole this is f tan(asin(r / d)).
double ApparentRadiusPx(const Eigen::Vector3d& centre_in_cam,
                        const Eigen::Matrix<double, 2, 3>& jacobian, double radius_m) {
  const double d = centre_in_cam.norm();
  const Eigen::Vector3d u = centre_in_cam.unitOrthogonal();
  const Eigen::Vector3d v = (centre_in_cam / d).cross(u);
  Eigen::Matrix2d image_from_plane;
  image_from_plane << jacobian * u, jacobian * v;
  const double cone_radius_m = radius_m * d / std::sqrt(d * d - radius_m * radius_m);
  return cone_radius_m * std::sqrt(std::abs(image_from_plane.determinant()));
}

// The blob profile: a disc of radius R blurred by a Gaussian of sigma s is
// approximated radially by the slab [-R, R] blurred in 1-D,
//   g(r) = (erf((R - r) / (sqrt2 s)) + erf((R + r) / (sqrt2 s))) / 2,
// which is the exact edge profile for R >> s and a Gaussian for R << s.
// Scaling it by FluxScale makes its integral pi R^2 (that of the disc), which
// also makes its peak R^2 / (2 s^2) for R << s, as the exact convolution has.
// The integral of g over the plane is
//   2 pi s^2 ((rho^2 + 1)(Phi(rho) - 1/2) + rho phi(rho)),  rho = R / s.
double FluxScale(double radius_px, double sigma_px) {
  const double rho = radius_px / sigma_px;
  const double phi = std::exp(-0.5 * rho * rho) / std::sqrt(2.0 * kPiD);
  const double cdf_minus_half = 0.5 * std::erf(rho / kSqrt2);
  return rho * rho / (2.0 * ((rho * rho + 1.0) * cdf_minus_half + rho * phi));
}

// Derived once per call from the options: format scale and PSF sampling.
struct Raster {
  double gain = 1.0;  // DN of the format per DN at 8-bit scale
  int max_dn = 255;
  // The pixel's area is folded into the PSF: a box of width w adds w^2 / 12
  // to the variance. With `subsamples`^2 points per pixel the box left per
  // point is 1/subsamples wide; enough points that the sampling rate stays
  // above the blob's band limit (no aliasing bias in the centroid).
  double sigma_px = 0.6;
  int subsamples = 1;
  double shot_variance_per_dn = 0.0;  // DN^2 of the format per DN of signal
  bool noise = true;
};

Raster MakeRaster(const RenderOptions& options) {
  Raster r;
  const int bits = BitsPerPixel(options.format);
  r.gain = std::ldexp(1.0, bits - 8);
  r.max_dn = (1 << bits) - 1;
  r.subsamples = std::clamp(static_cast<int>(std::ceil(0.55 / options.psf_sigma_px)), 1, 8);
  r.sigma_px = std::sqrt(options.psf_sigma_px * options.psf_sigma_px +
                         1.0 / (12.0 * r.subsamples * r.subsamples));
  r.noise = options.noise.enabled;
  r.shot_variance_per_dn = options.noise.shot_noise_dn2_per_dn * r.gain;
  return r;
}

// One position of a blob during the exposure.
struct BlobSample {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  double radius_px = 0.0;
  double amplitude_dn = 0.0;  // peak signal of an unblurred disc, format DN
};

template <int kBytes>
inline int LoadPixel(const std::uint8_t* p) {
  if constexpr (kBytes == 1) {
    return p[0];
  } else {
    return p[0] | (p[1] << 8);
  }
}

template <int kBytes>
inline void StorePixel(std::uint8_t* p, int value) {
  if constexpr (kBytes == 1) {
    p[0] = static_cast<std::uint8_t>(value);
  } else {
    p[0] = static_cast<std::uint8_t>(value & 0xff);
    p[1] = static_cast<std::uint8_t>(value >> 8);
  }
}

// One exposure sample's blob, ready for the pixel loop.
struct PreparedBlob {
  float cx, cy;        // relative to the box origin
  float radius_units;  // R in erf-table units
  float scale;         // amplitude / 2 / samples / points per pixel
  float cull2;         // squared radius beyond which the blob is ~0
};

// The samples' blobs worth drawing and the pixel box they cover.
struct PreparedBlobs {
  std::array<PreparedBlob, kMaxExposureSamples> blobs;
  int count = 0;
  int x0 = 0, x1 = -1, y0 = 0, y1 = -1;  // inclusive pixel box; empty when x0 > x1
};

PreparedBlobs PrepareBlobs(std::span<const BlobSample> samples, const Raster& raster,
                           const IrImage& image) {
  PreparedBlobs out;
  const double to_units = kErfSteps / (kSqrt2 * raster.sigma_px);
  const int points = raster.subsamples * raster.subsamples;
  double min_x = 1e300, max_x = -1e300, min_y = 1e300, max_y = -1e300;
  for (const BlobSample& s : samples) {
    if (!(s.amplitude_dn > 0.0) || !(s.radius_px > 0.0)) continue;
    const double amplitude = s.amplitude_dn * FluxScale(s.radius_px, raster.sigma_px);
    // Reach out until the tail is below 1/20 DN of the format.
    double reach = 3.0;
    while (reach < 7.0 && 0.5 * std::erfc(reach / kSqrt2) * amplitude > 0.05 * raster.gain) {
      reach += 0.5;
    }
    const double cull = s.radius_px + reach * raster.sigma_px;
    min_x = std::min(min_x, s.centre_px.x() - cull);
    max_x = std::max(max_x, s.centre_px.x() + cull);
    min_y = std::min(min_y, s.centre_px.y() - cull);
    max_y = std::max(max_y, s.centre_px.y() + cull);
    PreparedBlob& p = out.blobs[static_cast<std::size_t>(out.count++)];
    p.cx = static_cast<float>(s.centre_px.x());
    p.cy = static_cast<float>(s.centre_px.y());
    p.radius_units = static_cast<float>(s.radius_px * to_units);
    p.scale = static_cast<float>(0.5 * amplitude / (samples.size() * points));
    p.cull2 = static_cast<float>(cull * cull);
  }
  if (out.count == 0) return out;
  // Sample points lie up to half a pixel from the pixel centre.
  out.x0 = std::max(0, static_cast<int>(std::ceil(min_x - 0.5)));
  out.x1 = std::min(image.width_px - 1, static_cast<int>(std::floor(max_x + 0.5)));
  out.y0 = std::max(0, static_cast<int>(std::ceil(min_y - 0.5)));
  out.y1 = std::min(image.height_px - 1, static_cast<int>(std::floor(max_y + 0.5)));
  if (out.x0 > out.x1 || out.y0 > out.y1) return out;
  // Centres relative to the box origin keep float coordinates exact enough.
  for (int k = 0; k < out.count; ++k) {
    out.blobs[static_cast<std::size_t>(k)].cx -= static_cast<float>(out.x0);
    out.blobs[static_cast<std::size_t>(k)].cy -= static_cast<float>(out.y0);
  }
  return out;
}

// Adds the mean of the samples' blobs (with shot noise) to the image, over
// their common bounding box only. Signals add where blobs overlap, as light
// does; the sum saturates at the format's maximum.
template <int kBytes, bool kOnePoint>
void DrawBlobTyped(std::span<const BlobSample> samples, const Raster& raster, Rng& rng,
                   IrImage& image) {
  const PreparedBlobs blobs = PrepareBlobs(samples, raster, image);
  if (blobs.count == 0 || blobs.x0 > blobs.x1 || blobs.y0 > blobs.y1) return;
  const auto& prepared = blobs.blobs;
  const int count = blobs.count;
  const int x0 = blobs.x0, x1 = blobs.x1, y0 = blobs.y0, y1 = blobs.y1;
  const double to_units = kErfSteps / (kSqrt2 * raster.sigma_px);
  const float* erf_table = ErfTable().data();
  const auto& gaussian = GaussianTable();
  const float offset_units = static_cast<float>(kErfRange * kErfSteps);
  const float units = static_cast<float>(to_units);
  const int n = raster.subsamples;
  const float step = 1.0f / static_cast<float>(n);
  const float first = 0.5f * step - 0.5f;
  const int stride = image.stride_bytes();
  for (int y = y0; y <= y1; ++y) {
    std::uint8_t* row = image.data.data() + static_cast<std::size_t>(y) * stride;
    for (int x = x0; x <= x1; ++x) {
      float signal = 0.0f;
      for (int k = 0; k < count; ++k) {
        const PreparedBlob& p = prepared[static_cast<std::size_t>(k)];
        const float dx0 = static_cast<float>(x - x0) - p.cx + first;
        const float dy0 = static_cast<float>(y - y0) - p.cy + first;
        const auto profile = [&](float dx, float dy) {
          const float r2 = dx * dx + dy * dy;
          if (r2 >= p.cull2) return 0.0f;
          const float r_units = std::sqrt(r2) * units;
          return ErfLookup(erf_table, p.radius_units - r_units + offset_units) +
                 ErfLookup(erf_table, p.radius_units + r_units + offset_units);
        };
        float sum = 0.0f;
        if constexpr (kOnePoint) {
          sum = profile(dx0, dy0);
        } else {
          for (int j = 0; j < n; ++j) {
            for (int i = 0; i < n; ++i) sum += profile(dx0 + i * step, dy0 + j * step);
          }
        }
        signal += sum * p.scale;
      }
      if (!(signal > 0.0f)) continue;
      if (raster.noise) {
        signal += std::sqrt(static_cast<float>(raster.shot_variance_per_dn) * signal) *
                  Gaussian(gaussian, rng);
      }
      std::uint8_t* pixel = row + static_cast<std::size_t>(x) * kBytes;
      const int value = LoadPixel<kBytes>(pixel) + static_cast<int>(std::lrint(signal));
      StorePixel<kBytes>(pixel, std::clamp(value, 0, raster.max_dn));
    }
  }
}

void DrawBlob(std::span<const BlobSample> samples, const Raster& raster, Rng& rng, IrImage& image) {
  // The default PSF needs one point per pixel: that case gets its own loop.
  const bool one_point = raster.subsamples == 1;
  if (BytesPerPixel(image.format) == 1) {
    one_point ? DrawBlobTyped<1, true>(samples, raster, rng, image)
              : DrawBlobTyped<1, false>(samples, raster, rng, image);
  } else {
    one_point ? DrawBlobTyped<2, true>(samples, raster, rng, image)
              : DrawBlobTyped<2, false>(samples, raster, rng, image);
  }
}

struct Spot {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  double radius_px = 0.0;
};

struct StrobeSource {
  Eigen::Vector3d centre_in_world_m = Eigen::Vector3d::Zero();  // the other camera's centre
  Spot spot;  // where its ring appears in this camera
};

// Per camera, fixed for the renderer's life (the base of CameraState, so the
// helpers here can name it).
struct CameraData {
  calib::CameraModel model;
  RigidTransform cam_from_world;
  Eigen::Vector3d centre_in_world_m = Eigen::Vector3d::Zero();
  std::uint64_t noise_key = 0;  // mixed into every frame seed of this camera
  // Dark-frame noise in the image format's bytes; a frame copies its rows
  // from offsets picked by the frame seed (and noise_key). Cameras of one
  // size share a field: the statistics are the same, the offsets differ,
  // and six cameras' fields plus frames would not stay in the cache.
  std::shared_ptr<const std::vector<std::uint8_t>> noise_field;
  std::int64_t noise_field_px = 0;
  std::vector<Spot> reflections;
  std::vector<StrobeSource> strobes;  // other cameras facing this one, in view
};

Status RangeError(const std::string& field, double value, const std::string& range) {
  return InvalidArgumentError("render options: " + field + " = " +
                              text::FormatSignificant(value, 6) + " must be " + range);
}

Status CheckRange(const std::string& field, double value, double low, double high) {
  if (std::isfinite(value) && value >= low && value <= high) return Status::Ok();
  return RangeError(
      field, value,
      "in [" + text::FormatSignificant(low, 6) + ", " + text::FormatSignificant(high, 6) + "]");
}

Status CheckPositive(const std::string& field, double value, double high) {
  if (std::isfinite(value) && value > 0.0 && value <= high) return Status::Ok();
  return RangeError(field, value, "in (0, " + text::FormatSignificant(high, 6) + "]");
}

// Noise-free: all pixels at the black level.
std::shared_ptr<const std::vector<std::uint8_t>> MakeNoiseField(std::int64_t field_px,
                                                                const RenderOptions& options,
                                                                const Raster& raster,
                                                                std::uint64_t camera_key) {
  const int bytes = BytesPerPixel(options.format);
  const auto& gaussian = GaussianTable();
  auto field =
      std::make_shared<std::vector<std::uint8_t>>(static_cast<std::size_t>(field_px * bytes));
  Rng field_rng(Mix(camera_key ^ 0x6669656c64ULL));  // "field"
  const double black_dn = options.noise.black_level_dn * raster.gain;
  const double read_dn = options.noise.read_noise_dn * raster.gain;
  for (std::int64_t i = 0; i < field_px; ++i) {
    const double value =
        raster.noise ? black_dn + read_dn * Gaussian(gaussian, field_rng) : black_dn;
    const int dn = std::clamp(static_cast<int>(std::lrint(value)), 0, raster.max_dn);
    std::uint8_t* p = field->data() + i * bytes;
    if (bytes == 1) {
      StorePixel<1>(p, dn);
    } else {
      StorePixel<2>(p, dn);
    }
  }
  return field;
}

// The camera's static reflections, at seeded places and sizes.
std::vector<Spot> MakeReflections(const RenderOptions& options, int width, int height,
                                  std::uint64_t camera_key) {
  std::vector<Spot> reflections;
  Rng spot_rng(Mix(camera_key ^ 0x73706f74ULL));  // "spot"
  for (int k = 0; k < options.static_reflections_per_camera; ++k) {
    Spot spot;
    spot.centre_px = {spot_rng.Uniform() * (width - 1), spot_rng.Uniform() * (height - 1)};
    spot.radius_px =
        options.reflection_radius_min_px +
        spot_rng.Uniform() * (options.reflection_radius_max_px - options.reflection_radius_min_px);
    reflections.push_back(spot);
  }
  return reflections;
}

// The other cameras' strobe rings that camera c sees.
std::vector<StrobeSource> FindStrobes(const calib::Rig& rig, int c,
                                      const Eigen::Vector3d& centre_in_world_m,
                                      const RenderOptions& options) {
  const calib::RigCamera& camera = rig.cameras[static_cast<std::size_t>(c)];
  std::vector<StrobeSource> strobes;
  for (int other = 0; other < static_cast<int>(rig.cameras.size()); ++other) {
    if (other == c) continue;
    const calib::RigCamera& source = rig.cameras[static_cast<std::size_t>(other)];
    const Eigen::Vector3d source_in_world = source.cam_from_world.Inverse().translation_m();
    // The LEDs face forward: only cameras in front of the source see them.
    if (!((source.cam_from_world * centre_in_world_m).z() > 0.0)) continue;
    const Eigen::Vector3d source_in_cam = camera.cam_from_world * source_in_world;
    Eigen::Matrix<double, 2, 3> jacobian;
    const auto pixel = camera.model.Project(source_in_cam, &jacobian);
    if (!pixel || !camera.model.InImage(*pixel)) continue;
    if (!(source_in_cam.norm() > options.strobe_ring_radius_m)) continue;
    StrobeSource strobe;
    strobe.centre_in_world_m = source_in_world;
    strobe.spot.centre_px = *pixel;
    strobe.spot.radius_px = ApparentRadiusPx(source_in_cam, jacobian, options.strobe_ring_radius_m);
    strobes.push_back(strobe);
  }
  return strobes;
}

// Background: the frame's rows are consecutive stretches of the noise
// field from a base picked by the frame seed, each shifted by up to a row
// (also by the seed), so neighbouring rows and successive frames differ
// while the reads stream through memory like one memcpy.
void FillBackground(const CameraData& cam, std::uint64_t frame_key, int bytes, IrImage& image) {
  const std::size_t row_bytes = static_cast<std::size_t>(image.stride_bytes());
  const std::uint64_t width = static_cast<std::uint64_t>(image.width_px);
  const std::uint64_t frame_px = width * static_cast<std::uint64_t>(image.height_px);
  const std::uint64_t bases = static_cast<std::uint64_t>(cam.noise_field_px) - frame_px - width + 1;
  const std::uint8_t* field =
      cam.noise_field->data() + Mix(frame_key) % bases * static_cast<std::uint64_t>(bytes);
  for (int y = 0; y < image.height_px; ++y) {
    const std::uint64_t row = static_cast<std::uint64_t>(y);
    const std::uint64_t shift_px = Mix(frame_key + row + 1) % (width + 1);
    std::memcpy(image.data.data() + row * row_bytes,
                field + (row * width + shift_px) * static_cast<std::uint64_t>(bytes), row_bytes);
  }
}

// The marker's blob in each exposure sample, into blob[0..count); returns
// the count (the number of samples).
std::size_t MarkerSamples(const CameraData& cam, const RenderOptions& options, const Raster& raster,
                          int marker, std::span<const SceneSnapshot> exposure_samples,
                          std::array<BlobSample, kMaxExposureSamples>& blob) {
  const std::vector<double>& diameters = options.marker_diameters_m;
  const double brightness_dn_m2 = options.brightness_at_1m_dn * raster.gain;
  const auto m = static_cast<std::size_t>(marker);
  const double radius_m = 0.5 * (diameters.empty() ? options.marker_diameter_m : diameters[m]);
  std::size_t count = 0;
  for (const SceneSnapshot& sample : exposure_samples) {
    // A sample where the marker is missing or unprojectable adds nothing:
    // the marker was lit for less of the exposure.
    BlobSample& b = blob[count];
    b = {};
    ++count;
    const Eigen::Vector3d& marker_in_world = sample.marker_in_world_m[m];
    if (!marker_in_world.allFinite()) continue;
    const Eigen::Vector3d marker_in_cam = cam.cam_from_world * marker_in_world;
    const double distance2_m2 = marker_in_cam.squaredNorm();
    if (!(distance2_m2 > radius_m * radius_m)) continue;
    Eigen::Matrix<double, 2, 3> jacobian;
    const auto pixel = cam.model.Project(marker_in_cam, &jacobian);
    if (!pixel) continue;
    b.centre_px = *pixel;
    b.radius_px = ApparentRadiusPx(marker_in_cam, jacobian, radius_m);
    b.amplitude_dn = brightness_dn_m2 / distance2_m2;
  }
  return count;
}

}  // namespace

struct IrRenderer::CameraState : CameraData {};

int IrImage::At(int x, int y) const {
  MOCAP_CHECK(x >= 0 && y >= 0 && x < width_px && y < height_px,
              "IrImage::At(" + std::to_string(x) + ", " + std::to_string(y) + ") outside " +
                  std::to_string(width_px) + "x" + std::to_string(height_px));
  const std::uint8_t* p = data.data() + static_cast<std::size_t>(y) * stride_bytes() +
                          static_cast<std::size_t>(x) * BytesPerPixel(format);
  return format == PixelFormat::kGrey8 ? LoadPixel<1>(p) : LoadPixel<2>(p);
}

Status ValidateRenderOptions(const RenderOptions& o) {
  if (o.format != PixelFormat::kGrey8 && o.format != PixelFormat::kY10 &&
      o.format != PixelFormat::kY16) {
    return InvalidArgumentError("render options: format " +
                                std::to_string(static_cast<int>(o.format)) +
                                " is not a PixelFormat");
  }
  MOCAP_RETURN_IF_ERROR(CheckRange("noise.black_level_dn", o.noise.black_level_dn, 0.0, 128.0));
  MOCAP_RETURN_IF_ERROR(CheckRange("noise.read_noise_dn", o.noise.read_noise_dn, 0.0, 64.0));
  MOCAP_RETURN_IF_ERROR(
      CheckRange("noise.shot_noise_dn2_per_dn", o.noise.shot_noise_dn2_per_dn, 0.0, 64.0));
  MOCAP_RETURN_IF_ERROR(CheckRange("psf_sigma_px", o.psf_sigma_px, 0.05, 20.0));
  MOCAP_RETURN_IF_ERROR(CheckPositive("brightness_at_1m_dn", o.brightness_at_1m_dn, 1e7));
  if (o.motion_blur_samples < 1 || o.motion_blur_samples > kMaxExposureSamples) {
    return RangeError("motion_blur_samples", o.motion_blur_samples,
                      "in [1, " + std::to_string(kMaxExposureSamples) + "]");
  }
  MOCAP_RETURN_IF_ERROR(CheckRange("strobe_ring_radius_m", o.strobe_ring_radius_m, 0.0, 1.0));
  MOCAP_RETURN_IF_ERROR(CheckRange("strobe_brightness_dn", o.strobe_brightness_dn, 0.0, 1e7));
  if (o.static_reflections_per_camera < 0 || o.static_reflections_per_camera > 10000) {
    return RangeError("static_reflections_per_camera", o.static_reflections_per_camera,
                      "in [0, 10000]");
  }
  MOCAP_RETURN_IF_ERROR(
      CheckPositive("reflection_radius_min_px", o.reflection_radius_min_px, 100.0));
  MOCAP_RETURN_IF_ERROR(CheckRange("reflection_radius_max_px", o.reflection_radius_max_px,
                                   o.reflection_radius_min_px, 100.0));
  MOCAP_RETURN_IF_ERROR(
      CheckRange("reflection_brightness_dn", o.reflection_brightness_dn, 0.0, 1e7));
  MOCAP_RETURN_IF_ERROR(CheckPositive("marker_diameter_m", o.marker_diameter_m, 1.0));
  for (std::size_t m = 0; m < o.marker_diameters_m.size(); ++m) {
    MOCAP_RETURN_IF_ERROR(CheckPositive("marker_diameters_m[" + std::to_string(m) + "]",
                                        o.marker_diameters_m[m], 1.0));
  }
  return Status::Ok();
}

Result<IrRenderer> IrRenderer::Create(const calib::Rig& rig, const RenderOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateRenderOptions(options));
  MOCAP_RETURN_IF_ERROR(calib::ValidateRig(rig));
  if (rig.cameras.empty()) return InvalidArgumentError("IR renderer: the rig has no cameras");
  const Raster raster = MakeRaster(options);
  IrRenderer renderer;
  renderer.options_ = options;
  const int num_cameras = static_cast<int>(rig.cameras.size());
  for (int c = 0; c < num_cameras; ++c) {
    const calib::RigCamera& camera = rig.cameras[static_cast<std::size_t>(c)];
    auto state = std::make_shared<CameraState>();
    state->model = camera.model;
    state->cam_from_world = camera.cam_from_world;
    state->centre_in_world_m = camera.cam_from_world.Inverse().translation_m();
    const std::uint64_t camera_key = Mix(Mix(options.seed) ^ static_cast<std::uint64_t>(c));
    state->noise_key = Mix(camera_key ^ 0x6e6f697365ULL);  // "noise"
    const int width = camera.model.width_px();
    const int height = camera.model.height_px();

    // The noise field: a little more than one frame (a frame starts at any of
    // W*H/4 bases), so the copy source stays cache-sized.
    const std::int64_t frame_px = static_cast<std::int64_t>(width) * height;
    state->noise_field_px = frame_px + (raster.noise ? frame_px / 4 : 0) + width;
    for (const auto& earlier : renderer.cameras_) {
      if (earlier->model.width_px() == width && earlier->model.height_px() == height) {
        state->noise_field = earlier->noise_field;
        break;
      }
    }
    if (state->noise_field == nullptr) {
      state->noise_field = MakeNoiseField(state->noise_field_px, options, raster, camera_key);
    }
    state->reflections = MakeReflections(options, width, height, camera_key);
    if (options.strobe_ring_radius_m > 0.0) {
      state->strobes = FindStrobes(rig, c, state->centre_in_world_m, options);
    }
    renderer.cameras_.push_back(std::move(state));
  }
  return renderer;
}

void IrRenderer::ComputeTruth(int camera, const SceneSnapshot& mid_exposure,
                              CameraFrameTruth& truth) const {
  MOCAP_CHECK(camera >= 0 && camera < static_cast<int>(cameras_.size()),
              "IrRenderer: camera " + std::to_string(camera) + " not in the rig of " +
                  std::to_string(cameras_.size()));
  const CameraData& cam = *cameras_[static_cast<std::size_t>(camera)];
  const std::vector<Eigen::Vector3d>& markers = mid_exposure.marker_in_world_m;
  const std::vector<double>& diameters = options_.marker_diameters_m;
  MOCAP_CHECK(diameters.empty() || diameters.size() == markers.size(),
              "IrRenderer: the snapshot has " + std::to_string(markers.size()) +
                  " markers but options give " + std::to_string(diameters.size()) + " diameters");
  const auto radius_m = [&](std::size_t m) {
    return 0.5 * (diameters.empty() ? options_.marker_diameter_m : diameters[m]);
  };
  truth.markers.clear();
  truth.strobes_px.clear();
  truth.reflections_px.clear();
  for (const Spot& spot : cam.reflections) truth.reflections_px.push_back(spot.centre_px);
  for (const StrobeSource& strobe : cam.strobes) {
    if (!CapsulesBlock(cam.centre_in_world_m, strobe.centre_in_world_m, mid_exposure.capsules)) {
      truth.strobes_px.push_back(strobe.spot.centre_px);
    }
  }
  for (std::size_t m = 0; m < markers.size(); ++m) {
    const Eigen::Vector3d& marker_in_world = markers[m];
    if (!marker_in_world.allFinite()) continue;
    const Eigen::Vector3d marker_in_cam = cam.cam_from_world * marker_in_world;
    const double radius = radius_m(m);
    const double distance_m = marker_in_cam.norm();
    if (!(distance_m > radius)) continue;  // the camera is inside the sphere
    Eigen::Matrix<double, 2, 3> jacobian;
    const auto pixel = cam.model.Project(marker_in_cam, &jacobian);
    if (!pixel || !cam.model.InImage(*pixel)) continue;
    if (CapsulesBlock(cam.centre_in_world_m, marker_in_world, mid_exposure.capsules)) continue;
    bool hidden = false;
    for (std::size_t j = 0; j < markers.size() && !hidden; ++j) {
      if (j == m || !markers[j].allFinite()) continue;
      const double radius_j = radius_m(j);
      hidden = (markers[j] - cam.centre_in_world_m).norm() < distance_m &&
               SquaredDistancePointSegment(markers[j], cam.centre_in_world_m, marker_in_world) <
                   radius_j * radius_j;
    }
    if (hidden) continue;
    MarkerTruth2d observation;
    observation.marker = static_cast<int>(m);
    observation.centre_px = *pixel;
    observation.radius_px = ApparentRadiusPx(marker_in_cam, jacobian, radius);
    observation.depth_m = marker_in_cam.z();
    truth.markers.push_back(observation);
  }
}

void IrRenderer::Render(int camera, const SceneSnapshot& mid_exposure,
                        std::span<const SceneSnapshot> exposure_samples, std::uint64_t frame_seed,
                        IrImage& image, CameraFrameTruth& truth) const {
  ComputeTruth(camera, mid_exposure, truth);  // also checks `camera`
  MOCAP_CHECK(!exposure_samples.empty() && exposure_samples.size() <= kMaxExposureSamples,
              "IrRenderer: " + std::to_string(exposure_samples.size()) +
                  " exposure samples; give 1 to " + std::to_string(kMaxExposureSamples));
  for (const SceneSnapshot& sample : exposure_samples) {
    MOCAP_CHECK(sample.marker_in_world_m.size() == mid_exposure.marker_in_world_m.size(),
                "IrRenderer: an exposure sample has " +
                    std::to_string(sample.marker_in_world_m.size()) + " markers, mid-exposure " +
                    std::to_string(mid_exposure.marker_in_world_m.size()));
  }
  const CameraData& cam = *cameras_[static_cast<std::size_t>(camera)];
  const Raster raster = MakeRaster(options_);
  const int bytes = BytesPerPixel(options_.format);
  image.width_px = cam.model.width_px();
  image.height_px = cam.model.height_px();
  image.format = options_.format;
  const std::size_t row_bytes = static_cast<std::size_t>(image.stride_bytes());
  image.data.resize(row_bytes * static_cast<std::size_t>(image.height_px));

  const std::uint64_t frame_key = Mix(frame_seed ^ cam.noise_key);
  FillBackground(cam, frame_key, bytes, image);

  Rng rng(Mix(frame_key ^ 0x73686f74ULL));  // "shot"
  std::array<BlobSample, kMaxExposureSamples> blob;
  const auto draw_spot = [&](const Spot& spot, double amplitude_dn) {
    blob[0] = {spot.centre_px, spot.radius_px, amplitude_dn};
    DrawBlob(std::span<const BlobSample>(blob.data(), 1), raster, rng, image);
  };
  for (const Spot& spot : cam.reflections) {
    draw_spot(spot, options_.reflection_brightness_dn * raster.gain);
  }
  // A resolved light source keeps its surface brightness at any distance.
  // The truth lists the unblocked strobes in cam.strobes order.
  std::size_t next_strobe = 0;
  for (const StrobeSource& strobe : cam.strobes) {
    if (next_strobe < truth.strobes_px.size() &&
        truth.strobes_px[next_strobe] == strobe.spot.centre_px) {
      draw_spot(strobe.spot, options_.strobe_brightness_dn * raster.gain);
      ++next_strobe;
    }
  }

  for (const MarkerTruth2d& observation : truth.markers) {
    const std::size_t count =
        MarkerSamples(cam, options_, raster, observation.marker, exposure_samples, blob);
    DrawBlob(std::span<const BlobSample>(blob.data(), count), raster, rng, image);
  }
}

}  // namespace mocap::simulators
