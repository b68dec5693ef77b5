// Sensor effects applied to a rendered frame: optical blur (Gaussian, sigma in pixels), an
// exposure gain (auto-exposure swings), then additive Gaussian read noise (sigma in grey levels, per channel, seeded
// with SplitMix64 so a (seed, frame) pair always gives the same noise). Both are computed in float and rounded once.
// O(W H) for the noise, O(W H sigma) for the blur.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

namespace marrt::synth {

// `bgr` CV_8UC3; returns CV_8UC3 (a copy of `bgr` when both sigmas are 0 and the gain is 1).
// `gain` (an exposure change) multiplies the signal before the noise is added.
cv::Mat DegradeImage(const cv::Mat& bgr, double blur_sigma_px, double noise_sigma, uint64_t noise_seed,
                     double gain = 1.0);

// Auto-exposure: the gain of frame `index`, a smooth seeded drift between 1 / (1 + swing) and
// 1 + swing (log-uniform knots every 12 frames, smoothstep between them). 1 when swing is 0.
double ExposureGain(uint64_t seed, int index, double swing);

}  // namespace marrt::synth
