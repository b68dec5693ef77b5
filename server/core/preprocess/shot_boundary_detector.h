// Shot Boundary Detector (ShoBouD, thesis 4.2.9 / 5.2.9): tells an ordinary frame from the first
// frame of a new shot (a cut), so tracking relocalises or starts a new map instead of matching
// across unrelated views. Two cues between consecutive frames:
//   the normalised (zero-mean) cross-correlation of 32x24 area-averaged thumbnails
//   [NISTÉR 2001], which camera motion within a shot keeps high at that scale (a pan of ~6 px a
//   frame at 320x240 still gives NCC > 0.45 on the rendered scenes, a new scene < 0.15), and
//   the Bhattacharyya distance of the full frames' 64-bin grey histograms (on the full frame, not
//   the thumbnail, so bin sampling noise stays far below a scene change: < 0.03 within the
//   rendered shots and vtest.avi, 0.11 across a join of two rendered rooms).
// A cut needs both: NCC below max_ncc and histogram distance above min_histogram_distance.
// Stateful: it keeps the previous frame's thumbnail and histogram.
// Complexity: t = k_ShoBouD + k·P: the cues themselves cost a constant (fixed thumbnail size and
// bin count); building the thumbnail and the histogram is one O(P) pass each.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

struct ShotBoundaryDetectorOptions {
  // Thumbnail the cues are computed on; each side in [8, 512].
  int thumbnail_width = 32;
  int thumbnail_height = 24;
  int histogram_bins = 64;  // [8, 256]
  // A cut needs NCC < max_ncc ([-1, 1]) and Bhattacharyya distance > min_histogram_distance ([0, 1]).
  double max_ncc = 0.3;
  double min_histogram_distance = 0.06;
  absl::Status Check() const;
};

struct ShotBoundaryReport {
  bool first_frame = false;  // no previous frame: not a cut, the cues are 1 and 0
  bool cut = false;
  double ncc = 1.0;                 // [-1, 1]
  double histogram_distance = 0.0;  // Bhattacharyya, [0, 1]
  int64_t micros = 0;
};

class ShotBoundaryDetector {
 public:
  // CHECK-fails on options that do not pass Check().
  explicit ShotBoundaryDetector(const ShotBoundaryDetectorOptions& options);

  // `gray`: non-empty CV_8UC1 (InvalidField("image", ...) otherwise; the state is unchanged).
  absl::StatusOr<ShotBoundaryReport> Process(const cv::Mat& gray);
  void Reset();

  const ShotBoundaryDetectorOptions& options() const { return options_; }

 private:
  ShotBoundaryDetectorOptions options_;
  cv::Mat previous_thumbnail_;  // CV_32F
  cv::Mat previous_histogram_;  // CV_32F, normalised to sum 1
};

// Zero-mean normalised cross-correlation of two same-size CV_32F images; 1 when both are flat
// (no evidence of change), 0 when only one is.
double NormalisedCrossCorrelation(const cv::Mat& a, const cv::Mat& b);

}  // namespace marrt
