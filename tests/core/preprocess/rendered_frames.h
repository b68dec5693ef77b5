// Grey frames of the project's synthetic renderer (tools/synth/synthetic_sequence.h) for the
// Pre-processor tests: small (320x240 by default) so each test renders in well under a second.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tools/synth/synthetic_sequence.h"

namespace marrt::preprocess_test {

struct RenderRequest {
  std::string scenario = "handheld";
  int frames = 30;  // the path's length (orbit/forward/rotation span it: fewer frames, more motion)
  uint64_t seed = 1;
  int width = 320, height = 240;
  double noise_sigma = 0.0;
};

// Frames [first, first + count) of the sequence as GRAY8; fails the test on a render error.
inline std::vector<cv::Mat> RenderGray(const RenderRequest& request, int first, int count) {
  synth::SynthOptions options;
  options.scenario = request.scenario;
  options.frames = request.frames;
  options.seed = request.seed;
  options.width = request.width;
  options.height = request.height;
  options.noise_sigma = request.noise_sigma;
  std::vector<cv::Mat> out;
  auto sequence = synth::SyntheticSequence::Create(options);
  EXPECT_TRUE(sequence.ok()) << sequence.status();
  if (!sequence.ok()) return out;
  for (int i = first; i < first + count; ++i) {
    auto frame = (*sequence)->Render(i);
    EXPECT_TRUE(frame.ok()) << frame.status();
    if (!frame.ok()) return out;
    cv::Mat gray;
    cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
    out.push_back(gray);
  }
  return out;
}

inline double Psnr(const cv::Mat& a, const cv::Mat& b) {
  const double mse = cv::norm(a, b, cv::NORM_L2SQR) / static_cast<double>(a.total() * a.channels());
  return mse == 0.0 ? 1e9 : 10.0 * std::log10(255.0 * 255.0 / mse);
}

}  // namespace marrt::preprocess_test
