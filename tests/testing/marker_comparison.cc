#include "mocap/testing/marker_comparison.h"

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

namespace mocap::testing {

bool SameDouble(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof(a)) == 0;
}

void ExpectIdenticalTrajectories(const reconstruct::MarkerTrajectories& a,
                                 const reconstruct::MarkerTrajectories& b, bool compare_up_axis) {
  EXPECT_EQ(a.marker_names, b.marker_names);
  EXPECT_EQ(a.frame_rate_hz, b.frame_rate_hz);
  ASSERT_EQ(a.num_frames, b.num_frames);
  EXPECT_EQ(a.first_frame_number, b.first_frame_number);
  EXPECT_TRUE(SameDouble(a.first_time_s, b.first_time_s)) << a.first_time_s << " vs " << b.first_time_s;
  if (compare_up_axis) {
    EXPECT_EQ(a.up_axis, b.up_axis);
  }
  ASSERT_EQ(a.positions_m.size(), b.positions_m.size());
  int mismatches = 0;
  for (std::size_t i = 0; i < a.positions_m.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!SameDouble(a.positions_m[i][k], b.positions_m[i][k]) && ++mismatches < 5) {
        ADD_FAILURE() << "sample " << i << " axis " << k << ": " << a.positions_m[i][k] << " vs "
                      << b.positions_m[i][k];
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
}

}  // namespace mocap::testing
