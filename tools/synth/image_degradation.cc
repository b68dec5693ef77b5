#include "tools/synth/image_degradation.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "tools/synth/splitmix64.h"

namespace marrt::synth {

cv::Mat DegradeImage(const cv::Mat& bgr, double blur_sigma_px, double noise_sigma, uint64_t noise_seed, double gain) {
  if (blur_sigma_px <= 0.0 && noise_sigma <= 0.0 && gain == 1.0) return bgr.clone();
  cv::Mat f;
  bgr.convertTo(f, CV_32FC3, gain);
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

double ExposureGain(uint64_t seed, int index, double swing) {
  if (swing <= 0.0) return 1.0;
  constexpr int kKnotFrames = 12;
  const auto knot = [&](int64_t k) {
    SplitMix64 rng(MixSeed(MixSeed(seed, 0x65787030ull), static_cast<uint64_t>(k)));
    return rng.Uniform(-1.0, 1.0);
  };
  const int64_t k = index >= 0 ? index / kKnotFrames : (index - kKnotFrames + 1) / kKnotFrames;
  const double f = static_cast<double>(index - k * kKnotFrames) / kKnotFrames;
  const double ease = f * f * (3.0 - 2.0 * f);
  return std::exp(std::log1p(swing) * ((1.0 - ease) * knot(k) + ease * knot(k + 1)));
}

}  // namespace marrt::synth
