// Pixel conversions against hand-computed values and a slow obvious version.
#include "mocap/capture/internal/pixel_conversion.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

namespace mocap::capture {
namespace {

using ::testing::HasSubstr;

ConstPlane In(const std::vector<std::uint8_t>& bytes, int w, int h, int stride) {
  return {bytes, w, h, stride};
}
MutablePlane Out(std::vector<std::uint8_t>& bytes, int w, int h, int stride) {
  return {bytes, w, h, stride};
}

TEST(YuyvToGreyTest, TakesLumaWithStrides) {
  // 2x2 pixels, source stride 6 (4 bytes used + 2 padding), target stride 3.
  const std::vector<std::uint8_t> yuyv = {10, 200, 20, 201, 99, 99,  //
                                          30, 202, 40, 203, 99, 99};
  std::vector<std::uint8_t> grey(6, 0xEE);
  ASSERT_TRUE(YuyvToGrey(In(yuyv, 2, 2, 6), Out(grey, 2, 2, 3)).ok());
  EXPECT_EQ(grey, (std::vector<std::uint8_t>{10, 20, 0xEE, 30, 40, 0xEE}));
}

TEST(YuyvToGreyTest, RejectsShortBuffersAndSizeMismatch) {
  const std::vector<std::uint8_t> yuyv(7);
  std::vector<std::uint8_t> grey(4);
  Status s = YuyvToGrey(In(yuyv, 2, 2, 4), Out(grey, 2, 2, 2));
  EXPECT_THAT(s.message(), HasSubstr("7 bytes, 8 needed"));
  const std::vector<std::uint8_t> ok(8);
  EXPECT_THAT(YuyvToGrey(In(ok, 2, 2, 4), Out(grey, 2, 1, 2)).message(), HasSubstr("differ"));
  EXPECT_THAT(YuyvToGrey(In(ok, 2, 2, 3), Out(grey, 2, 2, 2)).message(),
              HasSubstr("stride 3 below row size 4"));
}

TEST(BayerTest, ColorAtMatchesPatternNames) {
  EXPECT_EQ(BayerColorAt(BayerPattern::kGrbg, 0, 0), BayerColor::kGreen);
  EXPECT_EQ(BayerColorAt(BayerPattern::kGrbg, 1, 0), BayerColor::kRed);
  EXPECT_EQ(BayerColorAt(BayerPattern::kGrbg, 0, 1), BayerColor::kBlue);
  EXPECT_EQ(BayerColorAt(BayerPattern::kRggb, 0, 0), BayerColor::kRed);
  EXPECT_EQ(BayerColorAt(BayerPattern::kRggb, 3, 3), BayerColor::kBlue);
  EXPECT_EQ(BayerColorAt(BayerPattern::kBggr, 2, 0), BayerColor::kBlue);
  EXPECT_EQ(BayerColorAt(BayerPattern::kGbrg, 1, 0), BayerColor::kBlue);
  EXPECT_EQ(BayerColorAt(BayerPattern::kGbrg, 0, 1), BayerColor::kRed);
}

// A mosaic of a scene with constant R, G, B: every output pixel is
// (R + 2G + B) / 4 whatever the pattern, borders included.
TEST(BayerTest, FlatColourGivesLuminanceForEveryPattern) {
  const int w = 6, h = 4;
  for (auto pattern :
       {BayerPattern::kGrbg, BayerPattern::kRggb, BayerPattern::kBggr, BayerPattern::kGbrg}) {
    std::vector<std::uint8_t> mosaic(static_cast<std::size_t>(w * h));
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const BayerColor c = BayerColorAt(pattern, x, y);
        mosaic[static_cast<std::size_t>(y * w + x)] = c == BayerColor::kRed     ? 100
                                                      : c == BayerColor::kGreen ? 60
                                                                                : 20;
      }
    }
    std::vector<std::uint8_t> grey(static_cast<std::size_t>(w * h));
    ASSERT_TRUE(BayerToGrey(In(mosaic, w, h, w), pattern, Out(grey, w, h, w)).ok());
    for (auto v : grey) EXPECT_EQ(v, (100 + 2 * 60 + 20) / 4);
    // Gains that equalise the channels: red 0.6, blue 3 -> all 60.
    ASSERT_TRUE(
        BayerToGrey(In(mosaic, w, h, w), pattern, Out(grey, w, h, w), BayerGains{0.6, 1.0, 3.0})
            .ok());
    for (auto v : grey) EXPECT_EQ(v, 60);
  }
}

TEST(BayerTest, SinglePixelSpotIsCentredOnItself) {
  // One bright pixel at (3,2) on black: the output is the binomial kernel
  // centred there, so a centroid stays at (3,2).
  const int w = 8, h = 6;
  std::vector<std::uint8_t> mosaic(static_cast<std::size_t>(w * h), 0);
  mosaic[2 * w + 3] = 160;
  std::vector<std::uint8_t> grey(static_cast<std::size_t>(w * h));
  ASSERT_TRUE(BayerToGrey(In(mosaic, w, h, w), BayerPattern::kGrbg, Out(grey, w, h, w)).ok());
  EXPECT_EQ(grey[2 * w + 3], 40);  // 160 * 4 / 16
  EXPECT_EQ(grey[2 * w + 2], 20);  // 160 * 2 / 16
  EXPECT_EQ(grey[1 * w + 3], 20);
  EXPECT_EQ(grey[1 * w + 2], 10);  // 160 / 16
  EXPECT_EQ(grey[3 * w + 4], 10);
  EXPECT_EQ(grey[0 * w + 3], 0);
  double sx = 0, sy = 0, s = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double v = grey[static_cast<std::size_t>(y * w + x)];
      sx += v * x;
      sy += v * y;
      s += v;
    }
  }
  EXPECT_DOUBLE_EQ(sx / s, 3.0);
  EXPECT_DOUBLE_EQ(sy / s, 2.0);
}

TEST(BayerTest, MatchesSlowVersionWithStridesAndMirroredBorders) {
  const int w = 10, h = 8, in_stride = 13, out_stride = 11;
  std::mt19937 rng(5);
  std::vector<std::uint8_t> mosaic(static_cast<std::size_t>(in_stride * h));
  for (auto& v : mosaic) v = static_cast<std::uint8_t>(rng());
  std::vector<std::uint8_t> grey(static_cast<std::size_t>(out_stride * h), 0xAB);
  const BayerGains gains{1.25, 0.75, 2.0};
  ASSERT_TRUE(BayerToGrey(In(mosaic, w, h, in_stride), BayerPattern::kBggr,
                          Out(grey, w, h, out_stride), gains)
                  .ok());
  auto mirror = [](int i, int n) { return i < 0 ? -i : i >= n ? 2 * n - 2 - i : i; };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      double sum = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = mirror(x + dx, w), yy = mirror(y + dy, h);
          const BayerColor c = BayerColorAt(BayerPattern::kBggr, xx, yy);
          const double g = c == BayerColor::kRed     ? gains.red
                           : c == BayerColor::kGreen ? gains.green
                                                     : gains.blue;
          sum += (2 - std::abs(dx)) * (2 - std::abs(dy)) * g *
                 mosaic[static_cast<std::size_t>(yy * in_stride + xx)];
        }
      }
      const double expected = std::min(255.0, sum / 16.0);
      EXPECT_NEAR(grey[static_cast<std::size_t>(y * out_stride + x)], expected, 0.51)
          << ::testing::Message() << "at " << x << "," << y;
    }
    EXPECT_EQ(grey[static_cast<std::size_t>(y * out_stride + w)], 0xAB);  // padding untouched
  }
}

TEST(BayerTest, RejectsOddSizesAndBadGains) {
  std::vector<std::uint8_t> a(15), b(15);
  EXPECT_THAT(BayerToGrey(In(a, 5, 3, 5), BayerPattern::kGrbg, Out(b, 5, 3, 5)).message(),
              HasSubstr("must be even"));
  std::vector<std::uint8_t> c(16), d(16);
  EXPECT_THAT(
      BayerToGrey(In(c, 4, 4, 4), BayerPattern::kGrbg, Out(d, 4, 4, 4), {5.0, 1, 1}).message(),
      HasSubstr("gains must be 0 to 4"));
}

TEST(PassthroughTest, CopyPlaneAndY16ToGrey) {
  // 2x2 Y16 with stride 6: values 0x0123, 0xFFFF / 0x03FF, 0x0004.
  const std::vector<std::uint8_t> y16 = {0x23, 0x01, 0xFF, 0xFF, 0, 0,  //
                                         0xFF, 0x03, 0x04, 0x00, 0, 0};
  std::vector<std::uint8_t> grey(4);
  ASSERT_TRUE(Y16ToGrey(In(y16, 2, 2, 6), 8, Out(grey, 2, 2, 2)).ok());
  EXPECT_EQ(grey, (std::vector<std::uint8_t>{0x01, 0xFF, 0x03, 0x00}));
  ASSERT_TRUE(Y16ToGrey(In(y16, 2, 2, 6), 2, Out(grey, 2, 2, 2)).ok());  // Y10
  EXPECT_EQ(grey, (std::vector<std::uint8_t>{0x48, 0xFF, 0xFF, 0x01}));
  std::vector<std::uint8_t> copy(8, 0xEE);
  ASSERT_TRUE(CopyPlane(In(y16, 2, 2, 6), Out(copy, 2, 2, 4), 2).ok());
  EXPECT_EQ(copy, (std::vector<std::uint8_t>{0x23, 0x01, 0xFF, 0xFF, 0xFF, 0x03, 0x04, 0x00}));
  EXPECT_FALSE(CopyPlane(In(y16, 2, 2, 6), Out(copy, 2, 2, 4), 3).ok());
}

}  // namespace
}  // namespace mocap::capture
