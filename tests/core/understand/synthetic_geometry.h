// Synthetic multiple-view problems with exact ground truth, for the Scene Understander's solver,
// estimator and pose-estimator tests and for `marrt-bench solvers`: random relative and absolute
// poses, general and planar scenes, and the normalised observations of their points, with
// optional Gaussian pixel noise. Deterministic on every platform: the raw output of
// std::mt19937_64 (fully specified by the standard) is mapped to doubles here, since the
// standard distributions differ between library implementations.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/rigid3.h"

namespace marrt::testing {

// The pinhole camera the synthetic problems are observed with: 640x480, focal 500 px, centred.
inline CameraIntrinsics TestCamera() {
  CameraIntrinsics cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 500.0;
  cam.cx = 320;
  cam.cy = 240;
  return cam;
}

class GeometryRng {
 public:
  explicit GeometryRng(uint64_t seed) : engine_(seed) {}

  // Uniform in [lo, hi) from the top 53 bits of one output.
  double Uniform(double lo, double hi) { return lo + (hi - lo) * (static_cast<double>(engine_() >> 11) * 0x1.0p-53); }
  // Box–Muller.
  double Gaussian(double sigma) {
    const double u1 = std::max(Uniform(0.0, 1.0), 1e-300), u2 = Uniform(0.0, 1.0);
    return sigma * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
  Eigen::Vector3d UnitVector() {
    for (;;) {
      const Eigen::Vector3d v(Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1));
      const double n = v.norm();
      if (n > 1e-3 && n <= 1.0) return v / n;
    }
  }
  // A rotation by an angle uniform in [0, max_angle_rad] about a uniformly random axis.
  Eigen::Matrix3d Rotation(double max_angle_rad) {
    const Eigen::Vector3d axis = UnitVector();
    return Eigen::AngleAxisd(Uniform(0.0, max_angle_rad), axis).toRotationMatrix();
  }

 private:
  std::mt19937_64 engine_;
};

struct TwoViewScene {
  Rigid3d cur_from_ref;                     // ground truth, ‖translation‖ = 1 unless a pure rotation
  std::vector<Eigen::Vector3d> points_ref;  // in the reference camera frame
  std::vector<Eigen::Vector2d> ref, cur;    // normalised observations (noisy if asked)
  // Planar scenes: the plane nᵀ·X + d = 0 in the reference frame, n towards the camera (d > 0).
  Eigen::Vector3d plane_normal_ref = Eigen::Vector3d::Zero();
  double plane_distance = 0.0;
};

struct TwoViewSceneOptions {
  int num_points = 100;
  double noise_px = 0.0;
  double focal_px = 500.0;
  double max_rotation_rad = 0.3;
  double baseline = 1.0;  // 0 for a pure rotation
  // Translation mostly parallel to the image plane (|t_z| ≤ 0.25·‖t‖), as when a user pans the
  // camera sideways to initialise; otherwise any direction.
  bool lateral = false;
  // Points in front of the reference camera at depth in [min_depth, max_depth] within the field
  // of view |x| ≤ half_fov_tan, |y| ≤ 0.75·half_fov_tan; they must also be seen by the current view.
  double min_depth = 4.0, max_depth = 8.0;
  double half_fov_tan = 0.6;
  // Planar scene: all points on one plane, tilted by up to max_plane_tilt_rad from fronto-parallel.
  bool planar = false;
  double max_plane_tilt_rad = 0.5;
};

inline TwoViewScene MakeTwoViewScene(const TwoViewSceneOptions& o, GeometryRng* rng) {
  TwoViewScene s;
  const Eigen::Matrix3d r = rng->Rotation(o.max_rotation_rad);
  Eigen::Vector3d direction = rng->UnitVector();
  if (o.lateral) {
    const double phi = rng->Uniform(0.0, 2.0 * M_PI);
    direction = Eigen::Vector3d(std::cos(phi), std::sin(phi), rng->Uniform(-0.25, 0.25)).normalized();
  }
  s.cur_from_ref = Rigid3d(r, o.baseline * direction);
  if (o.planar) {
    // Normal towards the camera: −z tilted, plane through a point at mid depth.
    const Eigen::Matrix3d tilt = rng->Rotation(o.max_plane_tilt_rad);
    s.plane_normal_ref = tilt * Eigen::Vector3d(0, 0, -1);
    s.plane_distance = 0.5 * (o.min_depth + o.max_depth) * -s.plane_normal_ref.z();
  }
  const double fx = o.half_fov_tan, fy = 0.75 * o.half_fov_tan;
  int attempts = 0;
  while (static_cast<int>(s.points_ref.size()) < o.num_points && ++attempts < 1000 * (o.num_points + 10)) {
    const Eigen::Vector2d xy(rng->Uniform(-fx, fx), rng->Uniform(-fy, fy));
    double depth = rng->Uniform(o.min_depth, o.max_depth);
    if (o.planar) {
      const double denom = s.plane_normal_ref.dot(xy.homogeneous());
      if (!(denom < 0.0)) continue;
      depth = -s.plane_distance / denom;
      if (depth < 0.5 * o.min_depth || depth > 2.0 * o.max_depth) continue;
    }
    const Eigen::Vector3d x_ref = depth * xy.homogeneous();
    const Eigen::Vector3d x_cur = s.cur_from_ref * x_ref;
    if (x_cur.z() < 0.5) continue;
    const Eigen::Vector2d p_cur = x_cur.hnormalized();
    if (std::abs(p_cur.x()) > 1.5 * fx || std::abs(p_cur.y()) > 1.5 * fy) continue;
    const double sigma = o.noise_px / o.focal_px;
    s.points_ref.push_back(x_ref);
    s.ref.push_back(xy + Eigen::Vector2d(rng->Gaussian(sigma), rng->Gaussian(sigma)));
    s.cur.push_back(p_cur + Eigen::Vector2d(rng->Gaussian(sigma), rng->Gaussian(sigma)));
  }
  return s;
}

struct AbsolutePoseScene {
  Rigid3d cam_from_world;
  std::vector<Eigen::Vector3d> points_world;
  std::vector<Eigen::Vector2d> xy;  // normalised observations (noisy if asked)
};

inline AbsolutePoseScene MakeAbsolutePoseScene(int num_points, double noise_px, double focal_px, GeometryRng* rng) {
  AbsolutePoseScene s;
  s.cam_from_world =
      Rigid3d(rng->Rotation(M_PI), Eigen::Vector3d(rng->Uniform(-2, 2), rng->Uniform(-2, 2), rng->Uniform(-2, 2)));
  const Rigid3d world_from_cam = s.cam_from_world.Inverse();
  const double sigma = noise_px / focal_px;
  for (int i = 0; i < num_points; ++i) {
    const Eigen::Vector2d xy(rng->Uniform(-0.6, 0.6), rng->Uniform(-0.45, 0.45));
    const Eigen::Vector3d x_cam = rng->Uniform(2.0, 10.0) * xy.homogeneous();
    s.points_world.push_back(world_from_cam * x_cam);
    s.xy.push_back(xy + Eigen::Vector2d(rng->Gaussian(sigma), rng->Gaussian(sigma)));
  }
  return s;
}

// Essential matrices are equal up to scale and sign: the distance between unit-Frobenius ones.
inline double EssentialDistance(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d an = a / a.norm(), bn = b / b.norm();
  return std::min((an - bn).norm(), (an + bn).norm());
}

}  // namespace marrt::testing
