#include "tools/synth/camera_shutter.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt::synth {

absl::Status ShutterOptions::Check() const {
  if (!(exposure >= 0.0 && exposure <= 1.0)) {
    return InvalidField("shutter_exposure", absl::StrCat("must lie in [0, 1] (of the frame interval), got ", exposure));
  }
  if (!(readout >= 0.0 && readout <= 1.0)) {
    return InvalidField("shutter_readout", absl::StrCat("must lie in [0, 1] (of the frame interval), got ", readout));
  }
  if (samples < 3 || samples > 31 || samples % 2 == 0) {
    return InvalidField("shutter_samples", absl::StrCat("must be odd, in [3, 31], got ", samples));
  }
  return absl::OkStatus();
}

ShutterPlan PlanShutter(const ShutterOptions& options, int rows) {
  ShutterPlan plan;
  const int n = options.samples;
  const double half_span = 0.5 * (options.readout + options.exposure);
  const double spacing = 2.0 * half_span / (n - 1);
  for (int m = 0; m < n; ++m) plan.offsets.push_back(-half_span + m * spacing);
  const double window = std::max(options.exposure, spacing);
  plan.weights = cv::Mat::zeros(rows, n, CV_32F);
  for (int r = 0; r < rows; ++r) {
    const double row_time = options.readout * (rows > 1 ? static_cast<double>(r) / (rows - 1) - 0.5 : 0.0);
    const double lo = row_time - 0.5 * window, hi = row_time + 0.5 * window;
    double sum = 0.0;
    for (int m = 0; m < n; ++m) {
      // Each render stands for the slice of time around it; the row takes the part its window covers.
      const double a = plan.offsets[m] - 0.5 * spacing, b = plan.offsets[m] + 0.5 * spacing;
      const double w = std::max(0.0, std::min(hi, b) - std::max(lo, a));
      plan.weights.at<float>(r, m) = static_cast<float>(w);
      sum += w;
    }
    for (int m = 0; m < n; ++m) plan.weights.at<float>(r, m) = static_cast<float>(plan.weights.at<float>(r, m) / sum);
  }
  return plan;
}

cv::Mat ComposeShutter(const std::vector<cv::Mat>& renders, const ShutterPlan& plan) {
  const cv::Size size = renders.front().size();
  cv::Mat sum = cv::Mat::zeros(size, CV_32FC3);
  for (size_t m = 0; m < renders.size(); ++m) {
    for (int r = 0; r < size.height; ++r) {
      const float w = plan.weights.at<float>(r, static_cast<int>(m));
      if (w <= 0.0f) continue;
      const cv::Vec3b* src = renders[m].ptr<cv::Vec3b>(r);
      cv::Vec3f* dst = sum.ptr<cv::Vec3f>(r);
      for (int c = 0; c < size.width; ++c) dst[c] += w * cv::Vec3f(src[c][0], src[c][1], src[c][2]);
    }
  }
  cv::Mat out;
  sum.convertTo(out, CV_8UC3);
  return out;
}

}  // namespace marrt::synth
