// The motion model (pipeline/motion_model.h) on exact poses.
#include "server/core/pipeline/motion_model.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace marrt {
namespace {

// The motion model: constant velocity along a chain of tracked frames, the current pose itself
// when the chain is broken (the pose came from elsewhere) or has one frame only.
TEST(MotionModel, PredictsConstantVelocityAndBreaksItsChainByItself) {
  const Rigid3d step(Eigen::Quaterniond(Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY())),
                     Eigen::Vector3d(0, 0.02, 0));  // along its axis: n steps are n x the translation
  const Rigid3d a;
  const Rigid3d b = step * a;
  const Rigid3d c = step * b;
  MotionModel model;
  EXPECT_EQ((model.Predict(a, 0.1).translation - a.translation).norm(), 0.0);
  model.Tracked(a, b, 0.1);  // one tracked frame: no velocity yet
  EXPECT_LT((model.Predict(b, 0.2).translation - b.translation).norm(), 1e-15);
  model.Tracked(b, c, 0.2);
  const Rigid3d predicted = model.Predict(c, 0.3);
  const Rigid3d expected = step * c;
  EXPECT_LT((predicted.translation - expected.translation).norm(), 1e-12);
  EXPECT_LT(RotationAngleDeg(predicted.rotation, expected.rotation), 1e-9);
  // Two frames' time later (one superseded in between): twice the motion.
  const Rigid3d twice = model.Predict(c, 0.4);
  EXPECT_LT((twice.translation - (step * step * c).translation).norm(), 1e-12);
  EXPECT_LT(RotationAngleDeg(twice.rotation, (step * step * c).rotation), 1e-9);
  // Without increasing timestamps: one frame's motion.
  EXPECT_LT((model.Predict(c, 0.2).translation - expected.translation).norm(), 1e-12);
  const Rigid3d elsewhere(Eigen::Quaterniond::Identity(), Eigen::Vector3d(5, 0, 0));  // relocalised
  EXPECT_LT((model.Predict(elsewhere, 0.3).translation - elsewhere.translation).norm(), 1e-15);
  model.Tracked(elsewhere, step * elsewhere, 0.3);  // the chain restarts: no velocity from c
  EXPECT_LT((model.Predict(step * elsewhere, 0.4).translation - (step * elsewhere).translation).norm(), 1e-15);
}

// The velocity the rolling-shutter correction moves the rows by: the last tracked motion per
// second, or the move to a pose just found; none off the chain.
TEST(MotionModel, GivesTheVelocityPerSecondOfTheLastMotion) {
  const Rigid3d step(Eigen::Quaterniond(Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY())),
                     Eigen::Vector3d(0, 0.02, 0));
  const Rigid3d a;
  const Rigid3d b = step * a;
  const Rigid3d c = step * b;
  MotionModel model;
  model.Tracked(a, b, 0.1);
  EXPECT_FALSE(model.Velocity(b).has_value());  // one tracked frame: no velocity yet
  const std::optional<CameraVelocity> to_c = model.VelocityTo(b, c, 0.15);
  ASSERT_TRUE(to_c.has_value());
  EXPECT_LT((to_c->angular_rad_s - Eigen::Vector3d(0, 0.2, 0)).norm(), 1e-12);  // 0.01 rad in 0.05 s
  EXPECT_LT((to_c->linear_per_s - Eigen::Vector3d(0, 0.4, 0)).norm(), 1e-12);
  EXPECT_FALSE(model.VelocityTo(c, c, 0.15).has_value());  // c is not the held pose
  EXPECT_FALSE(model.VelocityTo(b, c, 0.1).has_value());   // no time passed
  model.Tracked(b, c, 0.15);
  const std::optional<CameraVelocity> v = model.Velocity(c);
  ASSERT_TRUE(v.has_value());
  EXPECT_LT((v->angular_rad_s - to_c->angular_rad_s).norm(), 1e-12);
  EXPECT_LT((v->linear_per_s - to_c->linear_per_s).norm(), 1e-12);
  EXPECT_FALSE(model.Velocity(a).has_value());  // off the chain
}

}  // namespace
}  // namespace marrt
