// The latest-wins mailbox hands back what it displaces, so no frame goes unanswered.
#include "server/core/util/latest_mailbox.h"

#include <gtest/gtest.h>

namespace marrt {
namespace {

TEST(LatestMailbox, NewerItemDisplacesTheWaitingOne) {
  LatestMailbox<int> box;
  EXPECT_TRUE(box.empty());
  EXPECT_FALSE(box.Put(1).has_value());
  const auto displaced = box.Put(2);
  ASSERT_TRUE(displaced.has_value());
  EXPECT_EQ(*displaced, 1);
  EXPECT_EQ(box.Take(), 2);
  EXPECT_TRUE(box.empty());
  EXPECT_FALSE(box.Take().has_value());
}

}  // namespace
}  // namespace marrt
