// Video Deinterlacer (ViDein, thesis 4.2.2 / 5.2.2): interlace-to-progressive conversion of one
// interlaced frame whose two fields were captured at different instants. The first field in
// time (the top field when top-field-first) is the "current" field and is always kept; the other
// field's lines are rebuilt by one of four methods:
//   weave            keep the other field as is (exact for a static scene, combs on motion);
//   bob              line doubling: each missing line repeats the current-field line before it;
//   linear blend     vertical [1 2 1]/4 low-pass over the woven frame (no combs, half the detail);
//   motion adaptive  per pixel, weave where the other field agrees with the current one, else
//                    interpolate (mean of the current-field lines above and below). "Agrees"
//                    means the other-field value lies within [min(a,b) − t, max(a,b) + t] of its
//                    vertical neighbours a, b in the current field; outside it the two fields
//                    disagree (motion, or a comb) and the pixel is interpolated.
// Complexity: t = k_ViDein · ih / alg with alg = 1 for all four (each is O(w·h) with a small
// constant per pixel; the per-row cost k_ViDein grows with the width).
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

enum class DeinterlaceMethod { kWeave, kBob, kLinearBlend, kMotionAdaptive };
enum class FieldOrder { kTopFieldFirst, kBottomFieldFirst };

const char* DeinterlaceMethodName(DeinterlaceMethod method);

struct DeinterlacerOptions {
  DeinterlaceMethod method = DeinterlaceMethod::kMotionAdaptive;
  FieldOrder field_order = FieldOrder::kTopFieldFirst;
  // Motion adaptive only: grey levels by which the other field may leave the range of its
  // current-field neighbours before the pixel counts as moving. 0..255.
  int motion_threshold = 12;
  absl::Status Check() const;
};

struct DeinterlaceReport {
  DeinterlaceMethod method = DeinterlaceMethod::kWeave;
  // Fraction of the other field's pixels that were interpolated (1 for bob/blend, 0 for weave).
  double interpolated_fraction = 0.0;
  int64_t micros = 0;
};

struct DeinterlaceResult {
  cv::Mat image;  // same size and type as the input
  DeinterlaceReport report;
};

// `interlaced`: CV_8UC1 or CV_8UC3, at least 2 rows. InvalidField("image", ...) otherwise.
absl::StatusOr<DeinterlaceResult> Deinterlace(const cv::Mat& interlaced, const DeinterlacerOptions& options);

// Builds an interlaced frame: the first field's lines from `first`, the other field's lines from
// `second` (same size and type). Used to simulate an interlaced camera and by tests.
absl::StatusOr<cv::Mat> WeaveFields(const cv::Mat& first, const cv::Mat& second, FieldOrder order);

}  // namespace marrt
