// Per-thread niceness (util/thread_priority.h): a thread made nicer is, the others are not, and
// increments outside [0, 19] are refused.
#include "server/core/util/thread_priority.h"

#include <thread>

#include <gtest/gtest.h>

namespace marrt {
namespace {

TEST(ThreadPriority, OnlyTheCallingThreadBecomesNicer) {
  const int base = ThisThreadNiceness();
  if (base > 16) GTEST_SKIP() << "this test runs at niceness " << base << ": no room to lower it by 3";
  int inside = -100;
  absl::Status status;
  std::thread worker([&] {
    status = LowerThisThreadPriority(3);
    inside = ThisThreadNiceness();
  });
  worker.join();
  ASSERT_TRUE(status.ok()) << status;
  EXPECT_EQ(inside, base + 3);
  EXPECT_EQ(ThisThreadNiceness(), base);
}

TEST(ThreadPriority, ZeroChangesNothingAndOutOfRangeIsRefused) {
  const int base = ThisThreadNiceness();
  EXPECT_TRUE(LowerThisThreadPriority(0).ok());
  EXPECT_EQ(ThisThreadNiceness(), base);
  EXPECT_EQ(LowerThisThreadPriority(-1).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(LowerThisThreadPriority(20).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ThisThreadNiceness(), base);
}

}  // namespace
}  // namespace marrt
