// Feature Extractor (FeEx, thesis 4.3.1 / 5.3.1): Shi-Tomasi corners bucketed on a grid so that
// features spread over the whole image instead of piling up on the most textured object, which
// keeps the pose well conditioned. New features are only taken away from existing ones.
// Complexity: O(w·h) for the corner response plus O(n log n) to rank n candidates.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"

namespace marrt {

struct FeatureExtractorOptions {
  // Features wanted in the image, counting those already tracked.
  int max_features = 500;
  // Minimum distance between two features, pixels.
  double min_distance_px = 12.0;
  // Shi-Tomasi quality relative to the strongest corner.
  double quality_level = 0.005;
  int block_size = 5;
  // Grid used to spread features; each cell gets an equal share.
  int grid_cols = 8;
  int grid_rows = 6;
  absl::Status Check() const;
};

class FeatureExtractor {
 public:
  explicit FeatureExtractor(const FeatureExtractorOptions& options) : options_(options) {}

  // Returns new corners for `gray`, at least min_distance_px away from `existing`, so that
  // existing + new <= max_features and every grid cell is topped up to its share.
  std::vector<cv::Point2f> Detect(const cv::Mat& gray, const std::vector<cv::Point2f>& existing) const;

  const FeatureExtractorOptions& options() const { return options_; }

 private:
  FeatureExtractorOptions options_;
};

}  // namespace marrt
