#include "server/core/camera/rolling_shutter.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace marrt {
namespace {

CameraIntrinsics Phone() {
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 520.0;
  k.cx = 319.5;
  k.cy = 239.5;
  k.readout_s = 0.025;
  return k;
}

// Where a rolling-shutter camera sees `x_mid` (a point in the middle row's camera): the row it
// lands on is read at a time that depends on the row, so iterate to the fixed point.
Eigen::Vector2d SeenAt(const CameraIntrinsics& k, const CameraVelocity& v, const Eigen::Vector3d& x_mid) {
  Eigen::Vector2d px = k.NormalizedToPixel(x_mid.hnormalized());
  for (int it = 0; it < 50; ++it) {
    const double tau = k.readout_s * (px.y() / (k.height - 1) - 0.5);
    const Eigen::Vector3d turn = tau * v.angular_rad_s;
    const Eigen::Matrix3d r = turn.norm() > 0 ? Eigen::AngleAxisd(turn.norm(), turn.normalized()).toRotationMatrix()
                                              : Eigen::Matrix3d::Identity();
    px = k.NormalizedToPixel((r * x_mid + tau * v.linear_per_s).hnormalized());
  }
  return px;
}

struct Sample {
  Eigen::Vector3d x_mid;
  Eigen::Vector2d seen_px;
};

std::vector<Sample> Scene(const CameraIntrinsics& k, const CameraVelocity& v) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(0.8, 6.0);
  std::vector<Sample> out;
  while (out.size() < 200) {
    const double z = depth(rng);
    const Eigen::Vector3d x(u(rng) * 0.55 * z, u(rng) * 0.42 * z, z);
    const Eigen::Vector2d px = SeenAt(k, v, x);
    if (px.x() < 0 || px.y() < 0 || px.x() > k.width - 1 || px.y() > k.height - 1) continue;
    out.push_back({x, px});
  }
  return out;
}

// The worst pixel distance between the corrected observation and the middle row's projection.
double WorstError(const CameraIntrinsics& k, const ShutterCorrection& correction, const std::vector<Sample>& scene,
                  bool with_depth) {
  double worst = 0.0;
  for (const Sample& s : scene) {
    const Eigen::Vector2d xy = k.PixelToNormalized(s.seen_px);
    const Eigen::Vector2d fixed = correction.ToMiddleRow(xy, s.seen_px.y(), with_depth ? s.x_mid.z() : 0.0);
    worst = std::max(worst, (k.NormalizedToPixel(fixed) - k.NormalizedToPixel(s.x_mid.hnormalized())).norm());
  }
  return worst;
}

TEST(RollingShutter, ATurnIsUndoneWithoutDepth) {
  const CameraIntrinsics k = Phone();
  CameraVelocity v;
  v.angular_rad_s = Eigen::Vector3d(0.4, -1.1, 0.3);  // about 70 °/s, a brisk pan
  const std::vector<Sample> scene = Scene(k, v);
  const ShutterCorrection none;
  const ShutterCorrection correction(k, v);
  ASSERT_TRUE(correction.active());
  EXPECT_GT(WorstError(k, none, scene, false), 5.0);  // what the readout shifts, uncorrected
  EXPECT_LT(WorstError(k, correction, scene, false), 0.02);
}

TEST(RollingShutter, ATranslationIsUndoneWithTheDepth) {
  const CameraIntrinsics k = Phone();
  CameraVelocity v;
  v.angular_rad_s = Eigen::Vector3d(-0.2, 0.5, 0.1);
  v.linear_per_s = Eigen::Vector3d(0.8, -0.3, 1.5);  // a walk, map units of a metre
  const std::vector<Sample> scene = Scene(k, v);
  const ShutterCorrection correction(k, v);
  const double turn_only = WorstError(k, correction, scene, false);
  EXPECT_GT(turn_only, 1.0);  // the translation's shift needs the depth
  EXPECT_LT(WorstError(k, correction, scene, true), 0.05);
}

TEST(RollingShutter, AGlobalShutterOrAnUnknownMotionChangesNothing) {
  CameraIntrinsics global = Phone();
  global.readout_s = 0.0;
  CameraVelocity v;
  v.angular_rad_s = Eigen::Vector3d(0.0, 1.0, 0.0);
  EXPECT_FALSE(ShutterCorrection(global, v).active());
  CameraVelocity nan = v;
  nan.linear_per_s.x() = std::nan("");
  EXPECT_FALSE(ShutterCorrection(Phone(), nan).active());
  const ShutterCorrection correction(Phone(), v);
  // The middle row is read at the frame's time: nothing moves there.
  const Eigen::Vector2d xy(0.1, 0.0);
  EXPECT_NEAR((correction.ToMiddleRow(xy, 239.5) - xy).norm(), 0.0, 1e-15);
}

TEST(RollingShutter, TheReadoutIsCheckedWithTheCamera) {
  CameraIntrinsics k = Phone();
  EXPECT_TRUE(k.Check().ok());
  for (double bad : {-0.001, std::nan(""), CameraIntrinsics::kMaxReadoutS * 2}) {
    k.readout_s = bad;
    const absl::Status s = k.Check();
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find("camera.readout_s"), std::string::npos) << s;
  }
}

}  // namespace
}  // namespace marrt
