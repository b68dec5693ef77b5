// MoViC (thesis 4.5.2): both OpenGL conventions reproduce K [R | t] to 1e-6 px, with the row
// order each documents, and map near / far to the ends of GL's depth range.
#include "server/core/register/model_view.h"

#include <random>

#include <gtest/gtest.h>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

CameraIntrinsics TestCamera() {
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 512.0;
  k.fy = 498.0;
  k.cx = 317.3;
  k.cy = 245.8;
  return k;
}

Rigid3d RandomPose(std::mt19937& rng, double spread) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return Rigid3d(q.normalized(), Eigen::Vector3d(n(rng), n(rng), n(rng)) * spread);
}

// Window coordinates (GL: x right, y up from the bottom, pixel centres at +0.5) and NDC depth.
Eigen::Vector3d Window(const Eigen::Matrix4d& clip_from_model, const Eigen::Vector3d& x, const CameraIntrinsics& k) {
  const Eigen::Vector4d clip = clip_from_model * x.homogeneous();
  const Eigen::Vector3d ndc = clip.head<3>() / clip.w();
  return {(ndc.x() + 1.0) * k.width / 2.0, (ndc.y() + 1.0) * k.height / 2.0, ndc.z()};
}

TEST(ModelViewTest, BothConventionsReproduceThePinholeProjection) {
  const CameraIntrinsics k = TestCamera();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double near = 0.05, far = 80.0, scale = 1.7;
  int checked = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Rigid3d cam_from_world = RandomPose(rng, 0.5);
    const Rigid3d world_from_model = RandomPose(rng, 0.5);
    const Eigen::Matrix4d cam_from_model = GlModelView(cam_from_world, world_from_model, scale);
    const Eigen::Matrix4d internal = GlProjectionFromIntrinsics(k, near, far) * cam_from_model;
    const StandardGlMatrices gl = StandardGlFromCamFromModel(k, cam_from_model, near, far);
    const Eigen::Matrix4d standard = gl.projection * gl.model_view;
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector3d x_model(unit(rng), unit(rng), unit(rng));
      const Eigen::Vector3d x_cam = cam_from_world * (world_from_model * (scale * x_model));
      if (x_cam.z() < 0.2) continue;
      const Eigen::Vector3d uvw = k.K() * x_cam;
      const double u = uvw.x() / uvw.z(), v = uvw.y() / uvw.z();

      const Eigen::Vector3d a = Window(internal, x_model, k);  // window y = v + 0.5
      EXPECT_NEAR(a.x() - 0.5, u, 1e-6);
      EXPECT_NEAR(a.y() - 0.5, v, 1e-6);
      const Eigen::Vector3d b = Window(standard, x_model, k);  // window y = H - (v + 0.5)
      EXPECT_NEAR(b.x() - 0.5, u, 1e-6);
      EXPECT_NEAR(k.height - b.y() - 0.5, v, 1e-6);
      EXPECT_NEAR(a.z(), b.z(), 1e-9);
      // GL camera axes: in front of the camera means z < 0.
      EXPECT_LT((gl.model_view * x_model.homogeneous()).z(), 0.0);
      ++checked;
    }
    // diag(1, -1, -1) is a rotation: winding is kept for clients that cull back faces.
    EXPECT_GT((gl.model_view.topLeftCorner<3, 3>().determinant()), 0.0);
  }
  EXPECT_GT(checked, 300);
}

TEST(ModelViewTest, NearAndFarMapToTheEndsOfTheDepthRange) {
  const CameraIntrinsics k = TestCamera();
  const double near = 0.1, far = 25.0;
  const Eigen::Matrix4d internal = GlProjectionFromIntrinsics(k, near, far);
  const Eigen::Matrix4d standard = StandardGlProjectionFromIntrinsics(k, near, far);
  const Eigen::Matrix4d gl_from_cv = Eigen::Vector4d(1, -1, -1, 1).asDiagonal();
  for (const auto& [z, ndc] : {std::pair{near, -1.0}, std::pair{far, 1.0}}) {
    const Eigen::Vector3d x_cam(0.3 * z, -0.2 * z, z);
    EXPECT_NEAR(Window(internal, x_cam, k).z(), ndc, 1e-9);
    EXPECT_NEAR(Window(standard * gl_from_cv, x_cam, k).z(), ndc, 1e-9);
  }
}

TEST(ModelViewTest, ModelViewIsTheScaledChainOfTransforms) {
  std::mt19937 rng(3);
  const Rigid3d cam_from_world = RandomPose(rng, 2.0), world_from_model = RandomPose(rng, 2.0);
  const Eigen::Matrix4d m = GlModelView(cam_from_world, world_from_model, 0.25);
  const Eigen::Vector3d x(0.4, -1.2, 2.0);
  EXPECT_LT(((m * x.homogeneous()).head<3>() - cam_from_world * (world_from_model * (0.25 * x))).norm(), 1e-12);
  EXPECT_EQ(m.row(3), Eigen::RowVector4d(0, 0, 0, 1));
}

TEST(ModelViewTest, ColumnMajorPutsColumnsFirst) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = 10 * r + c;
  }
  const std::array<float, 16> a = ColumnMajor(m);
  EXPECT_EQ(a[1], 10.0f);  // (1, 0)
  EXPECT_EQ(a[4], 1.0f);   // (0, 1)
  EXPECT_EQ(a[12], 3.0f);  // (0, 3): the translation's x
  EXPECT_EQ(a[15], 33.0f);
}

TEST(ModelViewTest, ClipRangeErrorsNameTheField) {
  EXPECT_TRUE(CheckClipRange(0.1, 10.0).ok());
  EXPECT_EQ(ErrorField(CheckClipRange(0.0, 10.0)), "near");
  EXPECT_EQ(ErrorField(CheckClipRange(std::nan(""), 10.0)), "near");
  EXPECT_EQ(ErrorField(CheckClipRange(1.0, 1.0)), "far");
  EXPECT_EQ(ErrorField(CheckClipRange(1.0, INFINITY)), "far");
}

}  // namespace
}  // namespace marrt
