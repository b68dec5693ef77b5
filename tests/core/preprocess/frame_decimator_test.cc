// FraDe: on a rendered handheld sequence it keeps the ordinary frames, drops a strongly blurred
// copy as BLURRED and a repeated identical frame as NO_MOTION, and keeps the first frame of a
// joined second scene as SHOT_BOUNDARY; handed each frame's shared derivatives (as in the
// pipeline) it measures exactly the same sharpness and decides the same; options are checked by
// name (nested ones prefixed).
#include "server/core/preprocess/frame_decimator.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"
#include "tests/core/preprocess/rendered_frames.h"

namespace marrt {
namespace {

using preprocess_test::RenderGray;
using preprocess_test::RenderRequest;
using ::testing::HasSubstr;

struct Step {
  cv::Mat image;
  FrameReason expected;
};

// A rendered handheld sequence with a blurred copy, a repeated frame and a cut to another scene.
const std::vector<Step>& Steps() {
  static const std::vector<Step>* steps = [] {
    auto* out = new std::vector<Step>;
    RenderRequest handheld;
    handheld.noise_sigma = 1.0;
    const std::vector<cv::Mat> a = RenderGray(handheld, 0, 8);
    RenderRequest other;
    other.scenario = "forward";
    other.frames = 60;
    other.seed = 7;
    const std::vector<cv::Mat> b = RenderGray(other, 0, 2);
    EXPECT_EQ(a.size(), 8u);
    EXPECT_EQ(b.size(), 2u);
    if (a.size() != 8u || b.size() != 2u) return out;
    cv::Mat blurred;
    cv::GaussianBlur(a[5], blurred, cv::Size(0, 0), 4.0);
    *out = {
        {a[0], FrameReason::kFirstFrame}, {a[1], FrameReason::kOrdinary},         {a[2], FrameReason::kOrdinary},
        {a[3], FrameReason::kOrdinary},   {a[4], FrameReason::kOrdinary},         {blurred, FrameReason::kBlurred},
        {a[5], FrameReason::kOrdinary},   {a[5].clone(), FrameReason::kNoMotion}, {a[6], FrameReason::kOrdinary},
        {a[7], FrameReason::kOrdinary},   {b[0], FrameReason::kShotBoundary},     {b[1], FrameReason::kOrdinary},
    };
    return out;
  }();
  return *steps;
}

TEST(FrameDecimatorTest, DropsBlurredAndRepeatedFramesKeepsOrdinaryAndReportsShotBoundary) {
  const std::vector<Step>& steps = Steps();
  ASSERT_EQ(steps.size(), 12u);
  // The default measure (the gradient energy) and the finite-difference one it replaced.
  for (SharpnessMeasure measure : {SharpnessMeasure::kGradientEnergy, SharpnessMeasure::kNister}) {
    FrameDecimatorOptions options;
    options.sharpness_measure = measure;
    FrameDecimator decimator{options};
    for (size_t i = 0; i < steps.size(); ++i) {
      auto report = decimator.Process(steps[i].image);
      ASSERT_TRUE(report.ok()) << report.status();
      std::printf("step %2zu: %-4s %-13s %s (%lld us)\n", i, report->kept() ? "keep" : "drop",
                  FrameReasonName(report->reason), report->text.c_str(), static_cast<long long>(report->micros));
      EXPECT_EQ(report->reason, steps[i].expected)
          << SharpnessMeasureName(measure) << " step " << i << ": " << report->text;
      const bool drop = steps[i].expected == FrameReason::kBlurred || steps[i].expected == FrameReason::kNoMotion;
      EXPECT_EQ(report->kept(), !drop) << "step " << i;
      EXPECT_FALSE(report->text.empty());
    }
  }
}

TEST(FrameDecimatorTest, SharedDerivativesGiveTheStandAloneSharpnessAndDecisions) {
  const std::vector<Step>& steps = Steps();
  ASSERT_EQ(steps.size(), 12u);
  FrameDecimator stand_alone{FrameDecimatorOptions{}};
  FrameDecimator shared{FrameDecimatorOptions{}};
  FrameDerivativesOptions derivatives;
  derivatives.margin_px = 31;  // as the Pre-processor keeps them
  for (size_t i = 0; i < steps.size(); ++i) {
    auto frame = ComputeFrameDerivatives(steps[i].image, derivatives);
    ASSERT_TRUE(frame.ok()) << frame.status();
    auto a = stand_alone.Process(steps[i].image);
    auto b = shared.Process(*frame);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_GT(a->measurements.sharpness, 0.0);
    EXPECT_EQ(b->measurements.sharpness, a->measurements.sharpness) << "step " << i;
    EXPECT_EQ(b->reason, a->reason) << "step " << i;
    EXPECT_EQ(b->text, a->text) << "step " << i;
  }
}

TEST(FrameDecimatorTest, DecideUsesSuppliedMeasurements) {
  FrameDecimatorOptions options;
  options.min_history = 1;
  FrameDecimator decimator{options};
  FrameMeasurements m;
  m.sharpness = 100.0;
  EXPECT_EQ(decimator.Decide(m, cv::Mat()).reason, FrameReason::kFirstFrame);
  m.has_shift = true;
  m.shift_from_last_kept.shift = {5, 0};
  m.shift_from_last_kept.mad = 6.0;
  EXPECT_EQ(decimator.Decide(m, cv::Mat()).reason, FrameReason::kOrdinary);
  m.sharpness = 10.0;  // < 0.5 × median 100
  const FrameDecimationReport blurred = decimator.Decide(m, cv::Mat());
  EXPECT_EQ(blurred.reason, FrameReason::kBlurred);
  EXPECT_THAT(blurred.text, HasSubstr("blurred"));
  m.sharpness = 100.0;
  m.shot.cut = true;
  EXPECT_EQ(decimator.Decide(m, cv::Mat()).reason, FrameReason::kShotBoundary);
}

TEST(FrameDecimatorTest, RejectsBadOptionsAndImages) {
  FrameDecimatorOptions options;
  options.blur_ratio = 0.0;
  EXPECT_EQ(ErrorField(options.Check()), "blur_ratio");
  options = FrameDecimatorOptions{};
  options.min_history = 20;
  EXPECT_EQ(ErrorField(FrameDecimator::Create(options).status()), "min_history");
  options = FrameDecimatorOptions{};
  options.disparity.search_radius_px = 0;
  EXPECT_EQ(ErrorField(options.Check()), "disparity.search_radius_px");
  options = FrameDecimatorOptions{};
  options.shot_boundary.max_ncc = 5.0;
  EXPECT_EQ(ErrorField(options.Check()), "shot_boundary.max_ncc");
  options = FrameDecimatorOptions{};
  options.sharpness.fft_cutoff_cycles_per_px = 0.0;
  EXPECT_EQ(ErrorField(options.Check()), "sharpness.fft_cutoff_cycles_per_px");
  FrameDecimator decimator{FrameDecimatorOptions{}};
  ASSERT_TRUE(decimator.Process(cv::Mat(48, 64, CV_8UC1, cv::Scalar(9))).ok());
  EXPECT_EQ(ErrorField(decimator.Process(cv::Mat(40, 64, CV_8UC1, cv::Scalar(9))).status()), "image");
  EXPECT_EQ(ErrorField(decimator.Process(cv::Mat()).status()), "image");
}

}  // namespace
}  // namespace marrt
