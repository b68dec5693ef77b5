// Feature Extractor (FeEx, thesis 4.3.1 / 5.3.1): corners bucketed on a grid so that features
// spread over the whole image instead of piling up on the most textured object, which keeps the
// pose well conditioned. New features are only taken away from existing ones. Detection reads
// the frame's shared derivatives (FrameDerivatives, IGraC: computed once per frame by the
// Pre-processor for the KLT pyramid, ShaCal and this). Three detectors:
//   Shi-Tomasi — the minimum eigenvalue of the structure tensor built from those derivatives
//       (shi_tomasi.h: cv::goodFeaturesToTrack's contract without its own Sobel pass): the
//       corners KLT tracks best, the slowest (O(w·h) eigenvalues plus a sort of every candidate);
//   FAST — the segment test on a 16-pixel circle (cv::FAST with non-maximum suppression),
//       ranked by its score: a few times cheaper; its threshold halves (down to a floor) when a
//       low-contrast frame yields too few corners;
//   ORB — FAST on an image pyramid ranked by the Harris score (cv::ORB), corners that also carry
//       rotation-invariant binary descriptors (for relocalisation and a second camera).
// Complexity: O(w·h) for the detector plus O(n log n) to rank n candidates and O(n) to space them.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "server/core/preprocess/gradient_calculator.h"

namespace marrt {

enum class FeatureDetector { kShiTomasi, kFast, kOrb };
const char* FeatureDetectorName(FeatureDetector detector);

struct FeatureExtractorOptions {
  FeatureDetector detector = FeatureDetector::kShiTomasi;
  // Features wanted in the image, counting those already tracked.
  int max_features = 500;
  // Minimum distance between two features, pixels.
  double min_distance_px = 12.0;
  // Shi-Tomasi quality relative to the strongest corner, and its window (block_size in [3, 11]).
  double quality_level = 0.005;
  int block_size = 5;
  // FAST (and ORB's FAST) intensity threshold, grey levels; lowered down to min_fast_threshold
  // while fewer than max_features candidates come out.
  int fast_threshold = 20;
  int min_fast_threshold = 5;
  // ORB pyramid.
  int orb_levels = 4;
  double orb_scale_factor = 1.2;
  // Grid used to spread features; each cell gets an equal share.
  int grid_cols = 8;
  int grid_rows = 6;
  absl::Status Check() const;
};

class FeatureExtractor {
 public:
  explicit FeatureExtractor(const FeatureExtractorOptions& options) : options_(options) {}

  // Returns new corners for the frame `frame.gray` whose shared derivatives `frame` are, at least
  // min_distance_px away from `existing` and from each other, so that existing + new <=
  // max_features and every grid cell is topped up to its share. Shi-Tomasi reads frame.dxdy;
  // FAST and ORB read frame.gray.
  std::vector<cv::Point2f> Detect(const FrameDerivatives& frame, const std::vector<cv::Point2f>& existing) const;

  // Stand-alone: takes the derivatives of `gray` (CV_8UC1; FrameDerivativesOptions' defaults)
  // first.
  std::vector<cv::Point2f> Detect(const cv::Mat& gray, const std::vector<cv::Point2f>& existing) const;

  // Corner candidates where `mask` (CV_8UC1 of the frame's size) is set, strongest first and
  // min_distance_px apart; Shi-Tomasi: at most min(4 · max_features, 20000) of them (what
  // cv::goodFeaturesToTrack's maxCorners did here before).
  std::vector<cv::Point2f> Candidates(const FrameDerivatives& frame, const cv::Mat& mask) const;

  const FeatureExtractorOptions& options() const { return options_; }

 private:
  FeatureExtractorOptions options_;
};

}  // namespace marrt
