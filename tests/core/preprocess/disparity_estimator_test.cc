// DiEst: the coarse-to-fine MAD search recovers known integer shifts of a rendered frame with a
// near-zero residual, the median feature displacement is exact, the enough-parallax decision
// flips at its threshold, and options are checked by name.
#include "server/core/preprocess/disparity_estimator.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"
#include "tests/core/preprocess/rendered_frames.h"

namespace marrt {
namespace {

using preprocess_test::RenderGray;
using preprocess_test::RenderRequest;

// Content moved by `shift`: later(x + dx, y + dy) = earlier(x, y).
cv::Mat Shifted(const cv::Mat& image, cv::Point shift) {
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, shift.x, 0, 1, shift.y);
  cv::Mat out;
  cv::warpAffine(image, out, m, image.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
  return out;
}

TEST(DisparityEstimatorTest, RecoversKnownIntegerShiftsOfRenderedFrame) {
  const std::vector<cv::Mat> frames = RenderGray(RenderRequest{}, 0, 1);
  ASSERT_EQ(frames.size(), 1u);
  for (cv::Point truth : {cv::Point(7, -3), cv::Point(-2, 1), cv::Point(23, 11), cv::Point(0, 0)}) {
    auto estimate = EstimateImageShift(frames[0], Shifted(frames[0], truth), DisparityEstimatorOptions{});
    ASSERT_TRUE(estimate.ok()) << estimate.status();
    std::printf("true shift (%d, %d): estimated (%d, %d), residual MAD %.4f, overlap %.3f, %d levels, %lld us\n",
                truth.x, truth.y, estimate->shift.x, estimate->shift.y, estimate->mad, estimate->overlap_fraction,
                estimate->levels_used, static_cast<long long>(estimate->micros));
    EXPECT_EQ(estimate->shift, truth);
    EXPECT_EQ(estimate->mad, 0.0);  // pure translation, nearest neighbour: the overlap is identical
    EXPECT_EQ(MeanAbsoluteDifference(frames[0], Shifted(frames[0], truth), truth), 0.0);
  }
}

TEST(DisparityEstimatorTest, ConsecutiveRenderedFramesHaveSmallResidual) {
  RenderRequest request;
  request.scenario = "rotation";  // pure pan: the image moves almost as a whole
  request.frames = 40;
  const std::vector<cv::Mat> frames = RenderGray(request, 10, 2);
  ASSERT_EQ(frames.size(), 2u);
  auto estimate = EstimateImageShift(frames[0], frames[1], DisparityEstimatorOptions{});
  ASSERT_TRUE(estimate.ok());
  const double zero_mad = MeanAbsoluteDifference(frames[0], frames[1], {0, 0});
  std::printf("rotation frames 10->11: shift (%d, %d), MAD %.3f (at zero shift %.3f)\n", estimate->shift.x,
              estimate->shift.y, estimate->mad, zero_mad);
  EXPECT_GT(estimate->Magnitude(), 1.0);
  EXPECT_LT(estimate->mad, zero_mad);
}

TEST(DisparityEstimatorTest, MedianFeatureDisplacementIsExact) {
  const std::vector<cv::Point2f> a{{0, 0}, {10, 10}, {20, 5}, {3, 3}, {50, 50}};
  const std::vector<cv::Point2f> b{{3, 4}, {10, 11}, {20, 5}, {3, 5}, {150, 50}};  // 5, 1, 0, 2, 100
  auto d = MedianFeatureDisplacement(a, b);
  ASSERT_TRUE(d.ok());
  EXPECT_DOUBLE_EQ(d->median_px, 2.0);
  EXPECT_EQ(d->count, 5);
  auto even = MedianFeatureDisplacement({{0, 0}, {0, 0}}, {{1, 0}, {3, 0}});
  ASSERT_TRUE(even.ok());
  EXPECT_DOUBLE_EQ(even->median_px, 2.0);
  EXPECT_EQ(ErrorField(MedianFeatureDisplacement(a, {{0, 0}}).status()), "later");
  EXPECT_EQ(ErrorField(MedianFeatureDisplacement({}, {}).status()), "earlier");
}

TEST(DisparityEstimatorTest, EnoughParallaxFlipsAtThreshold) {
  DisparityEstimatorOptions options;
  options.min_parallax_px = 12.5;
  EXPECT_FALSE(DecideParallax(12.49, options).enough);
  EXPECT_TRUE(DecideParallax(12.5, options).enough);
  EXPECT_TRUE(DecideParallax(40.0, options).enough);
  // From a measured shift: 7,-3 is 7.6 px.
  const std::vector<cv::Mat> frames = RenderGray(RenderRequest{}, 0, 1);
  ASSERT_EQ(frames.size(), 1u);
  auto estimate = EstimateImageShift(frames[0], Shifted(frames[0], {7, -3}), options);
  ASSERT_TRUE(estimate.ok());
  options.min_parallax_px = 7.6;
  EXPECT_TRUE(DecideParallax(estimate->Magnitude(), options).enough);
  options.min_parallax_px = 7.7;
  EXPECT_FALSE(DecideParallax(estimate->Magnitude(), options).enough);
}

TEST(DisparityEstimatorTest, RejectsBadOptionsAndImages) {
  DisparityEstimatorOptions options;
  options.pyramid_levels = 0;
  EXPECT_EQ(ErrorField(options.Check()), "pyramid_levels");
  options = DisparityEstimatorOptions{};
  options.search_radius_px = 0;
  EXPECT_EQ(ErrorField(options.Check()), "search_radius_px");
  options = DisparityEstimatorOptions{};
  options.min_overlap_fraction = 0.0;
  EXPECT_EQ(ErrorField(options.Check()), "min_overlap_fraction");
  options = DisparityEstimatorOptions{};
  options.min_parallax_px = -1.0;
  EXPECT_EQ(ErrorField(options.Check()), "min_parallax_px");
  options = DisparityEstimatorOptions{};
  options.min_level_side_px = 2;
  EXPECT_EQ(ErrorField(options.Check()), "min_level_side_px");
  const cv::Mat a(20, 20, CV_8UC1, cv::Scalar(0));
  EXPECT_EQ(ErrorField(EstimateImageShift(a, cv::Mat(10, 20, CV_8UC1), DisparityEstimatorOptions{}).status()), "later");
  EXPECT_EQ(ErrorField(EstimateImageShift(cv::Mat(), a, DisparityEstimatorOptions{}).status()), "earlier");
}

}  // namespace
}  // namespace marrt
