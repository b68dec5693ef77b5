#include "server/core/track/feature_extractor.h"
#include "server/core/util/field_error.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace marrt {

absl::Status FeatureExtractorOptions::Check() const {
  if (max_features < 8) return InvalidField("tracker.max_features", "must be at least 8");
  if (max_features > 10000) return InvalidField("tracker.max_features", "must be at most 10000");
  if (!(min_distance_px >= 1.0 && min_distance_px <= 200.0)) {
    return InvalidField("tracker.min_feature_distance_px", "must lie in [1, 200]");
  }
  if (!(quality_level > 0.0 && quality_level < 1.0)) return InvalidField("feature", "quality_level must lie in (0, 1)");
  if (block_size < 3) return InvalidField("feature", "block_size must be at least 3");
  if (grid_cols < 1 || grid_rows < 1) return InvalidField("feature", "grid must have at least 1x1 cells");
  return absl::OkStatus();
}

std::vector<cv::Point2f> FeatureExtractor::Detect(const cv::Mat& gray, const std::vector<cv::Point2f>& existing) const {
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

  std::vector<cv::Point2f> candidates;
  cv::goodFeaturesToTrack(gray, candidates, std::min(4 * options_.max_features, 20000), options_.quality_level,
                          options_.min_distance_px, mask, options_.block_size);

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
