#include "server/core/preprocess/disparity_estimator.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/preprocess/input_checks.h"
#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"

namespace marrt {
namespace {

// The overlapping rectangles: earlier(a) is compared with later(b), b = a + shift.
bool Overlap(cv::Size size, cv::Point shift, cv::Rect* a, cv::Rect* b) {
  const int x0 = std::max(0, -shift.x), y0 = std::max(0, -shift.y);
  const int x1 = std::min(size.width, size.width - shift.x), y1 = std::min(size.height, size.height - shift.y);
  if (x1 <= x0 || y1 <= y0) return false;
  *a = cv::Rect(x0, y0, x1 - x0, y1 - y0);
  *b = *a + shift;
  return true;
}

struct Candidate {
  cv::Point shift;
  double mad = std::numeric_limits<double>::infinity();
  double overlap = 0.0;
};

Candidate SearchAround(const cv::Mat& earlier, const cv::Mat& later, cv::Point centre, int radius, double min_overlap) {
  Candidate best;
  const double area = static_cast<double>(earlier.total());
  for (int dy = -radius; dy <= radius; ++dy) {
    for (int dx = -radius; dx <= radius; ++dx) {
      const cv::Point s = centre + cv::Point(dx, dy);
      cv::Rect a, b;
      if (!Overlap(earlier.size(), s, &a, &b)) continue;
      const double overlap = a.area() / area;
      if (overlap < min_overlap) continue;
      const double mad = cv::norm(earlier(a), later(b), cv::NORM_L1) / a.area();
      // Ties go to the smaller shift, so a flat image reports no motion.
      const bool better =
          mad < best.mad - 1e-12 || (std::abs(mad - best.mad) <= 1e-12 && s.dot(s) < best.shift.dot(best.shift));
      if (better) best = Candidate{s, mad, overlap};
    }
  }
  return best;
}

}  // namespace

absl::Status DisparityEstimatorOptions::Check() const {
  if (pyramid_levels < 1 || pyramid_levels > 8) return InvalidField("pyramid_levels", "must be in [1, 8]");
  if (min_level_side_px < 8) return InvalidField("min_level_side_px", "must be >= 8");
  if (search_radius_px < 1 || search_radius_px > 16) return InvalidField("search_radius_px", "must be in [1, 16]");
  if (!(min_overlap_fraction > 0.0 && min_overlap_fraction <= 1.0)) {
    return InvalidField("min_overlap_fraction", "must be in (0, 1]");
  }
  if (!(min_parallax_px >= 0.0)) return InvalidField("min_parallax_px", "must be >= 0");
  return absl::OkStatus();
}

double ImageShift::Magnitude() const { return std::hypot(shift.x, shift.y); }

double MeanAbsoluteDifference(const cv::Mat& earlier, const cv::Mat& later, cv::Point shift) {
  CHECK(!earlier.empty() && earlier.type() == CV_8UC1 && later.size() == earlier.size() && later.type() == CV_8UC1);
  cv::Rect a, b;
  if (!Overlap(earlier.size(), shift, &a, &b)) return -1.0;
  return cv::norm(earlier(a), later(b), cv::NORM_L1) / a.area();
}

absl::StatusOr<ImageShift> EstimateImageShift(const cv::Mat& earlier, const cv::Mat& later,
                                              const DisparityEstimatorOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (absl::Status s = RequireGray8(earlier, "earlier"); !s.ok()) return s;
  if (later.size() != earlier.size() || later.type() != CV_8UC1) {
    return InvalidField("later", "must be CV_8UC1 of the size of earlier");
  }
  Stopwatch watch;
  std::vector<cv::Mat> pa{earlier}, pb{later};
  while (static_cast<int>(pa.size()) < options.pyramid_levels &&
         std::min(pa.back().cols, pa.back().rows) / 2 >= options.min_level_side_px) {
    cv::Mat a, b;
    cv::pyrDown(pa.back(), a);
    cv::pyrDown(pb.back(), b);
    pa.push_back(a);
    pb.push_back(b);
  }
  cv::Point centre(0, 0);
  Candidate best;
  for (int level = static_cast<int>(pa.size()) - 1; level >= 0; --level) {
    best = SearchAround(pa[level], pb[level], centre, options.search_radius_px, options.min_overlap_fraction);
    if (!std::isfinite(best.mad)) {
      // No admissible shift around the estimate (it ran off the frame): restart from zero here.
      best =
          SearchAround(pa[level], pb[level], cv::Point(0, 0), options.search_radius_px, options.min_overlap_fraction);
    }
    if (!std::isfinite(best.mad))
      best = Candidate{cv::Point(0, 0), MeanAbsoluteDifference(pa[level], pb[level], {}), 1.0};
    centre = best.shift * 2;
  }
  ImageShift out;
  out.shift = best.shift;
  out.mad = best.mad;
  out.overlap_fraction = best.overlap;
  out.levels_used = static_cast<int>(pa.size());
  out.micros = watch.ElapsedMicros();
  return out;
}

absl::StatusOr<FeatureDisplacement> MedianFeatureDisplacement(const std::vector<cv::Point2f>& earlier,
                                                              const std::vector<cv::Point2f>& later) {
  if (earlier.empty()) return InvalidField("earlier", "holds no points");
  if (later.size() != earlier.size()) {
    return InvalidField("later", absl::StrCat("holds ", later.size(), " points but earlier holds ", earlier.size()));
  }
  std::vector<double> d(earlier.size());
  for (size_t i = 0; i < earlier.size(); ++i) d[i] = cv::norm(later[i] - earlier[i]);
  const size_t mid = d.size() / 2;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(mid), d.end());
  double median = d[mid];
  if (d.size() % 2 == 0) {
    median = 0.5 * (median + *std::max_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(mid)));
  }
  return FeatureDisplacement{median, static_cast<int>(d.size())};
}

ParallaxDecision DecideParallax(double disparity_px, const DisparityEstimatorOptions& options) {
  return ParallaxDecision{disparity_px >= options.min_parallax_px, disparity_px, options.min_parallax_px};
}

}  // namespace marrt
