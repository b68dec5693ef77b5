#include "server/core/pipeline/depth_mapper.h"

#include <algorithm>
#include <cmath>

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/core/util/field_error.h"
#include "server/core/util/median.h"
#include "server/core/util/thread_priority.h"
#include "server/core/util/timing.h"

namespace marrt {

double MedianDepth(const Rigid3d& cam_from_world, const std::vector<Eigen::Vector3d>& points_world) {
  std::vector<double> depths;
  depths.reserve(points_world.size());
  for (const Eigen::Vector3d& x : points_world) {
    const double z = (cam_from_world * x).z();
    if (z > 0.0) depths.push_back(z);
  }
  return Median(std::move(depths));
}

absl::Status DepthMapperOptions::Check() const {
  if (absl::Status s = estimator.Check(); !s.ok()) return PrefixField(s, "estimator");
  if (!(target_disparity_px > 0.0)) return InvalidField("target_disparity_px", "must be > 0");
  if (!(min_disparity_px >= 0.0) || min_disparity_px > target_disparity_px) {
    return InvalidField("min_disparity_px", "must be in [0, target_disparity_px]");
  }
  if (history_frames < 1) return InvalidField("history_frames", "must be >= 1");
  if (every_n_keyframes < 1) return InvalidField("every_n_keyframes", "must be >= 1");
  if (collect_after_frames < 1) return InvalidField("collect_after_frames", "must be >= 1");
  if (!(max_map_disagreement > 0.0)) return InvalidField("max_map_disagreement", "must be > 0");
  if (min_check_points < 1) return InvalidField("min_check_points", "must be >= 1");
  if (thread_niceness < 0 || thread_niceness > 19) return InvalidField("thread_niceness", "must lie in [0, 19]");
  return absl::OkStatus();
}

DepthMapper::DepthMapper(const CameraIntrinsics& camera, const DepthMapperOptions& options)
    : camera_(camera), options_(options), estimator_(options.estimator) {
  const int w = options.estimator.working_width > 0 ? options.estimator.working_width : camera.width;
  working_focal_px_ = camera.fx * w / camera.width;
  thread_ = std::thread([this] { Run(); });
}

DepthMapper::~DepthMapper() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  thread_.join();
}

void DepthMapper::Run() {
  if (absl::Status st = LowerThisThreadPriority(options_.thread_niceness); !st.ok()) {
    LOG(WARNING) << "depth estimation runs at tracking's priority: " << st.message();
  }
  for (;;) {
    Job job;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(
          +[](DepthMapper* m) ABSL_EXCLUSIVE_LOCKS_REQUIRED(m->mu_) { return m->stop_ || m->job_.has_value(); }, this));
      if (stop_) return;
      job = std::move(*job_);
      job_.reset();
      busy_ = true;
    }
    const Stopwatch watch;
    absl::StatusOr<KeyframeDepth> depth =
        estimator_.Estimate(job.key_gray, job.other_gray, job.other_from_key, camera_);
    absl::StatusOr<DepthKeyframe> result = absl::UnknownError("unset");
    if (!depth.ok()) {
      result = depth.status();
    } else if (absl::Status agree = CheckAgainstMap(*depth, job.points_key); !agree.ok()) {
      result = agree;
    } else {
      DepthKeyframe key;
      key.depth = std::move(*depth);
      key.cam_from_world = job.key_cam_from_world;
      key.frame = job.frame;
      key.micros = watch.ElapsedMicros();
      key.note = job.note;
      result = std::move(key);
    }
    absl::MutexLock lock(&mu_);
    result_ = std::move(result);
    busy_ = false;
  }
}

std::optional<DepthMapper::Job> DepthMapper::PickPair(const cv::Mat& gray, const Rigid3d& cam_from_world,
                                                      double median_depth, std::string* note) const {
  const Rigid3d world_from_key = cam_from_world.Inverse();
  int best = -1;
  double best_gap = 0.0, best_disparity = 0.0;
  for (size_t i = 0; i < history_.size(); ++i) {
    const Rigid3d other_from_key = history_[i].cam_from_world * world_from_key;
    const Eigen::Vector3d centre = -(other_from_key.rotation.conjugate() * other_from_key.translation);
    const double baseline = centre.norm();
    if (!(baseline > 0.0) || centre.head<2>().norm() < options_.estimator.min_lateral_fraction * baseline) continue;
    const double disparity = working_focal_px_ * centre.head<2>().norm() / median_depth;
    if (disparity < options_.min_disparity_px) continue;
    const double gap = std::abs(std::log(disparity / options_.target_disparity_px));
    if (best < 0 || gap < best_gap) {
      best = static_cast<int>(i);
      best_gap = gap;
      best_disparity = disparity;
    }
  }
  if (best < 0) {
    *note = absl::StrFormat(
        "no depth for this keyframe: none of the last %zu frames moved across the view enough for %.1f px of "
        "disparity",
        history_.size(), options_.min_disparity_px);
    return std::nullopt;
  }
  Job job;
  job.key_gray = gray;
  job.other_gray = history_[best].gray;
  job.key_cam_from_world = cam_from_world;
  job.other_from_key = history_[best].cam_from_world * world_from_key;
  job.frame = frames_;
  job.note = absl::StrFormat("depth from this keyframe and the frame %zu frames earlier (%.1f px expected disparity)",
                             history_.size() - best, best_disparity);
  return job;
}

absl::Status DepthMapper::CheckAgainstMap(const KeyframeDepth& depth,
                                          const std::vector<Eigen::Vector3d>& points_key) const {
  std::vector<double> differences;
  for (const Eigen::Vector3d& p : points_key) {
    if (!(p.z() > 0.0)) continue;
    const Eigen::Vector2d px = depth.intrinsics.ProjectNormalized(p.head<2>() / p.z());
    const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
    if (u < 0 || v < 0 || u >= depth.depth.cols || v >= depth.depth.rows) continue;
    const float z = depth.depth.at<float>(v, u);
    if (z > 0.0f) differences.push_back(std::abs(z - p.z()) / p.z());
  }
  const size_t checked = differences.size();
  if (static_cast<int>(checked) < options_.min_check_points) return absl::OkStatus();  // nothing to judge by
  const double median = Median(std::move(differences));
  if (median > options_.max_map_disagreement) {
    return absl::FailedPreconditionError(
        absl::StrFormat("its depths disagree with %zu map points by %.1f %% (median; %.1f %% allowed)", checked,
                        100.0 * median, 100.0 * options_.max_map_disagreement));
  }
  return absl::OkStatus();
}

int64_t DepthMapper::Collect(std::string* note) {
  const Stopwatch watch;
  absl::StatusOr<DepthKeyframe> result = absl::UnknownError("no result");
  {
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(
        +[](DepthMapper* m) ABSL_EXCLUSIVE_LOCKS_REQUIRED(m->mu_) {
          return !m->busy_ && !m->job_.has_value() && m->result_.has_value();
        },
        this));
    result = std::move(*result_);
    result_.reset();
  }
  collect_at_.reset();
  if (result.ok()) {
    if (collect_scale_ != 1.0) {
      result->depth.depth *= collect_scale_;
      result->depth.points *= collect_scale_;
      result->depth.baseline *= collect_scale_;
      result->cam_from_world.translation *= collect_scale_;
    }
    latest_ = std::make_shared<const DepthKeyframe>(std::move(*result));
    ++jobs_done_;
  } else {
    *note = absl::StrCat("a keyframe's depth map was dropped: ", result.status().message());
  }
  collect_scale_ = 1.0;
  return watch.ElapsedMicros();
}

int64_t DepthMapper::AddFrame(const cv::Mat& gray, const Rigid3d& cam_from_world,
                              const std::vector<Eigen::Vector3d>& points_world, bool keyframe, std::string* note) {
  ++frames_;
  int64_t waited_us = 0;
  if (collect_at_ && frames_ >= *collect_at_) waited_us = Collect(note);
  const double median_depth = keyframe ? MedianDepth(cam_from_world, points_world) : 0.0;
  if (keyframe) {
    ++keyframes_;
    if (collect_at_) {
      *note = "no depth for this keyframe: the previous keyframe's depth is still being computed";
    } else if ((keyframes_ - 1) % options_.every_n_keyframes == 0) {
      if (!(median_depth > 0.0)) {
        *note = "no depth for this keyframe: the scene depth is unknown";
      } else if (std::optional<Job> job = PickPair(gray.clone(), cam_from_world, median_depth, note)) {
        *note = job->note;
        for (const Eigen::Vector3d& x : points_world) job->points_key.push_back(cam_from_world * x);
        // A rescale before collection multiplies the result and its pose (collect_scale_).
        absl::MutexLock lock(&mu_);
        job_ = std::move(*job);
        collect_at_ = frames_ + static_cast<uint64_t>(options_.collect_after_frames);
      }
    }
  }
  history_.push_back({gray.clone(), cam_from_world});
  while (static_cast<int>(history_.size()) > options_.history_frames) history_.pop_front();
  return waited_us;
}

void DepthMapper::Clear() {
  std::string ignored;
  if (collect_at_) Collect(&ignored);  // let the job in flight finish; its result is dropped below
  history_.clear();
  latest_.reset();
}

void DepthMapper::Rescale(double factor) {
  for (Candidate& c : history_) c.cam_from_world.translation *= factor;
  if (latest_) {
    auto scaled = std::make_shared<DepthKeyframe>(*latest_);
    scaled->depth.depth = latest_->depth.depth * factor;
    scaled->depth.points = latest_->depth.points * factor;
    scaled->depth.baseline *= factor;
    scaled->cam_from_world.translation *= factor;
    latest_ = std::move(scaled);
  }
  if (collect_at_) collect_scale_ *= factor;
}

}  // namespace marrt
