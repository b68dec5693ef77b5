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

}  // namespace
}  // namespace marrt
