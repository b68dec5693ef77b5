#include "tools/eval/trajectory_metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "tools/eval/alignment.h"
#include "tools/eval/association.h"

namespace marrt::eval {
namespace {

ErrorStats Stats(std::vector<double> errors) {
  ErrorStats stats;
  if (errors.empty()) return stats;
  double sum_sq = 0.0;
  for (double e : errors) sum_sq += e * e;
  stats.rmse = std::sqrt(sum_sq / static_cast<double>(errors.size()));
  std::sort(errors.begin(), errors.end());
  const size_t n = errors.size();
  stats.median = n % 2 == 1 ? errors[n / 2] : 0.5 * (errors[n / 2 - 1] + errors[n / 2]);
  stats.max = errors.back();
  return stats;
}

double RmsOf(const std::vector<double>& values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  double sum_sq = 0.0;
  for (double v : values) sum_sq += v * v;
  return std::sqrt(sum_sq / static_cast<double>(values.size()));
}

Trajectory SortedByTime(Trajectory trajectory) {
  std::stable_sort(trajectory.begin(), trajectory.end(),
                   [](const StampedPose& a, const StampedPose& b) { return a.timestamp_s < b.timestamp_s; });
  return trajectory;
}

double PathLength(const Trajectory& sorted) {
  double length = 0.0;
  for (size_t i = 1; i < sorted.size(); ++i) {
    length += (sorted[i].world_from_cam.translation - sorted[i - 1].world_from_cam.translation).norm();
  }
  return length;
}

// ATE of the camera centres (world_from_cam translations) after aligning est onto gt.
absl::StatusOr<std::pair<Sim3d, ErrorStats>> AlignedAte(const std::vector<Eigen::Vector3d>& est_centres,
                                                        const std::vector<Eigen::Vector3d>& gt_centres,
                                                        bool estimate_scale) {
  UmeyamaOptions options;
  options.estimate_scale = estimate_scale;
  options.allow_non_unique_rotation = true;  // a straight path still has well-defined errors
  absl::StatusOr<Sim3d> gt_from_est = UmeyamaAlign(est_centres, gt_centres, options);
  if (!gt_from_est.ok()) return gt_from_est.status();
  std::vector<double> errors(est_centres.size());
  for (size_t i = 0; i < est_centres.size(); ++i) errors[i] = ((*gt_from_est) * est_centres[i] - gt_centres[i]).norm();
  return std::make_pair(*gt_from_est, Stats(std::move(errors)));
}

void AppendJsonString(std::string* out, const std::string& s) {
  out->push_back('"');
  for (unsigned char c : s) {
    switch (c) {
      case '"': out->append("\\\""); break;
      case '\\': out->append("\\\\"); break;
      case '\n': out->append("\\n"); break;
      case '\t': out->append("\\t"); break;
      case '\r': out->append("\\r"); break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out->append(buf);
        } else {
          out->push_back(static_cast<char>(c));
        }
    }
  }
  out->push_back('"');
}

std::string JsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

}  // namespace

absl::Status TrajectoryEvalOptions::Check() const {
  if (!std::isfinite(max_time_diff_s) || max_time_diff_s < 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_time_diff_s must be finite and non-negative, got ", max_time_diff_s));
  }
  if (rpe_delta < 1) return absl::InvalidArgumentError(absl::StrCat("rpe_delta must be at least 1, got ", rpe_delta));
  return absl::OkStatus();
}

absl::StatusOr<TrajectoryReport> EvaluateTrajectory(const Trajectory& gt_in, const Trajectory& est,
                                                    const TrajectoryEvalOptions& options) {
  if (absl::Status st = options.Check(); !st.ok()) return st;
  if (gt_in.empty()) return absl::InvalidArgumentError("ground-truth trajectory has no poses");
  // Sorted, so that a ground-truth index is a frame number for the path length and the RPE step.
  const Trajectory gt = SortedByTime(gt_in);

  TrajectoryReport report;
  report.gt_frames = static_cast<int>(gt.size());
  report.est_frames = static_cast<int>(est.size());
  report.rpe_delta = options.rpe_delta;
  report.max_time_diff_s = options.max_time_diff_s;
  report.path_length = PathLength(gt);

  absl::StatusOr<std::vector<TimeMatch>> matches = AssociateByTimestamp(gt, est, options.max_time_diff_s);
  if (!matches.ok()) return matches.status();
  report.matched = static_cast<int>(matches->size());
  report.tracked_fraction = static_cast<double>(report.matched) / static_cast<double>(report.gt_frames);

  std::vector<std::string> notes;
  if (est.empty()) {
    notes.push_back("the estimated trajectory has no poses (tracking never initialised?)");
  } else if (2 * matches->size() < est.size()) {
    // Most estimated poses found no partner: far more likely a wrong time base than lost frames.
    const auto [est_first, est_last] =
        std::minmax_element(est.begin(), est.end(),
                            [](const StampedPose& a, const StampedPose& b) { return a.timestamp_s < b.timestamp_s; });
    notes.push_back(absl::StrCat("only ", matches->size(), " of ", est.size(),
                                 " estimated poses lie within max_time_diff_s=", options.max_time_diff_s,
                                 " s of a ground-truth pose (ground truth ", gt.front().timestamp_s, "..",
                                 gt.back().timestamp_s, " s, estimate ", est_first->timestamp_s, "..",
                                 est_last->timestamp_s, " s); check the time base, e.g. --fps for KITTI"));
  }
  if (report.path_length == 0.0) {
    notes.push_back(
        "the ground-truth camera does not move: Sim(3) alignment may shrink the estimate to a point, read ate_se3");
  }

  std::vector<Eigen::Vector3d> gt_centres, est_centres;
  for (const TimeMatch& m : *matches) {
    gt_centres.push_back(gt[m.gt_index].world_from_cam.translation);
    est_centres.push_back(est[m.est_index].world_from_cam.translation);
  }
  if (!matches->empty() && matches->size() < 3) {
    notes.push_back(absl::StrCat("only ", matches->size(), " matched poses; ATE needs at least 3"));
  } else if (matches->size() >= 3) {
    auto sim3 = AlignedAte(est_centres, gt_centres, /*estimate_scale=*/true);
    if (sim3.ok()) {
      report.sim3_scale = sim3->first.scale;
      report.ate_sim3 = sim3->second;
      if (report.path_length > 0.0) report.ate_sim3_percent_of_path = 100.0 * report.ate_sim3.rmse / report.path_length;
    } else {
      notes.push_back(absl::StrCat("no Sim(3) ATE: ", sim3.status().message()));
    }
    auto se3 = AlignedAte(est_centres, gt_centres, /*estimate_scale=*/false);
    if (se3.ok()) {
      report.ate_se3 = se3->second;
    } else {
      notes.push_back(absl::StrCat("no SE(3) ATE: ", se3.status().message()));
    }
  }

  if (!matches->empty()) {
    // gt_from_est rotation: the projection onto SO(3) of the sum of R_gt · R_estᵀ.
    Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
    for (const TimeMatch& m : *matches) {
      sum += gt[m.gt_index].world_from_cam.rotation.toRotationMatrix() *
             est[m.est_index].world_from_cam.rotation.toRotationMatrix().transpose();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
    const Eigen::Quaterniond gt_from_est(Eigen::Matrix3d(svd.matrixU() * d * svd.matrixV().transpose()));
    std::vector<double> errors;
    for (const TimeMatch& m : *matches) {
      errors.push_back(RotationAngleDeg(gt[m.gt_index].world_from_cam.rotation,
                                        gt_from_est * est[m.est_index].world_from_cam.rotation));
    }
    report.ate_rotation_deg = Stats(std::move(errors));
  }

  // RPE between ground-truth frames i and i + delta when both are matched, so that a stretch
  // without tracking never turns into one long relative step.
  std::vector<long> est_of_gt(gt.size(), -1);
  for (const TimeMatch& m : *matches) est_of_gt[m.gt_index] = static_cast<long>(m.est_index);
  std::vector<double> rpe_t, rpe_r_deg;
  const size_t delta = static_cast<size_t>(options.rpe_delta);
  for (size_t i = 0; i + delta < gt.size(); ++i) {
    const long ei = est_of_gt[i], ej = est_of_gt[i + delta];
    if (ei < 0 || ej < 0) continue;
    const Rigid3d gt_i_from_j = gt[i].world_from_cam.Inverse() * gt[i + delta].world_from_cam;
    const Rigid3d est_i_from_j = est[ei].world_from_cam.Inverse() * est[ej].world_from_cam;
    rpe_r_deg.push_back(RotationAngleDeg(gt_i_from_j.rotation, est_i_from_j.rotation));
    if (std::isfinite(report.sim3_scale)) {
      rpe_t.push_back((report.sim3_scale * est_i_from_j.translation - gt_i_from_j.translation).norm());
    }
  }
  report.rpe_pairs = static_cast<int>(rpe_r_deg.size());
  report.rpe_rotation_rmse_deg = RmsOf(rpe_r_deg);
  report.rpe_translation_rmse = RmsOf(rpe_t);
  if (report.rpe_pairs == 0 && !matches->empty()) {
    notes.push_back(absl::StrCat("no RPE: no two matched ground-truth frames ", options.rpe_delta, " apart"));
  } else if (report.rpe_pairs > 0 && rpe_t.empty()) {
    notes.push_back("no RPE translation: it needs the Sim(3) scale");
  }

  report.note = absl::StrJoin(notes, "; ");
  return report;
}

std::string ToJson(const TrajectoryReport& r) {
  std::string out = "{";
  bool first = true;
  auto key = [&](const char* name) {
    if (!first) out.append(", ");
    first = false;
    AppendJsonString(&out, name);
    out.append(": ");
  };
  auto integer = [&](const char* name, int v) {
    key(name);
    out.append(std::to_string(v));
  };
  auto number = [&](const char* name, double v) {
    key(name);
    out.append(JsonNumber(v));
  };
  integer("gt_frames", r.gt_frames);
  integer("est_frames", r.est_frames);
  integer("matched", r.matched);
  number("tracked_fraction", r.tracked_fraction);
  number("ate_sim3_rmse", r.ate_sim3.rmse);
  number("ate_sim3_median", r.ate_sim3.median);
  number("ate_sim3_max", r.ate_sim3.max);
  number("ate_se3_rmse", r.ate_se3.rmse);
  number("ate_se3_median", r.ate_se3.median);
  number("ate_se3_max", r.ate_se3.max);
  number("sim3_scale", r.sim3_scale);
  number("path_length", r.path_length);
  number("ate_sim3_percent_of_path", r.ate_sim3_percent_of_path);
  number("ate_rotation_rmse_deg", r.ate_rotation_deg.rmse);
  number("ate_rotation_max_deg", r.ate_rotation_deg.max);
  integer("rpe_delta", r.rpe_delta);
  integer("rpe_pairs", r.rpe_pairs);
  number("rpe_translation_rmse", r.rpe_translation_rmse);
  number("rpe_rotation_rmse_deg", r.rpe_rotation_rmse_deg);
  number("max_time_diff_s", r.max_time_diff_s);
  key("note");
  AppendJsonString(&out, r.note);
  out.append("}");
  return out;
}

}  // namespace marrt::eval
