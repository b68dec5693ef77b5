// The poses kept for re-expression: one per frame, the newest pose of a frame replacing older
// ones, bounded to the newest frames, and rescaled about the world origin.
#include "server/core/pipeline/pose_history.h"

#include <gtest/gtest.h>

namespace marrt {
namespace {

Rigid3d At(double x) { return Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x, 2.0 * x, -x)); }

TEST(PoseHistory, KeepsTheNewestPoseOfEachFrameInOrder) {
  PoseHistory history(10);
  history.Record(3, At(3));
  history.Record(5, At(5));
  history.Record(1, At(1));  // a revised pose of an earlier frame
  history.Record(3, At(30));
  ASSERT_EQ(history.poses().size(), 3u);
  EXPECT_EQ(history.poses()[0].sequence, 1u);
  EXPECT_EQ(history.poses()[1].sequence, 3u);
  EXPECT_EQ(history.poses()[2].sequence, 5u);
  EXPECT_DOUBLE_EQ(history.poses()[1].world_from_cam.translation.x(), 30.0);
}

TEST(PoseHistory, IsBoundedToTheNewestFrames) {
  PoseHistory history(4);
  for (uint64_t s = 0; s < 10; ++s) history.Record(s, At(s));
  history.Record(2, At(2));  // older than any kept: not recorded
  ASSERT_EQ(history.poses().size(), 4u);
  EXPECT_EQ(history.poses().front().sequence, 6u);
  EXPECT_EQ(history.poses().back().sequence, 9u);
  PoseHistory none(0);
  none.Record(1, At(1));
  EXPECT_TRUE(none.poses().empty());
}

TEST(PoseHistory, RescalesPositionsAndKeepsOrientations) {
  PoseHistory history(4);
  Rigid3d turned = At(1);
  turned.rotation = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  history.Record(7, turned);
  history.Rescale(0.25);
  const Rigid3d& p = history.poses().front().world_from_cam;
  EXPECT_TRUE(p.translation.isApprox(Eigen::Vector3d(0.25, 0.5, -0.25)));
  EXPECT_TRUE(p.rotation.isApprox(turned.rotation));
  history.Clear();
  EXPECT_TRUE(history.poses().empty());
}

}  // namespace
}  // namespace marrt
