#include "mocap/capture/internal/spsc_queue.h"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

namespace mocap::capture {
namespace {

TEST(SpscQueueTest, FifoAndBounded) {
  SpscQueue<int> queue(3);
  EXPECT_EQ(queue.capacity(), 3u);
  for (int i = 0; i < 3; ++i) {
    int v = i;
    EXPECT_TRUE(queue.TryPush(v));
  }
  int extra = 99;
  EXPECT_FALSE(queue.TryPush(extra));
  EXPECT_EQ(extra, 99);  // a refused item is left to the caller
  EXPECT_EQ(queue.size(), 3u);
  int out = -1;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(queue.TryPop(out));
    EXPECT_EQ(out, i);
  }
  EXPECT_FALSE(queue.TryPop(out));
  // Wraps around.
  for (int round = 0; round < 10; ++round) {
    int v = round;
    ASSERT_TRUE(queue.TryPush(v));
    ASSERT_TRUE(queue.TryPop(out));
    EXPECT_EQ(out, round);
  }
}

TEST(SpscQueueTest, TwoThreadsSeeEveryItemInOrder) {
  SpscQueue<std::vector<int>> queue(8);
  constexpr int kItems = 20000;
  std::thread producer([&] {
    for (int i = 0; i < kItems;) {
      std::vector<int> item{i, -i};
      if (queue.TryPush(item)) ++i;
    }
  });
  int expected = 0;
  std::vector<int> item;
  while (expected < kItems) {
    if (!queue.TryPop(item)) continue;
    ASSERT_EQ(item.size(), 2u);
    ASSERT_EQ(item[0], expected);
    ASSERT_EQ(item[1], -expected);
    ++expected;
  }
  producer.join();
  EXPECT_EQ(queue.size(), 0u);
}

}  // namespace
}  // namespace mocap::capture
