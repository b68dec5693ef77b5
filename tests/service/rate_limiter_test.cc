// The token bucket behind --max-fps-per-session, on explicit clock readings.
#include "server/service/rate_limiter.h"

#include <gtest/gtest.h>

namespace marrt {
namespace {

using std::chrono::milliseconds;

TEST(RateLimiterTest, ABurstOfOneSecondThenTheRate) {
  RateLimiter limiter(10.0);
  const RateLimiter::Clock::time_point t0{};
  int allowed = 0;
  for (int i = 0; i < 30; ++i) allowed += limiter.Allow(t0);
  EXPECT_EQ(allowed, 10);
  EXPECT_FALSE(limiter.Allow(t0 + milliseconds(50)));
  EXPECT_TRUE(limiter.Allow(t0 + milliseconds(110)));  // 1.1 tokens refilled
  EXPECT_FALSE(limiter.Allow(t0 + milliseconds(150)));
  // Paced at the rate, every event passes.
  for (int i = 1; i <= 50; ++i) EXPECT_TRUE(limiter.Allow(t0 + milliseconds(110 + 100 * i))) << i;
}

TEST(RateLimiterTest, ZeroMeansNoLimitAndSlowRatesStillAllowOne) {
  RateLimiter unlimited(0.0);
  for (int i = 0; i < 1000; ++i) EXPECT_TRUE(unlimited.Allow());
  RateLimiter slow(0.5);
  const RateLimiter::Clock::time_point t0{};
  EXPECT_TRUE(slow.Allow(t0));
  EXPECT_FALSE(slow.Allow(t0 + milliseconds(1000)));
  EXPECT_TRUE(slow.Allow(t0 + milliseconds(2100)));
}

}  // namespace
}  // namespace marrt
