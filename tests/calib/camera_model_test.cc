#include "mocap/calib/camera_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace mocap::calib {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// OpenCV's published calibration of its own chessboard samples (640x480,
// cv2.calibrateCamera on samples/data left*.jpg; figures from
// ../shared/data/MANIFEST.md). Polynomial model, strong k3.
CameraModel OpenCvChessboardCamera() {
  return CameraModel(640, 480, {532.80992189, 532.93346422, 342.4952186, 233.8879292},
                     {.k1 = -0.281325576,
                      .k2 = 0.0291130406,
                      .p1 = 0.00121234330,
                      .p2 = -0.000140825372,
                      .k3 = 0.154865844});
}

// A 1280x1024 machine-vision camera with chessboard-calibration-like barrel
// distortion and both tangential terms.
CameraModel BarrelCamera() {
  return CameraModel(1280, 1024, {900.0, 900.0, 640.0, 512.0},
                     {.k1 = -0.28, .k2 = 0.09, .p1 = 0.001, .p2 = -0.0005, .k3 = -0.01});
}

// Strong barrel distortion of a wide lens. Purely radial, so the fold of the
// polynomial can be located exactly: r (1 - 0.35 r^2 + 0.15 r^4 - 0.03 r^6)
// peaks near r = 1.52 at a distorted radius of about 0.945, and the image
// corners (distorted radius 0.911) lie just inside it.
CameraModel WideBarrelCamera() {
  return CameraModel(1280, 1024, {900.0, 900.0, 640.0, 512.0},
                     {.k1 = -0.35, .k2 = 0.15, .k3 = -0.03});
}

// All eight coefficients, non-square pixels, off-centre principal point.
CameraModel RationalCamera() {
  return CameraModel(640, 480, {800.0, 810.0, 320.5, 240.25},
                     {.k1 = 0.1,
                      .k2 = -0.05,
                      .p1 = 0.001,
                      .p2 = -0.002,
                      .k3 = 0.01,
                      .k4 = 0.2,
                      .k5 = -0.03,
                      .k6 = 0.005});
}

CameraModel IdealCamera() { return CameraModel(640, 480, {600.0, 610.0, 319.5, 239.5}, {}); }

// Independent reference for the OpenCV formula: expanded powers instead of
// Horner form, pixel computed in one expression.
Eigen::Vector2d ReferenceProject(const CameraModel& camera, const Eigen::Vector3d& p) {
  const PinholeIntrinsics& k = camera.intrinsics();
  const Distortion& c = camera.distortion();
  const double x = p.x() / p.z();
  const double y = p.y() / p.z();
  const double r2 = x * x + y * y;
  const double r4 = r2 * r2;
  const double r6 = r4 * r2;
  const double radial =
      (1.0 + c.k1 * r2 + c.k2 * r4 + c.k3 * r6) / (1.0 + c.k4 * r2 + c.k5 * r4 + c.k6 * r6);
  const double xd = x * radial + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y;
  return {k.fx_px * xd + k.cx_px, k.fy_px * yd + k.cy_px};
}

// A point in front of the camera whose pixel is uniformly spread over the
// image, so every model is sampled only where it describes its lens.
Eigen::Vector3d RandomPointInView(const CameraModel& camera, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-0.5, camera.width_px() - 0.5);
  std::uniform_real_distribution<double> v(-0.5, camera.height_px() - 0.5);
  std::uniform_real_distribution<double> depth(0.3, 10.0);
  const std::optional<Eigen::Vector3d> ray = camera.RayInCam({u(rng), v(rng)});
  EXPECT_TRUE(ray.has_value());
  if (!ray) return {0.0, 0.0, 1.0};
  return *ray / ray->z() * depth(rng);
}

struct GoldenPoint {
  Eigen::Vector3d point_in_cam;
  Eigen::Vector2d pixel;
};

// Values printed by cv::projectPoints (OpenCV 4.6.0, rvec = tvec = 0) for the
// cameras above; calib does not link OpenCV, so they are pasted here.
TEST(CameraModelTest, MatchesOpenCvProjectPointsPolynomial) {
  const CameraModel camera = OpenCvChessboardCamera();
  const std::vector<GoldenPoint> golden = {
      {{0.1, -0.2, 1.0}, {395.00056459063802, 128.87768831039898}},
      {{-0.3, 0.25, 1.5}, {237.89157649582432, 321.11739508362291}},
      {{0.6, 0.4, 2.0}, {496.67964886510333, 336.79188030901929}},
      {{-0.05, -0.45, 0.9}, {314.88913949777606, -14.28992457919793}},
      {{0.0, 0.0, 3.0}, {342.4952186, 233.8879292}},
  };
  for (const GoldenPoint& g : golden) {
    const std::optional<Eigen::Vector2d> pixel = camera.Project(g.point_in_cam);
    ASSERT_TRUE(pixel.has_value());
    EXPECT_LT((*pixel - g.pixel).norm(), 1e-9) << g.point_in_cam.transpose();
  }
}

TEST(CameraModelTest, MatchesOpenCvProjectPointsRational) {
  const CameraModel camera = RationalCamera();
  const std::vector<GoldenPoint> golden = {
      {{0.1, -0.2, 1.0}, {399.95602005098146, 79.230059396762499}},
      {{-0.3, 0.25, 1.5}, {161.2945666850826, 374.54298435946157}},
      {{0.6, 0.4, 2.0}, {556.98106175423584, 400.12041668410922}},
      {{-0.05, -0.45, 0.9}, {276.80855283532543, -153.993312288097}},
      {{0.0, 0.0, 3.0}, {320.5, 240.25}},
  };
  for (const GoldenPoint& g : golden) {
    const std::optional<Eigen::Vector2d> pixel = camera.Project(g.point_in_cam);
    ASSERT_TRUE(pixel.has_value());
    EXPECT_LT((*pixel - g.pixel).norm(), 1e-9) << g.point_in_cam.transpose();
  }
}

TEST(CameraModelTest, MatchesReferenceFormulaAtRandomPoints) {
  std::mt19937 rng(7);
  for (const CameraModel& camera :
       {OpenCvChessboardCamera(), BarrelCamera(), WideBarrelCamera(), RationalCamera()}) {
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d p = RandomPointInView(camera, rng);
      const std::optional<Eigen::Vector2d> pixel = camera.Project(p);
      ASSERT_TRUE(pixel.has_value());
      EXPECT_LT((*pixel - ReferenceProject(camera, p)).norm(), 1e-9) << p.transpose();
    }
  }
}

TEST(CameraModelTest, OpticalAxisProjectsToPrincipalPointExactly) {
  for (const CameraModel& camera : {IdealCamera(), OpenCvChessboardCamera(), BarrelCamera(),
                                    WideBarrelCamera(), RationalCamera()}) {
    const Eigen::Vector2d principal(camera.intrinsics().cx_px, camera.intrinsics().cy_px);
    for (double z : {1e-3, 1.0, 7.5, 1e4}) {
      const std::optional<Eigen::Vector2d> pixel = camera.Project({0.0, 0.0, z});
      ASSERT_TRUE(pixel.has_value());
      EXPECT_EQ(*pixel, principal);
    }
    const std::optional<Eigen::Vector3d> ray = camera.RayInCam(principal);
    ASSERT_TRUE(ray.has_value());
    EXPECT_EQ(*ray, Eigen::Vector3d::UnitZ());
  }
}

TEST(CameraModelTest, ProjectJacobianMatchesCentralDifferences) {
  std::mt19937 rng(11);
  for (const CameraModel& camera : {IdealCamera(), BarrelCamera(), RationalCamera()}) {
    for (int i = 0; i < 1000; ++i) {
      const Eigen::Vector3d p = RandomPointInView(camera, rng);
      Eigen::Matrix<double, 2, 3> analytic;
      const std::optional<Eigen::Vector2d> pixel = camera.Project(p, &analytic);
      ASSERT_TRUE(pixel.has_value());
      // Both overloads must give the same pixel.
      EXPECT_EQ(*pixel, *camera.Project(p));

      // Step balances truncation (h^2) against rounding (eps / h) at the
      // metre scale of the points.
      const double h = 1e-5 * std::max(1.0, p.norm());
      Eigen::Matrix<double, 2, 3> numeric;
      for (int axis = 0; axis < 3; ++axis) {
        const Eigen::Vector3d dp = h * Eigen::Vector3d::Unit(axis);
        const std::optional<Eigen::Vector2d> plus = camera.Project(p + dp);
        const std::optional<Eigen::Vector2d> minus = camera.Project(p - dp);
        ASSERT_TRUE(plus.has_value() && minus.has_value());
        numeric.col(axis) = (*plus - *minus) / (2.0 * h);
      }
      EXPECT_LE((analytic - numeric).norm(), 1e-6 * numeric.norm())
          << "point " << p.transpose() << "\nanalytic\n"
          << analytic << "\nnumeric\n"
          << numeric;
    }
  }
}

TEST(CameraModelTest, PolynomialJacobianMatchesCentralDifferencesOverTheWholeImage) {
  // The chessboard calibration and the wide lens have the largest
  // higher-order terms, where a wrong power in the Jacobian shows first.
  std::mt19937 rng(13);
  for (const CameraModel& camera : {OpenCvChessboardCamera(), WideBarrelCamera()}) {
    for (int i = 0; i < 1000; ++i) {
      const Eigen::Vector3d p = RandomPointInView(camera, rng);
      Eigen::Matrix<double, 2, 3> analytic;
      ASSERT_TRUE(camera.Project(p, &analytic).has_value());
      const double h = 1e-5 * std::max(1.0, p.norm());
      Eigen::Matrix<double, 2, 3> numeric;
      for (int axis = 0; axis < 3; ++axis) {
        const Eigen::Vector3d dp = h * Eigen::Vector3d::Unit(axis);
        numeric.col(axis) = (*camera.Project(p + dp) - *camera.Project(p - dp)) / (2.0 * h);
      }
      EXPECT_LE((analytic - numeric).norm(), 1e-6 * numeric.norm()) << p.transpose();
    }
  }
}

// Worst errors of the pixel -> ray -> pixel round trip over a set of pixels.
struct RoundTripReport {
  int pixels = 0;
  int failures = 0;                   // Undistort or RayInCam returned nullopt
  double max_distort_residual = 0.0;  // |Distort(Undistort(d)) - d|, normalised
  double max_undistort_error = 0.0;   // |Undistort(Distort(x)) - x|, normalised
  double max_pixel_error = 0.0;       // |Project(RayInCam(px)) - px|, pixels
  double max_ray_norm_error = 0.0;
  Eigen::Vector2d worst_pixel = Eigen::Vector2d::Zero();
  std::string first_failure;
};

void RoundTripPixel(const CameraModel& camera, const Eigen::Vector2d& pixel,
                    RoundTripReport* report) {
  const PinholeIntrinsics& k = camera.intrinsics();
  ++report->pixels;
  const Eigen::Vector2d distorted((pixel.x() - k.cx_px) / k.fx_px, (pixel.y() - k.cy_px) / k.fy_px);
  const std::optional<Eigen::Vector2d> undistorted = camera.Undistort(distorted);
  const std::optional<Eigen::Vector3d> ray = camera.RayInCam(pixel);
  if (!undistorted || !ray) {
    if (report->failures++ == 0) {
      std::ostringstream os;
      os << "no inverse at pixel " << pixel.transpose();
      report->first_failure = os.str();
    }
    return;
  }
  report->max_distort_residual =
      std::max(report->max_distort_residual, (camera.Distort(*undistorted) - distorted).norm());
  const std::optional<Eigen::Vector2d> again = camera.Undistort(camera.Distort(*undistorted));
  report->max_undistort_error =
      std::max(report->max_undistort_error, again ? (*again - *undistorted).norm() : kInf);
  report->max_ray_norm_error = std::max(report->max_ray_norm_error, std::abs(ray->norm() - 1.0));
  const std::optional<Eigen::Vector2d> reprojected = camera.Project(*ray);
  const double pixel_error = reprojected ? (*reprojected - pixel).norm() : kInf;
  if (pixel_error > report->max_pixel_error) {
    report->max_pixel_error = pixel_error;
    report->worst_pixel = pixel;
  }
}

// Grid of `step` px over the image plus every pixel of the border, where the
// distortion is strongest, and the outer corners of the corner pixels.
RoundTripReport RoundTripImage(const CameraModel& camera, int step) {
  RoundTripReport report;
  const int w = camera.width_px();
  const int h = camera.height_px();
  for (int v = 0; v < h; v += step) {
    for (int u = 0; u < w; u += step) RoundTripPixel(camera, {double(u), double(v)}, &report);
  }
  for (int u = 0; u < w; ++u) {
    RoundTripPixel(camera, {double(u), 0.0}, &report);
    RoundTripPixel(camera, {double(u), h - 1.0}, &report);
  }
  for (int v = 0; v < h; ++v) {
    RoundTripPixel(camera, {0.0, double(v)}, &report);
    RoundTripPixel(camera, {w - 1.0, double(v)}, &report);
  }
  for (double u : {-0.5, w - 0.5}) {
    for (double v : {-0.5, h - 0.5}) RoundTripPixel(camera, {double(u), double(v)}, &report);
  }
  return report;
}

void ExpectRoundTripExact(const RoundTripReport& r) {
  EXPECT_EQ(r.failures, 0) << r.first_failure;
  EXPECT_LT(r.max_distort_residual, 1e-12);
  EXPECT_LT(r.max_undistort_error, 1e-10);
  EXPECT_LT(r.max_pixel_error, 1e-6) << "worst at pixel " << r.worst_pixel.transpose();
  EXPECT_LT(r.max_ray_norm_error, 1e-15);
  EXPECT_GT(r.pixels, 0);
}

TEST(CameraModelTest, UndistortInvertsDistortOverTheWholeImageChessboardLike) {
  ExpectRoundTripExact(RoundTripImage(BarrelCamera(), 16));
}

TEST(CameraModelTest, UndistortInvertsDistortOverTheWholeImageWideLens) {
  ExpectRoundTripExact(RoundTripImage(WideBarrelCamera(), 16));
}

TEST(CameraModelTest, UndistortInvertsDistortOverTheWholeImageRational) {
  ExpectRoundTripExact(RoundTripImage(RationalCamera(), 4));
}

TEST(CameraModelTest, UndistortInvertsDistortAtEveryPixelOfOpenCvChessboardCamera) {
  ExpectRoundTripExact(RoundTripImage(OpenCvChessboardCamera(), 1));
}

TEST(CameraModelTest, UndistortInvertsDistortAtRandomPointsInView) {
  std::mt19937 rng(17);
  for (const CameraModel& camera :
       {OpenCvChessboardCamera(), BarrelCamera(), WideBarrelCamera(), RationalCamera()}) {
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d p = RandomPointInView(camera, rng);
      const Eigen::Vector2d x(p.x() / p.z(), p.y() / p.z());
      const std::optional<Eigen::Vector2d> back = camera.Undistort(camera.Distort(x));
      ASSERT_TRUE(back.has_value()) << x.transpose();
      EXPECT_LT((*back - x).norm(), 1e-10) << x.transpose();
    }
  }
}

TEST(CameraModelTest, UndistortRefusesPointsBeyondTheFoldOfTheModel) {
  const CameraModel camera = WideBarrelCamera();
  // Just inside the peak distorted radius (~0.945) there is a root...
  const std::optional<Eigen::Vector2d> inside = camera.Undistort({0.93, 0.0});
  ASSERT_TRUE(inside.has_value());
  EXPECT_LT((camera.Distort(*inside) - Eigen::Vector2d(0.93, 0.0)).norm(), 1e-12);
  // ...beyond it the only roots are on the far side of the axis, which no
  // lens images: the radial model has folded back.
  EXPECT_FALSE(camera.Undistort({1.0, 0.0}).has_value());
  EXPECT_FALSE(camera.Undistort({0.0, -1.2}).has_value());
  EXPECT_FALSE(camera.Undistort({0.8, 0.8}).has_value());
  EXPECT_FALSE(camera.RayInCam({640.0 + 900.0, 512.0}).has_value());
}

TEST(CameraModelTest, UndistortRefusesRootsOnTheRisingBranchBeyondAFold) {
  // r (1 - 0.6 r^2 + 0.1 r^6) rises to ~0.514 (r2 ~ 0.675), falls to ~0.496
  // (r2 ~ 1.155) and then rises for ever. A distorted radius of 2 has a root
  // near r = 1.67 where the map is locally regular, yet the lens folded on the
  // way out: Distort of the true ray can never reach 2.
  const CameraModel camera(640, 480, {500.0, 500.0, 320.0, 240.0}, {.k1 = -0.6, .k3 = 0.1});
  EXPECT_FALSE(camera.Undistort({2.0, 0.0}).has_value());
  EXPECT_FALSE(camera.Undistort({0.0, -2.0}).has_value());
  const std::optional<Eigen::Vector2d> near_axis = camera.Undistort({0.3, 0.2});
  ASSERT_TRUE(near_axis.has_value());
  EXPECT_LT((camera.Distort(*near_axis) - Eigen::Vector2d(0.3, 0.2)).norm(), 1e-12);
}

TEST(CameraModelTest, UndistortRejectsNonFiniteInput) {
  const CameraModel camera = BarrelCamera();
  EXPECT_FALSE(camera.Undistort({kNaN, 0.0}).has_value());
  EXPECT_FALSE(camera.Undistort({0.0, kInf}).has_value());
}

TEST(CameraModelTest, ZeroDistortionIsTheIdentity) {
  const CameraModel camera = IdealCamera();
  const Eigen::Vector2d x(0.37, -1.9);
  EXPECT_EQ(camera.Distort(x), x);
  ASSERT_TRUE(camera.Undistort(x).has_value());
  EXPECT_EQ(*camera.Undistort(x), x);
  const std::optional<Eigen::Vector2d> pixel = camera.Project({0.2, -0.3, 2.0});
  ASSERT_TRUE(pixel.has_value());
  EXPECT_NEAR(pixel->x(), 600.0 * 0.1 + 319.5, 1e-12);
  EXPECT_NEAR(pixel->y(), 610.0 * -0.15 + 239.5, 1e-12);
}

TEST(CameraModelTest, ProjectRefusesPointsNotInFront) {
  for (const CameraModel& camera : {IdealCamera(), BarrelCamera(), RationalCamera()}) {
    Eigen::Matrix<double, 2, 3> jacobian;
    EXPECT_FALSE(camera.Project({0.0, 0.0, 0.0}).has_value());
    EXPECT_FALSE(camera.Project({0.1, 0.2, 0.0}).has_value());
    EXPECT_FALSE(camera.Project({0.1, 0.2, -1.0}).has_value());
    EXPECT_FALSE(camera.Project({0.0, 0.0, -1e-9}, &jacobian).has_value());
    EXPECT_FALSE(camera.Project({0.0, 0.0, kNaN}).has_value());
    EXPECT_TRUE(camera.Project({0.0, 0.0, 1e-9}, &jacobian).has_value());
  }
}

TEST(CameraModelTest, ProjectRefusesPointsWhereTheRationalDenominatorIsNotPositive) {
  // 1 - r2 vanishes on the unit circle of normalised coordinates.
  const CameraModel camera(640, 480, {500.0, 500.0, 320.0, 240.0}, {.k4 = -1.0});
  EXPECT_TRUE(camera.Project({0.5, 0.0, 1.0}).has_value());
  EXPECT_FALSE(camera.Project({1.0, 0.0, 1.0}).has_value());
  EXPECT_FALSE(camera.Project({0.0, 1.5, 1.0}).has_value());
}

TEST(CameraModelTest, InImageUsesPixelCentreConvention) {
  // Pixel (0, 0) is centred at (0, 0), so the image spans [-0.5, w - 0.5).
  const CameraModel camera = IdealCamera();
  EXPECT_TRUE(camera.InImage({-0.5, -0.5}));
  EXPECT_TRUE(camera.InImage({0.0, 0.0}));
  EXPECT_TRUE(camera.InImage({639.0, 479.0}));
  EXPECT_TRUE(camera.InImage({std::nextafter(639.5, 0.0), std::nextafter(479.5, 0.0)}));
  EXPECT_FALSE(camera.InImage({639.5, 100.0}));
  EXPECT_FALSE(camera.InImage({100.0, 479.5}));
  EXPECT_FALSE(camera.InImage({std::nextafter(-0.5, -1.0), 100.0}));
  EXPECT_FALSE(camera.InImage({100.0, std::nextafter(-0.5, -1.0)}));
  EXPECT_FALSE(camera.InImage({kNaN, 100.0}));
}

TEST(CameraModelTest, ValidateAcceptsRealCameras) {
  for (const CameraModel& camera : {IdealCamera(), OpenCvChessboardCamera(), BarrelCamera(),
                                    WideBarrelCamera(), RationalCamera()}) {
    EXPECT_TRUE(camera.Validate().ok()) << camera.Validate();
  }
}

// Validate's error for a camera, expected to be InvalidArgument and to name
// `what`.
void ExpectInvalid(const CameraModel& camera, const std::string& what) {
  const Status status = camera.Validate();
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument) << status;
  EXPECT_NE(status.message().find(what), std::string::npos)
      << "message \"" << status.message() << "\" does not mention " << what;
}

TEST(CameraModelTest, ValidateNamesWhatIsWrong) {
  const PinholeIntrinsics k{500.0, 500.0, 320.0, 240.0};
  ExpectInvalid(CameraModel(), "image size");
  ExpectInvalid(CameraModel(0, 480, k, {}), "0x480");
  ExpectInvalid(CameraModel(640, -1, k, {}), "640x-1");
  ExpectInvalid(CameraModel(640, 480, {-500.0, 500.0, 320.0, 240.0}, {}), "fx_px");
  ExpectInvalid(CameraModel(640, 480, {500.0, 0.0, 320.0, 240.0}, {}), "fy_px");
  ExpectInvalid(CameraModel(640, 480, {kNaN, 500.0, 320.0, 240.0}, {}), "fx_px");
  ExpectInvalid(CameraModel(640, 480, {500.0, kInf, 320.0, 240.0}, {}), "fy_px");
  ExpectInvalid(CameraModel(640, 480, {500.0, 500.0, kNaN, 240.0}, {}), "principal point");
  ExpectInvalid(CameraModel(640, 480, k, {.k2 = kNaN}), "k2");
  ExpectInvalid(CameraModel(640, 480, k, {.p1 = kInf}), "p1");
  ExpectInvalid(CameraModel(640, 480, k, {.k6 = -kInf}), "k6");
}

TEST(CameraModelTest, DistortionIsZeroOnlyWithoutCoefficients) {
  EXPECT_TRUE(Distortion{}.IsZero());
  EXPECT_FALSE((Distortion{.k1 = 1e-9}).IsZero());
  EXPECT_FALSE((Distortion{.p2 = -1e-9}).IsZero());
  EXPECT_FALSE((Distortion{.k6 = 0.1}).IsZero());
}

}  // namespace
}  // namespace mocap::calib
