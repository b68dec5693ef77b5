// What a real camera's shutter does to a frame, for rendered footage: each row is exposed for a
// while (motion blur along the motion) and the rows are read one after the other (rolling
// shutter, as in phone cameras). The scene is rendered at `samples` times spread over the
// interval the frame's rows see, and each row averages the renders its own exposure window
// covers (a box of max(exposure, sample spacing) centred on the row's time). The frame's time,
// and its ground-truth pose, is the middle row's mid-exposure. With neither effect a frame is one
// render. Complexity: O(samples · W · H) to compose, plus the renders.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"

namespace marrt::synth {

struct ShutterOptions {
  // Fractions of the frame interval, in [0, 1]: how long a row is exposed, and how long reading
  // all rows takes (top row first).
  double exposure = 0.0;
  double readout = 0.0;
  int samples = 9;  // renders a frame, odd (the middle one at the frame's time), 3..31

  bool active() const { return exposure > 0.0 || readout > 0.0; }
  absl::Status Check() const;  // InvalidField "shutter_exposure" / "shutter_readout" / "shutter_samples"
};

struct ShutterPlan {
  std::vector<double> offsets;  // render times, in frames from the frame's time, ascending
  cv::Mat weights;              // CV_32F, rows x offsets.size(): each row's weights sum to 1
};

ShutterPlan PlanShutter(const ShutterOptions& options, int rows);

// The frame from the renders (CV_8UC3, one per offset, the same size), each row weighted by the plan.
cv::Mat ComposeShutter(const std::vector<cv::Mat>& renders, const ShutterPlan& plan);

}  // namespace marrt::synth
