// The Solver's one way to run Levenberg–Marquardt on a small pose problem (a rotation and a
// translation against many residuals): Ceres with dense QR, one thread, silent. Shared by the
// relative-pose (Sampson) and absolute-pose (reprojection) refiners.
#pragma once

#include <ceres/ceres.h>

namespace marrt {

// True when Ceres reports a usable solution.
inline bool SolveDensePoseProblem(ceres::Problem* problem, int max_iterations) {
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = max_iterations;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, problem, &summary);
  return summary.IsSolutionUsable();
}

}  // namespace marrt
