#include "tools/synth/image_degradation.h"

#include <opencv2/imgproc.hpp>

#include "tools/synth/splitmix64.h"

namespace marrt::synth {

cv::Mat DegradeImage(const cv::Mat& bgr, double blur_sigma_px, double noise_sigma, uint64_t noise_seed) {
  if (blur_sigma_px <= 0.0 && noise_sigma <= 0.0) return bgr.clone();
  cv::Mat f;
  bgr.convertTo(f, CV_32FC3);
  if (blur_sigma_px > 0.0) cv::GaussianBlur(f, f, cv::Size(0, 0), blur_sigma_px, blur_sigma_px, cv::BORDER_REFLECT_101);
  if (noise_sigma > 0.0) {
    SplitMix64 rng(noise_seed);
    for (int r = 0; r < f.rows; ++r) {
      float* row = f.ptr<float>(r);
      for (int i = 0; i < f.cols * 3; ++i) row[i] += static_cast<float>(noise_sigma * rng.Gaussian());
    }
  }
  cv::Mat out;
  f.convertTo(out, CV_8UC3);  // rounds to nearest and saturates
  return out;
}

}  // namespace marrt::synth
