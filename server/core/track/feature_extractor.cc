#include "server/core/track/feature_extractor.h"

#include <algorithm>
#include <cmath>

#include <glog/logging.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "server/core/track/shi_tomasi.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

std::vector<cv::Point2f> StrongestFirst(std::vector<cv::KeyPoint> keypoints, const cv::Mat& mask) {
  std::stable_sort(keypoints.begin(), keypoints.end(),
                   [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; });
  std::vector<cv::Point2f> points;
  points.reserve(keypoints.size());
  for (const cv::KeyPoint& k : keypoints) {
    const int x = std::clamp(static_cast<int>(std::lround(k.pt.x)), 0, mask.cols - 1);
    const int y = std::clamp(static_cast<int>(std::lround(k.pt.y)), 0, mask.rows - 1);
    if (mask.at<uchar>(y, x)) points.push_back(k.pt);
  }
  return points;
}

// Keeps, strongest first, the points at least `min_distance` from every point kept before (a
// hash grid of min_distance cells: each point looks at its 3×3 neighbourhood of cells).
std::vector<cv::Point2f> SpacedOut(const std::vector<cv::Point2f>& points, double min_distance, cv::Size size) {
  const float cell = static_cast<float>(std::max(1.0, min_distance));
  const int cols = static_cast<int>(std::ceil(size.width / cell)) + 1;
  const int rows = static_cast<int>(std::ceil(size.height / cell)) + 1;
  std::vector<std::vector<cv::Point2f>> grid(static_cast<size_t>(cols) * rows);
  const float d2 = static_cast<float>(min_distance * min_distance);
  std::vector<cv::Point2f> kept;
  for (const cv::Point2f& p : points) {
    const int cx = std::clamp(static_cast<int>(p.x / cell), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(p.y / cell), 0, rows - 1);
    bool near = false;
    for (int y = std::max(0, cy - 1); y <= std::min(rows - 1, cy + 1) && !near; ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(cols - 1, cx + 1) && !near; ++x) {
        for (const cv::Point2f& q : grid[static_cast<size_t>(y) * cols + x]) {
          const cv::Point2f d = p - q;
          if (d.x * d.x + d.y * d.y < d2) {
            near = true;
            break;
          }
        }
      }
    }
    if (near) continue;
    grid[static_cast<size_t>(cy) * cols + cx].push_back(p);
    kept.push_back(p);
  }
  return kept;
}

}  // namespace

const char* FeatureDetectorName(FeatureDetector detector) {
  switch (detector) {
    case FeatureDetector::kShiTomasi: return "shi-tomasi";
    case FeatureDetector::kFast: return "fast";
    case FeatureDetector::kOrb: return "orb";
  }
  return "?";
}

absl::Status FeatureExtractorOptions::Check() const {
  if (max_features < 8) return InvalidField("tracker.max_features", "must be at least 8");
  if (max_features > 10000) return InvalidField("tracker.max_features", "must be at most 10000");
  if (!(min_distance_px >= 1.0 && min_distance_px <= 200.0)) {
    return InvalidField("tracker.min_feature_distance_px", "must lie in [1, 200]");
  }
  if (!(quality_level > 0.0 && quality_level < 1.0))
    return InvalidField("features.quality_level", "must lie in (0, 1)");
  // At most 11: the structure tensor is summed exactly in int32 (shi_tomasi.h).
  if (block_size < 3 || block_size > 11) return InvalidField("features.block_size", "must lie in [3, 11]");
  if (fast_threshold < 1 || fast_threshold > 254)
    return InvalidField("features.fast_threshold", "must lie in [1, 254]");
  if (min_fast_threshold < 1 || min_fast_threshold > fast_threshold) {
    return InvalidField("features.min_fast_threshold", "must lie in [1, fast_threshold]");
  }
  if (orb_levels < 1 || orb_levels > 8) return InvalidField("features.orb_levels", "must lie in [1, 8]");
  if (!(orb_scale_factor > 1.0 && orb_scale_factor <= 2.0)) {
    return InvalidField("features.orb_scale_factor", "must lie in (1, 2]");
  }
  if (grid_cols < 1 || grid_rows < 1) return InvalidField("features.grid", "must have at least 1x1 cells");
  return absl::OkStatus();
}

std::vector<cv::Point2f> FeatureExtractor::Candidates(const FrameDerivatives& frame, const cv::Mat& mask) const {
  const cv::Mat& gray = frame.gray;
  if (options_.detector == FeatureDetector::kShiTomasi) {
    std::vector<cv::Point2f> corners =
        SpacedOut(ShiTomasiCorners(frame.dxdy, options_.block_size, options_.quality_level, mask),
                  options_.min_distance_px, gray.size());
    const size_t wanted_candidates = static_cast<size_t>(std::min(4 * options_.max_features, 20000));
    if (corners.size() > wanted_candidates) corners.resize(wanted_candidates);
    return corners;
  }
  std::vector<cv::KeyPoint> keypoints;
  if (options_.detector == FeatureDetector::kFast) {
    // Lower the threshold on a low-contrast frame until enough corners come out.
    for (int threshold = options_.fast_threshold;; threshold = std::max(options_.min_fast_threshold, threshold / 2)) {
      keypoints.clear();
      cv::FAST(gray, keypoints, threshold, /*nonmaxSuppression=*/true);
      if (static_cast<int>(keypoints.size()) >= options_.max_features || threshold == options_.min_fast_threshold)
        break;
    }
  } else {
    // ORB shares its budget among the pyramid levels and keeps corners of one place at several
    // scales: ask for more than for FAST, and lower the threshold on a low-contrast frame too.
    for (int threshold = options_.fast_threshold;; threshold = std::max(options_.min_fast_threshold, threshold / 2)) {
      const cv::Ptr<cv::ORB> orb = cv::ORB::create(std::min(10 * options_.max_features, 20000),
                                                   static_cast<float>(options_.orb_scale_factor), options_.orb_levels,
                                                   /*edgeThreshold=*/15, /*firstLevel=*/0, /*WTA_K=*/2,
                                                   cv::ORB::HARRIS_SCORE, /*patchSize=*/31, threshold);
      keypoints.clear();
      orb->detect(gray, keypoints, mask);
      if (static_cast<int>(keypoints.size()) >= 2 * options_.max_features || threshold == options_.min_fast_threshold) {
        break;
      }
    }
  }
  return SpacedOut(StrongestFirst(std::move(keypoints), mask), options_.min_distance_px, gray.size());
}

std::vector<cv::Point2f> FeatureExtractor::Detect(const cv::Mat& gray, const std::vector<cv::Point2f>& existing) const {
  if (gray.empty() || static_cast<int>(existing.size()) >= options_.max_features) return {};
  absl::StatusOr<FrameDerivatives> frame = ComputeFrameDerivatives(gray, FrameDerivativesOptions{});
  CHECK(frame.ok()) << frame.status();
  return Detect(*frame, existing);
}

std::vector<cv::Point2f> FeatureExtractor::Detect(const FrameDerivatives& frame,
                                                  const std::vector<cv::Point2f>& existing) const {
  const cv::Mat& gray = frame.gray;
  const int wanted = options_.max_features - static_cast<int>(existing.size());
  if (wanted <= 0 || gray.empty()) return {};

  const int cols = options_.grid_cols, rows = options_.grid_rows;
  const int cells = cols * rows;
  const float cell_w = static_cast<float>(gray.cols) / cols, cell_h = static_cast<float>(gray.rows) / rows;
  auto cell_of = [&](const cv::Point2f& p) {
    const int cx = std::clamp(static_cast<int>(p.x / cell_w), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(p.y / cell_h), 0, rows - 1);
    return cy * cols + cx;
  };

  // Mask out the neighbourhood of existing features.
  cv::Mat mask(gray.size(), CV_8UC1, cv::Scalar(255));
  const int radius = static_cast<int>(options_.min_distance_px);
  std::vector<int> per_cell(cells, 0);
  for (const auto& p : existing) {
    cv::circle(mask, p, radius, cv::Scalar(0), cv::FILLED);
    ++per_cell[cell_of(p)];
  }
  const std::vector<cv::Point2f> candidates = Candidates(frame, mask);

  // Candidates come strongest first; each cell takes up to its share, then leftovers fill the rest.
  const int share = std::max(1, (options_.max_features + cells - 1) / cells);
  std::vector<cv::Point2f> out;
  std::vector<cv::Point2f> leftovers;
  out.reserve(wanted);
  for (const auto& p : candidates) {
    int& n = per_cell[cell_of(p)];
    if (n < share && static_cast<int>(out.size()) < wanted) {
      out.push_back(p);
      ++n;
    } else {
      leftovers.push_back(p);
    }
  }
  for (const auto& p : leftovers) {
    if (static_cast<int>(out.size()) >= wanted) break;
    out.push_back(p);
  }
  return out;
}

}  // namespace marrt
