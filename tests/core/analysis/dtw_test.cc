#include "mocap/core/analysis/dtw.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace mocap::analysis {
namespace {

using ::testing::HasSubstr;

constexpr double kInf = std::numeric_limits<double>::infinity();

PointSequence Seq(std::initializer_list<std::initializer_list<double>> rows) {
  const Eigen::Index cols = rows.size() == 0 ? 0 : static_cast<Eigen::Index>(rows.begin()->size());
  PointSequence s(static_cast<Eigen::Index>(rows.size()), cols);
  Eigen::Index i = 0;
  for (const auto& row : rows) {
    Eigen::Index k = 0;
    for (double v : row) s(i, k++) = v;
    ++i;
  }
  return s;
}

PointSequence Seq1(std::initializer_list<double> values) {
  PointSequence s(static_cast<Eigen::Index>(values.size()), 1);
  Eigen::Index i = 0;
  for (double v : values) s(i++, 0) = v;
  return s;
}

// The obvious O(MN) DTW with a full (M+1) x (N+1) matrix and +inf borders,
// written straight from the formula in dtw.h, for agreement tests.
double ReferenceDtw(const PointSequence& a, const PointSequence& b, const DtwOptions& options) {
  const Eigen::Index m = a.rows();
  const Eigen::Index n = b.rows();
  std::vector<std::vector<double>> s(m + 1, std::vector<double>(n + 1, kInf));
  s[0][0] = 0.0;
  for (Eigen::Index i = 1; i <= m; ++i) {
    for (Eigen::Index j = 1; j <= n; ++j) {
      if (options.sakoe_chiba_radius && std::abs(i - j) > *options.sakoe_chiba_radius) continue;
      double sum = 0.0;
      for (Eigen::Index k = 0; k < a.cols(); ++k) {
        const double w = options.axis_weights.empty() ? 1.0 : options.axis_weights[k];
        const double diff = a(i - 1, k) - b(j - 1, k);
        sum += w * diff * diff;
      }
      s[i][j] = std::sqrt(sum) + std::min({s[i - 1][j], s[i - 1][j - 1], s[i][j - 1]});
    }
  }
  const double d = s[m][n];
  return options.normalize_by_length ? d / static_cast<double>(m + n) : d;
}

// A random walk (steps uniform in [-1, 1] per axis), the shape of a joint
// trajectory segment.
PointSequence RandomWalk(std::mt19937& rng, int length, int dims) {
  std::uniform_real_distribution<double> step(-1.0, 1.0);
  PointSequence s(length, dims);
  for (int k = 0; k < dims; ++k) s(0, k) = step(rng);
  for (int i = 1; i < length; ++i) {
    for (int k = 0; k < dims; ++k) s(i, k) = s(i - 1, k) + step(rng);
  }
  return s;
}

// Small integers: many exactly equal distances and tied paths.
PointSequence RandomIntegers(std::mt19937& rng, int length, int dims) {
  std::uniform_int_distribution<int> value(0, 2);
  PointSequence s(length, dims);
  for (int i = 0; i < length; ++i) {
    for (int k = 0; k < dims; ++k) s(i, k) = value(rng);
  }
  return s;
}

PointSequence RandomSequence(std::mt19937& rng, int length, int dims) {
  return std::bernoulli_distribution(0.25)(rng) ? RandomIntegers(rng, length, dims)
                                                : RandomWalk(rng, length, dims);
}

// Lengths 1..max, with the short edge cases (1, 2, 3) drawn often.
int RandomLength(std::mt19937& rng, int max) {
  if (std::bernoulli_distribution(0.2)(rng)) return std::uniform_int_distribution<int>(1, 3)(rng);
  return std::uniform_int_distribution<int>(1, max)(rng);
}

DtwOptions RandomOptions(std::mt19937& rng, int dims) {
  DtwOptions options;
  if (std::bernoulli_distribution(0.5)(rng)) {
    options.sakoe_chiba_radius = std::uniform_int_distribution<int>(0, 10)(rng);
  }
  options.normalize_by_length = std::bernoulli_distribution(0.3)(rng);
  if (std::bernoulli_distribution(0.4)(rng)) {
    std::uniform_real_distribution<double> weight(0.0, 3.0);
    for (int k = 0; k < dims; ++k) options.axis_weights.push_back(weight(rng));
    // Zero weights are allowed (an axis switched off).
    if (std::bernoulli_distribution(0.2)(rng)) options.axis_weights[0] = 0.0;
  }
  return options;
}

void ExpectRelativelyNear(double actual, double expected, const std::string& what) {
  if (std::isinf(expected)) {
    EXPECT_EQ(actual, expected) << what;
    return;
  }
  EXPECT_NEAR(actual, expected, 1e-9 * std::max(1.0, std::abs(expected))) << what;
}

// Published EU values: ../shared/reference/dtw_reference_values.md (the EU
// column, which is the paper's formula (2); no warping window).
TEST(DtwTest, MatchesPublishedReferenceValues) {
  struct Case {
    const char* name;
    PointSequence a;
    PointSequence b;
    double eu;
  };
  const Case cases[] = {
      {"1D-a (dtaidistance)", Seq1({0, 0, 1, 2, 1, 0, 1, 0, 0}), Seq1({0, 1, 2, 0, 0, 0, 0, 0, 0}),
       2.0},
      {"1D-b (dtaidistance)", Seq1({0, .01, 0, .01, 0, 0, 0, .01, .01, .02, 0, 0}),
       Seq1({0, .02, .02, 0, 0, .01, .01, 0, 0, 0, 0}), 0.04},
      {"2D-a (dtaidistance)", Seq({{0, 0}, {0, 1}, {2, 1}, {0, 1}, {0, 0}}),
       Seq({{0, 0}, {2, 1}, {0, 1}, {0, .5}, {0, 0}}), 1.5},
      {"2D-AB (dtaidistance)", Seq({{0, 0}, {1, 2}, {1, 0}, {1, 0}}),
       Seq({{0, 1}, {2, 0}, {0, 0}, {0, 0}}), 5.23606797749979},
      {"2D-AC (dtaidistance)", Seq({{0, 0}, {1, 2}, {1, 0}, {1, 0}}),
       Seq({{1, 2}, {0, 0}, {0, 0}, {0, 1}}), 5.650281539872885},
      {"2D-fastdtw", Seq({{1, 1}, {2, 2}, {3, 3}, {4, 4}, {5, 5}}), Seq({{2, 2}, {3, 3}, {4, 4}}),
       2.8284271247461903},
      {"tslearn-cdist [0][0]", Seq1({1, 2, 2, 3}), Seq1({1, 2, 3}), 0.0},
      {"tslearn-cdist [0][1]", Seq1({1, 2, 2, 3}), Seq1({2, 3, 4, 5}), 4.0},
      {"tslearn-cdist [1][0]", Seq1({1, 2, 3, 4}), Seq1({1, 2, 3}), 1.0},
      {"tslearn-cdist [1][1]", Seq1({1, 2, 3, 4}), Seq1({2, 3, 4, 5}), 2.0},
      {"dtw-python (symmetric1)", Seq1({1, 2, 3}), Seq1({2, 3, 4, 5, 6}), 7.0},
  };
  for (const Case& c : cases) {
    const Result<double> d = Dtw(c.a, c.b);
    ASSERT_TRUE(d.ok()) << c.name << ": " << d.status();
    EXPECT_NEAR(*d, c.eu, 1e-12) << c.name;
    EXPECT_NEAR(DtwUnchecked(c.b, c.a), c.eu, 1e-12) << c.name << " swapped";
  }
}

TEST(DtwTest, AgreesWithFullMatrixReferenceOnRandomInput) {
  std::mt19937 rng(20240601);
  int infinite = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int dims = std::uniform_int_distribution<int>(1, 6)(rng);
    const PointSequence a = RandomSequence(rng, RandomLength(rng, 60), dims);
    const PointSequence b = RandomSequence(rng, RandomLength(rng, 60), dims);
    const DtwOptions options = RandomOptions(rng, dims);
    ASSERT_TRUE(ValidateDtwInput(a, b, options).ok());
    const double expected = ReferenceDtw(a, b, options);
    const std::string what = "trial " + std::to_string(trial) + " " + std::to_string(a.rows()) +
                             "x" + std::to_string(b.rows()) + " dims " + std::to_string(dims);
    ExpectRelativelyNear(DtwUnchecked(a, b, options), expected, what);
    if (options.sakoe_chiba_radius && std::abs(a.rows() - b.rows()) > *options.sakoe_chiba_radius) {
      EXPECT_EQ(DtwUnchecked(a, b, options), kInf) << what;
      ++infinite;
    }
  }
  EXPECT_GT(infinite, 50);  // the +inf case was exercised
}

TEST(DtwTest, AgreesWithReferenceOnLongSequences) {
  // Long enough for many full SIMD vectors per diagonal and for the
  // shorter-side swap (300 x 40 and 40 x 300).
  std::mt19937 rng(7);
  for (const auto& [m, n] : {std::pair{300, 300}, {300, 40}, {40, 300}, {257, 255}}) {
    const PointSequence a = RandomWalk(rng, m, 3);
    const PointSequence b = RandomWalk(rng, n, 3);
    for (std::optional<int> radius :
         {std::optional<int>{}, std::optional<int>{260}, std::optional<int>{5}}) {
      DtwOptions options;
      options.sakoe_chiba_radius = radius;
      ExpectRelativelyNear(DtwUnchecked(a, b, options), ReferenceDtw(a, b, options),
                           std::to_string(m) + "x" + std::to_string(n));
    }
  }
}

TEST(DtwTest, BandEdgeCases) {
  std::mt19937 rng(11);
  const PointSequence a = RandomWalk(rng, 20, 3);
  const PointSequence b = RandomWalk(rng, 20, 3);
  const PointSequence c = RandomWalk(rng, 23, 3);
  DtwOptions options;
  // Radius 0 on equal lengths: the diagonal path only.
  options.sakoe_chiba_radius = 0;
  double diagonal = 0.0;
  for (int i = 0; i < 20; ++i) diagonal += (a.row(i) - b.row(i)).norm();
  EXPECT_NEAR(DtwUnchecked(a, b, options), diagonal, 1e-12);
  // A band no narrower than the lengths is no band.
  options.sakoe_chiba_radius = 23;
  EXPECT_EQ(DtwUnchecked(a, c, options), DtwUnchecked(a, c));
  // Lengths differ by 3: radius 2 admits no path, radius 3 does.
  options.sakoe_chiba_radius = 2;
  EXPECT_EQ(DtwUnchecked(a, c, options), kInf);
  EXPECT_EQ(*Dtw(a, c, options), kInf);
  options.sakoe_chiba_radius = 3;
  EXPECT_LT(DtwUnchecked(a, c, options), kInf);
  // A band can only remove paths.
  EXPECT_GE(DtwUnchecked(a, c, options), DtwUnchecked(a, c));
}

TEST(DtwTest, NormalisationDividesByTheSumOfLengths) {
  std::mt19937 rng(3);
  const PointSequence a = RandomWalk(rng, 17, 3);
  const PointSequence b = RandomWalk(rng, 42, 3);
  DtwOptions options;
  options.normalize_by_length = true;
  EXPECT_EQ(DtwUnchecked(a, b, options), DtwUnchecked(a, b) / 59.0);
}

TEST(DtwTest, IsSymmetricAndZeroOnItself) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 300; ++trial) {
    const int dims = std::uniform_int_distribution<int>(1, 6)(rng);
    const PointSequence a = RandomSequence(rng, RandomLength(rng, 60), dims);
    const PointSequence b = RandomSequence(rng, RandomLength(rng, 60), dims);
    EXPECT_EQ(DtwUnchecked(a, b), DtwUnchecked(b, a)) << trial;
    EXPECT_EQ(DtwUnchecked(a, a), 0.0) << trial;
    const DtwOptions options = RandomOptions(rng, dims);
    EXPECT_EQ(DtwUnchecked(a, a, options), 0.0) << trial;
  }
}

// The paper's Fig. 10: two motions that agree on x and y and differ on z
// only. Weighting z makes the difference count for more.
TEST(DtwTest, AxisWeightRaisesTheDistanceOfAOneAxisDifference) {
  std::mt19937 rng(10);
  const PointSequence a = RandomWalk(rng, 40, 3);
  PointSequence b = a;
  for (int i = 0; i < b.rows(); ++i) b(i, 2) += 0.5 * std::sin(i * 0.3);
  DtwOptions plain;
  DtwOptions ones;
  ones.axis_weights = {1, 1, 1};
  DtwOptions z_weighted;
  z_weighted.axis_weights = {1, 1, 4};
  const double d_plain = *Dtw(a, b, plain);
  EXPECT_GT(d_plain, 0.0);
  EXPECT_EQ(*Dtw(a, b, ones), d_plain);
  EXPECT_GT(*Dtw(a, b, z_weighted), 1.5 * d_plain);
  // Switching the axis off hides the difference completely.
  DtwOptions z_off;
  z_off.axis_weights = {1, 1, 0};
  EXPECT_EQ(*Dtw(a, b, z_off), 0.0);
}

// Thresholds around the true distance, where a lower bound or the early
// abandon that is off by one ulp would give another answer.
std::vector<double> ThresholdsAround(double d) {
  return {d,
          std::nextafter(d, kInf),
          std::nextafter(d, -kInf),
          d * (1 + 1e-3),
          d * (1 - 1e-3),
          d * 0.5,
          d * 0.1,
          d * 2.0,
          0.0,
          -0.0,
          -1.0,
          kInf,
          std::numeric_limits<double>::denorm_min()};
}

TEST(DtwTest, WithinEqualsFullDtwCompared) {
  std::mt19937 rng(99);
  DtwQueryStats stats;
  int queries = 0;
  for (int trial = 0; trial < 2500; ++trial) {
    const int dims = std::uniform_int_distribution<int>(1, 6)(rng);
    const PointSequence a = RandomSequence(rng, RandomLength(rng, 60), dims);
    PointSequence b = RandomSequence(rng, RandomLength(rng, 60), dims);
    if (std::bernoulli_distribution(0.2)(rng)) {
      // Far apart: the lower bounds should decide.
      b.array() += 10.0;
    } else if (std::bernoulli_distribution(0.1)(rng)) {
      b = a;  // D = 0 exactly
    }
    const DtwOptions options = RandomOptions(rng, dims);
    const double d = DtwUnchecked(a, b, options);
    for (double t : ThresholdsAround(d)) {
      if (std::isnan(t)) continue;  // d * 0.1 of +inf is fine, inf - inf is not made
      const bool expected = d <= t;
      EXPECT_EQ(DtwWithin(a, b, t, options, &stats), expected)
          << "trial " << trial << " d " << d << " t " << t;
      EXPECT_EQ(DtwWithin(b, a, t, options), expected) << "trial " << trial << " swapped";
      ++queries;
    }
  }
  EXPECT_EQ(stats.queries, queries);
  // Both shortcuts were taken (and still gave the exact answer above).
  EXPECT_GT(stats.decided_by_lower_bound - stats.decided_by_upper_bound, queries / 10);
  EXPECT_GT(stats.decided_by_upper_bound, queries / 10);
  EXPECT_GT(stats.abandoned_early, 100);
  std::printf("decided before the DP %lld (yes %lld), abandoned %lld of %lld; cells %lld of %lld\n",
              static_cast<long long>(stats.decided_by_lower_bound),
              static_cast<long long>(stats.decided_by_upper_bound),
              static_cast<long long>(stats.abandoned_early), static_cast<long long>(stats.queries),
              static_cast<long long>(stats.cells_computed),
              static_cast<long long>(stats.cells_total));
  EXPECT_LT(stats.cells_computed, stats.cells_total);
}

TEST(DtwTest, WithinEqualsFullDtwComparedOnLongSequences) {
  // Long diagonals: whole SIMD vectors and deep pruning.
  std::mt19937 rng(4242);
  for (int trial = 0; trial < 60; ++trial) {
    const PointSequence a = RandomWalk(rng, std::uniform_int_distribution<int>(100, 300)(rng), 3);
    const PointSequence b = RandomWalk(rng, std::uniform_int_distribution<int>(100, 300)(rng), 3);
    DtwOptions options;
    if (trial % 3 == 1) options.sakoe_chiba_radius = 220;
    if (trial % 4 == 2) options.axis_weights = {1.0, 0.5, 2.0};
    options.normalize_by_length = trial % 2 == 1;
    const double d = DtwUnchecked(a, b, options);
    for (double t : ThresholdsAround(d)) {
      EXPECT_EQ(DtwWithin(a, b, t, options), d <= t) << "trial " << trial << " t " << t;
    }
  }
}

TEST(DtwTest, WithinHandlesTiesOnIntegerData) {
  // Integer coordinates give exactly representable, often tied, distances:
  // T == D must say yes.
  std::mt19937 rng(123);
  for (int trial = 0; trial < 2000; ++trial) {
    const PointSequence a = RandomIntegers(rng, RandomLength(rng, 30), 1);
    const PointSequence b = RandomIntegers(rng, RandomLength(rng, 30), 1);
    DtwOptions options;
    if (trial % 2) options.sakoe_chiba_radius = 4;
    const double d = DtwUnchecked(a, b, options);
    EXPECT_TRUE(DtwWithin(a, b, d, options)) << trial;
    if (d > 0 && d < kInf) {
      EXPECT_FALSE(DtwWithin(a, b, std::nextafter(d, 0.0), options)) << trial;
    }
  }
}

TEST(DtwTest, WithinStatsShowBoundsAndEarlyAbandon) {
  // Far apart: the corner cells alone exceed a threshold of 1.
  std::mt19937 rng(1);
  const PointSequence a = RandomWalk(rng, 50, 3);
  PointSequence far = RandomWalk(rng, 50, 3);
  far.array() += 100.0;
  DtwQueryStats stats;
  EXPECT_FALSE(DtwWithin(a, far, 1.0, {}, &stats));
  EXPECT_EQ(stats.queries, 1);
  EXPECT_EQ(stats.decided_by_lower_bound, 1);
  EXPECT_EQ(stats.cells_computed, 0);
  EXPECT_EQ(stats.cells_total, 2500);

  // Same start, end and bounding box, opposite order in the middle: the
  // bounds see nothing, the DP gives up early.
  const int n = 60;
  PointSequence out_and_back(n, 3), back_and_out(n, 3);
  for (int i = 0; i < n; ++i) {
    const double x = 5.0 * std::sin(2.0 * M_PI * i / (n - 1));
    out_and_back.row(i) << x, 0, 0;
    back_and_out.row(i) << -x, 0, 0;
  }
  const double d = DtwUnchecked(out_and_back, back_and_out);
  stats = {};
  EXPECT_FALSE(DtwWithin(out_and_back, back_and_out, d / 10, {}, &stats));
  EXPECT_EQ(stats.decided_by_lower_bound, 0);
  EXPECT_EQ(stats.abandoned_early, 1);
  EXPECT_LT(stats.cells_computed, stats.cells_total / 2);
  EXPECT_TRUE(DtwWithin(out_and_back, back_and_out, d, {}, &stats));
}

TEST(DtwTest, ValidationNamesTheProblem) {
  const PointSequence a = Seq({{0, 0, 0}, {1, 1, 1}});
  const PointSequence b = Seq({{0, 0, 0}, {1, 2, 1}, {0, 1, 0}});
  EXPECT_TRUE(ValidateDtwInput(a, b, {}).ok());

  auto error = [](const PointSequence& x, const PointSequence& y, const DtwOptions& o) {
    const Status s = ValidateDtwInput(x, y, o);
    EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
    EXPECT_FALSE(Dtw(x, y, o).ok());
    return s.message();
  };
  EXPECT_THAT(error(PointSequence(0, 3), b, {}), HasSubstr("sequence A is empty"));
  EXPECT_THAT(error(a, PointSequence(0, 3), {}), HasSubstr("sequence B is empty"));
  EXPECT_THAT(error(PointSequence(2, 0), PointSequence(2, 0), {}), HasSubstr("no dimensions"));
  EXPECT_THAT(error(a, Seq({{0, 0}, {1, 1}}), {}), HasSubstr("A has 3 dimensions, B has 2"));

  PointSequence nan = b;
  nan(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(error(a, nan, {}), HasSubstr("B row 1 column 2 is NaN"));
  PointSequence inf = a;
  inf(0, 1) = -kInf;
  EXPECT_THAT(error(inf, b, {}), HasSubstr("A row 0 column 1 is -inf"));

  DtwOptions weights;
  weights.axis_weights = {1, 2};
  EXPECT_THAT(error(a, b, weights), HasSubstr("axis_weights has 2 values for 3 dimensions"));
  weights.axis_weights = {1, -0.5, 1};
  EXPECT_THAT(error(a, b, weights), HasSubstr("axis_weights[1]"));
  weights.axis_weights = {1, 1, kInf};
  EXPECT_THAT(error(a, b, weights), HasSubstr("axis_weights[2] is +inf"));

  DtwOptions band;
  band.sakoe_chiba_radius = -1;
  EXPECT_THAT(error(a, b, band), HasSubstr("sakoe_chiba_radius is -1"));
  band.sakoe_chiba_radius = 0;
  EXPECT_TRUE(ValidateDtwInput(a, b, band).ok());
}

}  // namespace
}  // namespace mocap::analysis
