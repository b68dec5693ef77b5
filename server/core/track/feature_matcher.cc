#include "server/core/track/feature_matcher.h"
#include "server/core/util/field_error.h"

#include <cmath>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace marrt {
namespace {

// Zero-mean normalised cross-correlation of the size×size patches (bilinear) centred on a in
// `ia` and on b in `ib`; 0 for a flat patch.
double Zncc(const cv::Mat& ia, cv::Point2f a, const cv::Mat& ib, cv::Point2f b, int size) {
  cv::Mat pa, pb;
  cv::getRectSubPix(ia, cv::Size(size, size), a, pa, CV_32F);
  cv::getRectSubPix(ib, cv::Size(size, size), b, pb, CV_32F);
  const double n = static_cast<double>(size) * size;
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  for (int y = 0; y < size; ++y) {
    const float* ra = pa.ptr<float>(y);
    const float* rb = pb.ptr<float>(y);
    for (int x = 0; x < size; ++x) {
      sa += ra[x];
      sb += rb[x];
      saa += ra[x] * ra[x];
      sbb += rb[x] * rb[x];
      sab += ra[x] * rb[x];
    }
  }
  const double va = saa - sa * sa / n, vb = sbb - sb * sb / n;
  if (!(va > 1e-6 && vb > 1e-6)) return 0.0;
  return (sab - sa * sb / n) / std::sqrt(va * vb);
}

}  // namespace

absl::Status FeatureMatcherOptions::Check() const {
  if (window_px < 5 || window_px > 101 || window_px % 2 == 0) {
    return InvalidField("tracker.klt_window_px", "must be odd and in [5, 101]");
  }
  if (levels < 0 || levels > 8) return InvalidField("tracker.klt_levels", "must lie in [0, 8]");
  if (max_iterations < 1) return InvalidField("klt", "max_iterations must be at least 1");
  if (!(epsilon > 0.0)) return InvalidField("klt", "epsilon must be positive");
  if (!(max_forward_backward_px > 0.0)) return InvalidField("klt", "max_forward_backward_px must be positive");
  if (!(min_zncc >= -1.0 && min_zncc <= 1.0)) return InvalidField("klt.min_zncc", "must lie in [-1, 1]");
  if (zncc_patch_px < 3 || zncc_patch_px > 31 || zncc_patch_px % 2 == 0) {
    return InvalidField("klt.zncc_patch_px", "must be odd and in [3, 31]");
  }
  return absl::OkStatus();
}

ImagePyramid FeatureMatcher::BuildPyramid(const cv::Mat& gray) const {
  FrameDerivativesOptions options;
  options.margin_px = options_.window_px;
  absl::StatusOr<FrameDerivatives> frame = ComputeFrameDerivatives(gray, options);
  CHECK(frame.ok()) << frame.status();
  return BuildPyramid(*frame);
}

ImagePyramid FeatureMatcher::BuildPyramid(const FrameDerivatives& frame) const {
  CHECK(frame.gradient.op == GradientOperator::kScharr)
      << "KLT needs Scharr derivatives, got " << GradientOperatorName(frame.gradient.op);
  const cv::Mat& image = frame.smoothed;
  CHECK(image.type() == CV_8UC1 && frame.dxdy.type() == CV_16SC2 && frame.dxdy.size() == image.size());
  const int w = options_.window_px;
  const cv::Size win(w, w);
  ImagePyramid pyr;
  pyr.size = image.size();
  // Level 0 as cv::buildOpticalFlowPyramid lays it out: the image inside a reflected border of
  // the window's width, the derivatives inside a zero one.
  cv::Mat padded;
  cv::copyMakeBorder(image, padded, w, w, w, w, cv::BORDER_REFLECT_101);
  pyr.levels.push_back(padded(cv::Rect(w, w, image.cols, image.rows)));
  cv::Size whole;
  cv::Point offset;
  frame.dxdy.locateROI(whole, offset);
  const bool margin_covers = frame.margin_px >= w && offset.x >= w && offset.y >= w &&
                             whole.width - offset.x - image.cols >= w && whole.height - offset.y - image.rows >= w;
  if (margin_covers) {
    pyr.levels.push_back(frame.dxdy);
  } else {
    cv::Mat derivatives;
    cv::copyMakeBorder(frame.dxdy, derivatives, w, w, w, w, cv::BORDER_CONSTANT | cv::BORDER_ISOLATED,
                       cv::Scalar::all(0));
    pyr.levels.push_back(derivatives(cv::Rect(w, w, image.cols, image.rows)));
  }
  // Levels 1..L: OpenCV's own builder from the half-size image down, with the same stop rule
  // (a level no larger than the window is not made).
  const cv::Size half((image.cols + 1) / 2, (image.rows + 1) / 2);
  if (options_.levels > 0 && half.width > w && half.height > w) {
    cv::Mat level1;
    cv::pyrDown(pyr.levels[0], level1, half);
    std::vector<cv::Mat> coarser;
    cv::buildOpticalFlowPyramid(level1, coarser, win, options_.levels - 1, /*withDerivatives=*/true);
    pyr.levels.insert(pyr.levels.end(), coarser.begin(), coarser.end());
  }
  return pyr;
}

void FeatureMatcher::Track(const ImagePyramid& prev, const ImagePyramid& cur,
                           const std::vector<cv::Point2f>& prev_points, std::vector<cv::Point2f>* cur_points,
                           std::vector<unsigned char>* ok) const {
  cur_points->clear();
  ok->assign(prev_points.size(), 0);
  if (prev_points.empty() || prev.empty() || cur.empty()) return;

  const cv::Size win(options_.window_px, options_.window_px);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options_.max_iterations,
                              options_.epsilon);
  std::vector<unsigned char> fwd_ok, bwd_ok;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(prev.levels, cur.levels, prev_points, *cur_points, fwd_ok, err, win, options_.levels, term);

  std::vector<cv::Point2f> back = prev_points;
  // The backward pass starts at the feature's own position (OPTFLOW_USE_INITIAL_FLOW): it checks
  // that the match leads back there, it does not search, so the full-resolution level suffices.
  cv::calcOpticalFlowPyrLK(cur.levels, prev.levels, *cur_points, back, bwd_ok, err, win, /*maxLevel=*/0, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);

  const double max_fb2 = options_.max_forward_backward_px * options_.max_forward_backward_px;
  const float w = static_cast<float>(cur.size.width), h = static_cast<float>(cur.size.height);
  for (size_t i = 0; i < prev_points.size(); ++i) {
    const cv::Point2f& p = (*cur_points)[i];
    const cv::Point2f d = back[i] - prev_points[i];
    const bool inside = p.x >= 0.f && p.y >= 0.f && p.x <= w - 1.f && p.y <= h - 1.f;
    (*ok)[i] = fwd_ok[i] && bwd_ok[i] && inside && (d.x * d.x + d.y * d.y) <= max_fb2;
    if ((*ok)[i] && options_.min_zncc > -1.0) {
      (*ok)[i] = Zncc(prev.levels[0], prev_points[i], cur.levels[0], p, options_.zncc_patch_px) >= options_.min_zncc;
    }
  }
}

}  // namespace marrt
