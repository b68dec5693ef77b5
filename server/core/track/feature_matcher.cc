#include "server/core/track/feature_matcher.h"
#include "server/core/util/field_error.h"

#include <opencv2/video/tracking.hpp>

namespace marrt {

absl::Status FeatureMatcherOptions::Check() const {
  if (window_px < 5 || window_px > 101 || window_px % 2 == 0) {
    return InvalidField("tracker.klt_window_px", "must be odd and in [5, 101]");
  }
  if (levels < 0 || levels > 8) return InvalidField("tracker.klt_levels", "must lie in [0, 8]");
  if (max_iterations < 1) return InvalidField("klt", "max_iterations must be at least 1");
  if (!(epsilon > 0.0)) return InvalidField("klt", "epsilon must be positive");
  if (!(max_forward_backward_px > 0.0)) return InvalidField("klt", "max_forward_backward_px must be positive");
  return absl::OkStatus();
}

ImagePyramid FeatureMatcher::BuildPyramid(const cv::Mat& gray) const {
  ImagePyramid pyr;
  cv::buildOpticalFlowPyramid(gray, pyr.levels, cv::Size(options_.window_px, options_.window_px), options_.levels,
                              /*withDerivatives=*/true);
  pyr.size = gray.size();
  return pyr;
}

void FeatureMatcher::Track(const ImagePyramid& prev, const ImagePyramid& cur, const std::vector<cv::Point2f>& prev_points,
                           std::vector<cv::Point2f>* cur_points, std::vector<unsigned char>* ok) const {
  cur_points->clear();
  ok->assign(prev_points.size(), 0);
  if (prev_points.empty() || prev.empty() || cur.empty()) return;

  const cv::Size win(options_.window_px, options_.window_px);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options_.max_iterations, options_.epsilon);
  std::vector<unsigned char> fwd_ok, bwd_ok;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(prev.levels, cur.levels, prev_points, *cur_points, fwd_ok, err, win, options_.levels, term);

  std::vector<cv::Point2f> back = prev_points;
  cv::calcOpticalFlowPyrLK(cur.levels, prev.levels, *cur_points, back, bwd_ok, err, win, options_.levels, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);

  const double max_fb2 = options_.max_forward_backward_px * options_.max_forward_backward_px;
  const float w = static_cast<float>(cur.size.width), h = static_cast<float>(cur.size.height);
  for (size_t i = 0; i < prev_points.size(); ++i) {
    const cv::Point2f& p = (*cur_points)[i];
    const cv::Point2f d = back[i] - prev_points[i];
    const bool inside = p.x >= 0.f && p.y >= 0.f && p.x <= w - 1.f && p.y <= h - 1.f;
    (*ok)[i] = fwd_ok[i] && bwd_ok[i] && inside && (d.x * d.x + d.y * d.y) <= max_fb2;
  }
}

}  // namespace marrt
