#include "server/core/map/pose_graph.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <glog/logging.h>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

// Parameters of a node: quaternion (x, y, z, w: Eigen's order), translation, log scale.
struct NodeParams {
  std::array<double, 4> q;
  std::array<double, 3> t;
  double log_s;
};

struct EdgeCost {
  Sim3d measured_inverse;  // M⁻¹
  double translation_weight;
  double weight;

  template <typename T>
  bool operator()(const T* qi_p, const T* ti_p, const T* si_p, const T* qj_p, const T* tj_p, const T* sj_p,
                  T* residual) const {
    using Quat = Eigen::Quaternion<T>;
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Quat> qi(qi_p), qj(qj_p);
    const Eigen::Map<const Vec3> ti(ti_p), tj(tj_p);
    // S_j · S_i⁻¹ = (s_j / s_i, q_j q_i⁻¹, t_j - (s_j / s_i) q_j q_i⁻¹ t_i).
    const T ratio = ceres::exp(sj_p[0] - si_p[0]);
    const Quat q_rel = qj * qi.conjugate();
    const Vec3 t_rel = tj - ratio * (q_rel * ti);
    // E = M⁻¹ · that.
    const Quat qm = measured_inverse.rotation.cast<T>();
    const Quat q_err = qm * q_rel;
    const Vec3 t_err = T(measured_inverse.scale) * (qm * t_rel) + measured_inverse.translation.cast<T>();
    const T wxyz[4] = {q_err.w(), q_err.x(), q_err.y(), q_err.z()};
    T angle_axis[3];
    ceres::QuaternionToAngleAxis(wxyz, angle_axis);
    for (int k = 0; k < 3; ++k) {
      residual[k] = T(weight) * angle_axis[k];
      residual[3 + k] = T(weight * translation_weight) * t_err[k];
    }
    residual[6] = T(weight) * (sj_p[0] - si_p[0] + T(std::log(measured_inverse.scale)));
    return true;
  }
};

}  // namespace

absl::Status PoseGraphOptions::Check() const {
  if (max_iterations < 1) return InvalidField("max_iterations", "must be positive");
  if (!(length_scale >= 0.0) || !std::isfinite(length_scale)) return InvalidField("length_scale", "must be >= 0");
  return absl::OkStatus();
}

PoseGraphResult OptimizePoseGraph(const std::vector<Sim3d>& cam_from_world, const std::vector<bool>& fixed,
                                  const std::vector<PoseGraphEdge>& edges, const PoseGraphOptions& options) {
  CHECK(options.Check().ok()) << options.Check();
  CHECK_EQ(cam_from_world.size(), fixed.size());
  PoseGraphResult result;
  const int n = static_cast<int>(cam_from_world.size());
  if (n == 0 || edges.empty()) return result;
  double length = options.length_scale;
  if (length <= 0.0) {
    std::vector<double> lengths;
    lengths.reserve(edges.size());
    for (const PoseGraphEdge& e : edges) lengths.push_back(e.to_from_from.translation.norm());
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    length = lengths[lengths.size() / 2];
  }
  if (!(length > 1e-9)) length = 1.0;

  std::vector<NodeParams> params(n);
  for (int i = 0; i < n; ++i) {
    const Sim3d& s = cam_from_world[i];
    params[i].q = {s.rotation.x(), s.rotation.y(), s.rotation.z(), s.rotation.w()};
    params[i].t = {s.translation.x(), s.translation.y(), s.translation.z()};
    params[i].log_s = std::log(s.scale);
  }
  ceres::Problem problem;
  for (const PoseGraphEdge& e : edges) {
    CHECK(e.from >= 0 && e.from < n && e.to >= 0 && e.to < n && e.from != e.to) << "edge " << e.from << "->" << e.to;
    auto* cost = new ceres::AutoDiffCostFunction<EdgeCost, 7, 4, 3, 1, 4, 3, 1>(
        new EdgeCost{e.to_from_from.Inverse(), 1.0 / length, e.weight});
    NodeParams& a = params[e.from];
    NodeParams& b = params[e.to];
    problem.AddResidualBlock(cost, nullptr, a.q.data(), a.t.data(), &a.log_s, b.q.data(), b.t.data(), &b.log_s);
  }
  for (int i = 0; i < n; ++i) {
    if (!problem.HasParameterBlock(params[i].q.data())) continue;
    problem.SetManifold(params[i].q.data(), new ceres::EigenQuaternionManifold);
    if (fixed[i]) {
      problem.SetParameterBlockConstant(params[i].q.data());
      problem.SetParameterBlockConstant(params[i].t.data());
      problem.SetParameterBlockConstant(&params[i].log_s);
    }
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  result.usable = summary.IsSolutionUsable();
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.iterations = static_cast<int>(summary.iterations.size());
  result.cam_from_world.resize(n);
  for (int i = 0; i < n; ++i) {
    const NodeParams& p = params[i];
    result.cam_from_world[i] = Sim3d(std::exp(p.log_s), Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]),
                                     Eigen::Vector3d(p.t[0], p.t[1], p.t[2]));
  }
  return result;
}

}  // namespace marrt
