// Disparity Estimator (DiEst, thesis 4.2.8 / 5.2.8): how far the image content moved between
// two frames, as an indirect measure of the motion parallax the Scene Understander needs (two
// views from nearly the same centre put every point at infinity).
//   Whole-frame shift: the integer shift (dx, dy) minimising the mean absolute difference
//       MAD(dx, dy) = 1/|R| Σ_{(i,j) ∈ R} |I(i, j) − I'(i + dx, j + dy)|
//   over the overlap R of the two frames, searched coarse to fine on a pyramid (±r px per level
//   around the doubled estimate of the level above); I' is the later frame, so (dx, dy) is the
//   content's motion in pixels.
//   Feature displacement: the median length of the displacements of tracked features, once the
//   Tracker runs (robust to a minority of bad tracks).
//   Enough parallax to initialise: disparity ≥ min_parallax_px.
// Complexity: t = k_DiEst · P' with P' ≤ P the overlap's pixels, times (2r + 1)² candidates per
// level (the pyramid's levels add a geometric 4/3 at most).
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

struct DisparityEstimatorOptions {
  // Pyramid levels including the full frame, in [1, 8]; fewer are used when a level's shorter
  // side would drop below min_level_side_px.
  int pyramid_levels = 4;
  int min_level_side_px = 16;  // >= 8
  // Shift searched at each level around the estimate from the level above, pixels, in [1, 16].
  int search_radius_px = 4;
  // Shifts whose overlap is below this fraction of the frame are not considered; (0, 1].
  double min_overlap_fraction = 0.25;
  // Parallax enough to initialise: disparity (px) at or above it; >= 0.
  double min_parallax_px = 20.0;
  absl::Status Check() const;
};

struct ImageShift {
  cv::Point shift;   // content motion from the earlier to the later frame, pixels
  double mad = 0.0;  // residual mean absolute difference at `shift`, grey levels
  double overlap_fraction = 0.0;
  int levels_used = 0;
  int64_t micros = 0;

  double Magnitude() const;  // |shift|, pixels
};

// `earlier`, `later`: CV_8UC1 of the same size. InvalidField("earlier"/"later", ...) otherwise.
absl::StatusOr<ImageShift> EstimateImageShift(const cv::Mat& earlier, const cv::Mat& later,
                                              const DisparityEstimatorOptions& options);

// MAD over the overlap for one shift (the measure of the header comment); -1 when they do not
// overlap. Same image preconditions, CHECKed.
double MeanAbsoluteDifference(const cv::Mat& earlier, const cv::Mat& later, cv::Point shift);

struct FeatureDisplacement {
  double median_px = 0.0;
  int count = 0;
};

// Median of |later[i] − earlier[i]|. InvalidField("later", ...) when the sizes differ,
// InvalidField("earlier", ...) when empty.
absl::StatusOr<FeatureDisplacement> MedianFeatureDisplacement(const std::vector<cv::Point2f>& earlier,
                                                              const std::vector<cv::Point2f>& later);

struct ParallaxDecision {
  bool enough = false;
  double disparity_px = 0.0;
  double threshold_px = 0.0;
};

// enough = disparity_px >= options.min_parallax_px.
ParallaxDecision DecideParallax(double disparity_px, const DisparityEstimatorOptions& options);

}  // namespace marrt
