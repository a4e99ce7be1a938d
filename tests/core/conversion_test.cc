// Done-when of the foundation issue: every sample motion converted to HTR and
// read back gives the same world joint positions as the source, every frame.
#include <gtest/gtest.h>

#include "mocap/core/asf_amc.h"
#include "mocap/core/bvh.h"
#include "mocap/core/htr.h"
#include "mocap/core/kinematics.h"
#include "mocap/testing/random_motion.h"
#include "mocap/testing/shared_data.h"

namespace mocap {
namespace {

// Source -> HTR text -> motion, under both HTR readings.
void ExpectHtrRoundTrip(const Motion& source, double tolerance_m) {
  auto text = FormatHtr(source);
  ASSERT_TRUE(text.ok()) << text.status();
  for (HtrReading reading : {HtrReading::kFrameTranslationBeforeBaseRotation,
                             HtrReading::kFrameTranslationAfterBaseRotation}) {
    auto back = ParseHtr(*text, "converted.htr", HtrReadOptions{reading});
    ASSERT_TRUE(back.ok()) << back.status();
    ASSERT_EQ(back->motion.num_frames(), source.num_frames());
    EXPECT_EQ(back->motion.up_axis(), source.up_axis());
    EXPECT_NEAR(back->motion.frame_rate_hz(), source.frame_rate_hz(), 1e-9);
    const double worst = testing::MaxWorldJointDistanceM(source, back->motion);
    EXPECT_LT(worst, tolerance_m) << "worst joint distance " << worst * 1e3 << " mm";
  }
}

TEST(ConversionTest, CmuBvhToHtrWithinOneHundredthMillimetre) {
  MOCAP_SHARED_DATA_OR_SKIP(path, "cmu_bvh/131_01.bvh");
  auto loaded = ReadBvh(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ASSERT_EQ(loaded->motion.num_frames(), 994);
  ExpectHtrRoundTrip(loaded->motion, 1e-5);
  ExpectHtrRoundTrip(loaded->motion, 1e-6);  // the stricter round-trip item
}

TEST(ConversionTest, CmuAsfAmcToHtrWithinOneHundredthMillimetre) {
  MOCAP_SHARED_DATA_OR_SKIP(asf, "cmu_calisthenics/13.asf");
  for (const char* amc_name : {"cmu_calisthenics/13_29.amc", "cmu_calisthenics/13_30.amc"}) {
    MOCAP_SHARED_DATA_OR_SKIP(amc, amc_name);
    auto loaded = ReadAsfAmc(asf, amc);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    ExpectHtrRoundTrip(loaded->motion, 1e-6);
  }
}

TEST(ConversionTest, MotionAnalysisHtrRoundTrip) {
  MOCAP_SHARED_DATA_OR_SKIP(path, "htr/animal3D_egnaro_skel_anim.htr");
  auto loaded = ReadHtr(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ExpectHtrRoundTrip(loaded->motion, 1e-6);
}

TEST(ConversionTest, RandomSkeletonsAndMotionsRoundTrip) {
  for (std::uint32_t seed = 100; seed < 140; ++seed) {
    testing::RandomMotionOptions options;
    options.num_segments = 2 + static_cast<int>(seed % 30);
    options.num_roots = 1 + static_cast<int>(seed % 2);
    options.translating_children = seed % 3 == 0;
    options.with_missing = seed % 5 == 0;
    options.max_offset_m = 0.01 + (seed % 7);
    ExpectHtrRoundTrip(testing::RandomMotion(seed, options), 1e-6);
  }
}

}  // namespace
}  // namespace mocap
