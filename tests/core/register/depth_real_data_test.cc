// DeEst's matcher on the Middlebury stereo pairs in ../shared/data/middlebury_stereo (rectified;
// ground-truth disparity scaled by 16 for tsukuba, 8 for venus, 0 = unknown): the bad-pixel rate
// (|d - d_true| > 1 px over the pixels with a ground truth; a pixel without an estimate counts as
// bad) is printed and held to bounds set from measurement (docs/register.md records them).
// Skips, saying which file is absent, when the data set is not beside the repository.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "server/core/register/depth_estimator.h"

namespace marrt {
namespace {

const std::string kData = std::string(MARRT_SOURCE_DIR) + "/../shared/data/middlebury_stereo";

struct BadPixels {
  double bad = 0.0;      // fraction of ground-truth pixels with no estimate or one off by > 1 px
  double missing = 0.0;  // fraction of ground-truth pixels with no estimate
};

BadPixels Measure(const std::string& set, const std::string& left, const std::string& right, const std::string& truth,
                  double truth_scale, const DepthEstimatorOptions& options) {
  const std::string dir = kData + "/" + set;
  const cv::Mat l = cv::imread(dir + "/" + left, cv::IMREAD_GRAYSCALE);
  const cv::Mat r = cv::imread(dir + "/" + right, cv::IMREAD_GRAYSCALE);
  const cv::Mat t = cv::imread(dir + "/" + truth, cv::IMREAD_GRAYSCALE);
  EXPECT_FALSE(l.empty() || r.empty() || t.empty()) << dir;
  const cv::Mat d16 = DepthEstimator(options).MatchRectified(l, r);
  int known = 0, bad = 0, missing = 0;
  // Middlebury's evaluation leaves out a border as wide as its matcher's window.
  const int border = 10;
  for (int y = border; y < t.rows - border; ++y) {
    for (int x = border; x < t.cols - border; ++x) {
      if (t.at<uint8_t>(y, x) == 0) continue;
      ++known;
      const int16_t d = d16.at<int16_t>(y, x);
      if (d <= 0) {
        ++missing;
        ++bad;
      } else if (std::abs(d / 16.0 - t.at<uint8_t>(y, x) / truth_scale) > 1.0) {
        ++bad;
      }
    }
  }
  return {static_cast<double>(bad) / known, static_cast<double>(missing) / known};
}

TEST(DepthRealDataTest, MiddleburyBadPixelRate) {
  if (!std::filesystem::exists(kData + "/tsukuba/im3.png")) {
    GTEST_SKIP() << "Middlebury stereo pairs absent at " << kData << " (see ../shared/data/README.md)";
  }
  struct Set {
    const char* name;
    const char* left;
    const char* right;
    const char* truth;
    double scale;
    int disparities;
    double sgbm_bound, bm_bound;
  };
  const Set sets[] = {{"tsukuba", "im3.png", "im4.png", "disp3.pgm", 16.0, 16, 0.10, 0.25},
                      {"venus", "im2.png", "im6.png", "disp2.pgm", 8.0, 32, 0.08, 0.25}};
  for (const Set& set : sets) {
    for (const char* matcher : {"sgbm_3way", "sgbm", "bm"}) {
      DepthEstimatorOptions options;
      options.matcher = matcher;
      options.num_disparities = set.disparities;
      options.block_size = std::string(matcher) == "bm" ? 9 : 5;
      ASSERT_TRUE(options.Check().ok());
      const BadPixels b = Measure(set.name, set.left, set.right, set.truth, set.scale, options);
      std::printf("%-8s %-4s bad pixels (> 1 px or none) %.1f %% (no estimate %.1f %%)\n", set.name, matcher,
                  100.0 * b.bad, 100.0 * b.missing);
      EXPECT_LE(b.bad, std::string(matcher) == "bm" ? set.bm_bound : set.sgbm_bound) << set.name << " " << matcher;
    }
  }
}

}  // namespace
}  // namespace marrt
