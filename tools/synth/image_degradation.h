// Sensor effects applied to a rendered frame: optical blur (Gaussian, sigma in pixels), then
// additive Gaussian read noise (sigma in grey levels, per channel, seeded with SplitMix64 so a
// (seed, frame) pair always gives the same noise). Both are computed in float and rounded once.
// O(W H) for the noise, O(W H sigma) for the blur.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

namespace marrt::synth {

// `bgr` CV_8UC3; returns CV_8UC3 (a copy of `bgr` when both sigmas are 0).
cv::Mat DegradeImage(const cv::Mat& bgr, double blur_sigma_px, double noise_sigma, uint64_t noise_seed);

}  // namespace marrt::synth
