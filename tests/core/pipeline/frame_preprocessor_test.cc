// The session's Pre-processor (server/core/pipeline/frame_preprocessor.h), RaR part: with
// undistort_frames a distorted frame comes out as cv::undistort makes it (maps built once per
// session), the tracker is handed the pinhole camera, the stage is timed as `rar`, and it runs
// after ViDein and before HEqual. Without it, or for a camera without distortion, frames pass
// untouched. The distorted input is a rendered frame seen through a known barrel lens
// (tools/synth/lens_distortion.h), so the undistorted frame can also be checked against the
// pinhole rendering itself. The frame's derivatives (stage `igrac`) are computed once, on the
// frame as the later stages see it (after ViDein, RaR and HEqual, before FraDe), equal a
// stand-alone computation, and are what the decimator measures: its notes equal a stand-alone
// decimator's on the same frames; in the whole pipeline every frame is differentiated exactly
// once, before its pyramid is built.
#include "server/core/pipeline/frame_preprocessor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "server/core/pipeline/tracking_pipeline.h"
#include "server/core/util/field_error.h"
#include "tools/synth/lens_distortion.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

std::vector<std::string> StageNames(const StageTimings& timings) {
  std::vector<std::string> names;
  for (const StageTiming& t : timings.entries()) names.push_back(t.stage);
  return names;
}

double MeanAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  return cv::mean(diff)[0];
}

// One rendered 400x300 pinhole frame, and the same view through a 320x240 barrel lens.
struct LensPair {
  CameraIntrinsics lens;
  cv::Mat pinhole_gray;      // 400x300, the renderer's camera
  cv::Mat distorted_gray;    // 320x240, `lens`
  cv::Rect lens_in_pinhole;  // where the lens camera's pinhole view lies in pinhole_gray (same f)
};

const LensPair& Pair() {
  static const LensPair* pair = [] {
    auto* p = new LensPair();
    synth::SynthOptions so;
    so.scenario = "handheld";
    so.frames = 10;
    so.width = 400;
    so.height = 300;
    auto seq = synth::SyntheticSequence::Create(so);
    EXPECT_TRUE(seq.ok()) << seq.status();
    if (!seq.ok()) return p;
    auto frame = (*seq)->Render(3);
    EXPECT_TRUE(frame.ok()) << frame.status();
    if (!frame.ok()) return p;
    p->lens = synth::BarrelLensCamera((*seq)->intrinsics(), 320, 240);
    auto lens = synth::LensDistorter::Create((*seq)->intrinsics(), p->lens);
    EXPECT_TRUE(lens.ok()) << lens.status();
    if (!lens.ok()) return p;
    cv::cvtColor(frame->image, p->pinhole_gray, cv::COLOR_BGR2GRAY);
    cv::cvtColor(lens->Apply(frame->image), p->distorted_gray, cv::COLOR_BGR2GRAY);
    const int dx = static_cast<int>((*seq)->intrinsics().cx - p->lens.cx);
    const int dy = static_cast<int>((*seq)->intrinsics().cy - p->lens.cy);
    p->lens_in_pinhole = cv::Rect(dx, dy, 320, 240);
    return p;
  }();
  return *pair;
}

// The lens camera's pinhole view cut from the rendering, shifted by (dx, dy) pixels (bilinear).
cv::Mat PinholeView(const LensPair& p, double dx, double dy) {
  const cv::Mat shift =
      (cv::Mat_<double>(2, 3) << 1, 0, -(p.lens_in_pinhole.x + dx), 0, 1, -(p.lens_in_pinhole.y + dy));
  cv::Mat view;
  cv::warpAffine(p.pinhole_gray, view, shift, p.lens_in_pinhole.size(), cv::INTER_LINEAR);
  return view;
}

FramePreprocessorOptions Undistorting() {
  FramePreprocessorOptions options;
  options.undistort_frames = true;
  return options;
}

TEST(FramePreprocessor, UndistortedFrameEqualsCvUndistort) {
  const LensPair& p = Pair();
  ASSERT_FALSE(p.distorted_gray.empty());
  auto pre = FramePreprocessor::Create(Undistorting(), p.lens);
  ASSERT_TRUE(pre.ok()) << pre.status();
  // The tracker gets the undistorted frames' camera: the same K, no distortion.
  EXPECT_FALSE(pre->output_camera().HasDistortion());
  EXPECT_EQ(pre->output_camera().fx, p.lens.fx);
  EXPECT_EQ(pre->output_camera().cx, p.lens.cx);
  EXPECT_EQ(pre->output_camera().width, p.lens.width);

  cv::Mat reference;
  cv::undistort(p.distorted_gray, reference, cv::Mat(p.lens.CvK()), p.lens.CvDistortion());
  for (int round = 0; round < 2; ++round) {  // the maps are reused frame after frame
    StageTimings timings;
    auto out = pre->Process(p.distorted_gray, /*interlaced=*/false, &timings);
    ASSERT_TRUE(out.ok()) << out.status();
    ASSERT_EQ(out->gray.size(), p.distorted_gray.size());
    ASSERT_EQ(out->gray.type(), CV_8UC1);
    // Fixed-point maps interpolate with 1/32-pixel weights: a grey level or two apart at most.
    const double vs_opencv = MeanAbsDiff(out->gray, reference);
    EXPECT_LE(vs_opencv, 0.5);
    double max_diff = 0.0;
    cv::Mat diff;
    cv::absdiff(out->gray, reference, diff);
    cv::minMaxLoc(diff, nullptr, &max_diff);
    EXPECT_LE(max_diff, 2.0);
    EXPECT_EQ(StageNames(timings), (std::vector<std::string>{"rar", "igrac"}));

    // The round trip lands on the pinhole rendering: far closer than the distorted frame is (what
    // is left is the blur of two bilinear resamplings of a fine texture), and aligned with it —
    // the pinhole view shifted by half a pixel either way matches worse.
    const cv::Rect inner(8, 8, 320 - 16, 240 - 16);
    const cv::Mat pinhole_view = PinholeView(p, 0.0, 0.0);
    const double undistorted_vs_truth = MeanAbsDiff(out->gray(inner), pinhole_view(inner));
    const double distorted_vs_truth = MeanAbsDiff(p.distorted_gray(inner), pinhole_view(inner));
    EXPECT_LT(undistorted_vs_truth, 0.35 * distorted_vs_truth);
    for (const cv::Point2d shift :
         {cv::Point2d(0.5, 0), cv::Point2d(-0.5, 0), cv::Point2d(0, 0.5), cv::Point2d(0, -0.5)}) {
      EXPECT_LT(undistorted_vs_truth, MeanAbsDiff(out->gray(inner), PinholeView(p, shift.x, shift.y)(inner)))
          << "the undistorted frame is closer to the pinhole view shifted by " << shift;
    }
    if (round == 0) {
      std::cout << "mean |ours - cv::undistort| " << vs_opencv << " (max " << max_diff << "), |undistorted - pinhole| "
                << undistorted_vs_truth << ", |distorted - pinhole| " << distorted_vs_truth << " grey levels\n";
    }
  }
}

TEST(FramePreprocessor, WithoutUndistortFramesTheFrameKeepsItsDistortion) {
  const LensPair& p = Pair();
  ASSERT_FALSE(p.distorted_gray.empty());
  auto pre = FramePreprocessor::Create(FramePreprocessorOptions(), p.lens);
  ASSERT_TRUE(pre.ok()) << pre.status();
  EXPECT_EQ(pre->output_camera().distortion, p.lens.distortion);
  StageTimings timings;
  auto out = pre->Process(p.distorted_gray, false, &timings);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(cv::norm(out->gray, p.distorted_gray, cv::NORM_INF), 0.0);
  EXPECT_EQ(StageNames(timings), std::vector<std::string>{"igrac"});
}

TEST(FramePreprocessor, PinholeCameraHasNothingToUndistort) {
  const LensPair& p = Pair();
  ASSERT_FALSE(p.distorted_gray.empty());
  CameraIntrinsics pinhole = p.lens;
  pinhole.distortion = {0.0, 0.0, 0.0, 0.0};
  auto pre = FramePreprocessor::Create(Undistorting(), pinhole);
  ASSERT_TRUE(pre.ok()) << pre.status();
  StageTimings timings;
  auto out = pre->Process(p.distorted_gray, false, &timings);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(cv::norm(out->gray, p.distorted_gray, cv::NORM_INF), 0.0);
  EXPECT_EQ(StageNames(timings), std::vector<std::string>{"igrac"});
}

TEST(FramePreprocessor, UndistortionRunsAfterDeinterlacingAndBeforeEqualisation) {
  const LensPair& p = Pair();
  ASSERT_FALSE(p.distorted_gray.empty());
  FramePreprocessorOptions options = Undistorting();
  options.equalizer.method = EqualizationMethod::kGlobal;
  auto pre = FramePreprocessor::Create(options, p.lens);
  ASSERT_TRUE(pre.ok()) << pre.status();
  StageTimings timings;
  ASSERT_TRUE(pre->Process(p.distorted_gray, /*interlaced=*/true, &timings).ok());
  EXPECT_EQ(StageNames(timings), (std::vector<std::string>{"videin", "rar", "hequal", "igrac"}));
}

// Rendered handheld frames with a blurred copy and a repeated frame, for the decimator.
std::vector<cv::Mat> DecimatorFrames() {
  synth::SynthOptions so;
  so.scenario = "handheld";
  so.frames = 30;
  so.width = 320;
  so.height = 240;
  auto seq = synth::SyntheticSequence::Create(so);
  EXPECT_TRUE(seq.ok()) << seq.status();
  std::vector<cv::Mat> frames;
  if (!seq.ok()) return frames;
  for (int i = 0; i < 6; ++i) {
    auto frame = (*seq)->Render(i);
    EXPECT_TRUE(frame.ok()) << frame.status();
    if (!frame.ok()) return frames;
    cv::Mat gray;
    cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
    frames.push_back(gray);
  }
  cv::Mat blurred;
  cv::GaussianBlur(frames[4], blurred, cv::Size(0, 0), 4.0);
  frames.insert(frames.begin() + 4, blurred);
  frames.push_back(frames.back().clone());
  return frames;
}

TEST(FramePreprocessor, DerivativesAreComputedOnceAndTheDecimatorMeasuresThem) {
  const std::vector<cv::Mat> frames = DecimatorFrames();
  ASSERT_EQ(frames.size(), 8u);
  CameraIntrinsics camera = Pair().lens;
  camera.distortion = {0.0, 0.0, 0.0, 0.0};
  FramePreprocessorOptions options;
  options.equalizer.method = EqualizationMethod::kGlobal;
  options.decimate = true;
  auto pre = FramePreprocessor::Create(options, camera);
  ASSERT_TRUE(pre.ok()) << pre.status();
  HistogramEqualizer equalizer(options.equalizer);
  FrameDecimator stand_alone(options.decimator);
  int dropped = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    StageTimings timings;
    auto out = pre->Process(frames[i], false, &timings);
    ASSERT_TRUE(out.ok()) << out.status();
    EXPECT_EQ(StageNames(timings), (std::vector<std::string>{"hequal", "igrac", "frade"}));
    // The derivatives are of the equalised frame the tracker gets, and are IGraC's own.
    ASSERT_TRUE(out->derivatives.Of(out->gray));
    auto expected = ComputeFrameDerivatives(out->gray, options.derivatives);
    ASSERT_TRUE(expected.ok());
    EXPECT_EQ(cv::norm(out->derivatives.dxdy.reshape(1), expected->dxdy.reshape(1), cv::NORM_INF), 0.0);
    // The decimator measured them: the same numbers as a stand-alone one on the same frames.
    auto equalized = equalizer.Apply(frames[i]);
    ASSERT_TRUE(equalized.ok());
    auto alone = stand_alone.Process(equalized->image);
    ASSERT_TRUE(alone.ok());
    EXPECT_EQ(out->note, alone->text) << "frame " << i;
    EXPECT_EQ(out->drop != DropCause::kNone, !alone->kept()) << "frame " << i;
    dropped += out->drop != DropCause::kNone;
  }
  EXPECT_EQ(dropped, 2) << "the blurred copy and the repeated frame";
}

TEST(FramePreprocessor, ThePipelineDifferentiatesEachFrameOnceBeforeItsPyramid) {
  const std::vector<cv::Mat> frames = DecimatorFrames();
  ASSERT_EQ(frames.size(), 8u);
  CameraIntrinsics camera = Pair().lens;
  camera.distortion = {0.0, 0.0, 0.0, 0.0};
  auto pipeline = TrackingPipeline::Create(camera, PipelineOptions());
  ASSERT_TRUE(pipeline.ok()) << pipeline.status();
  for (size_t i = 0; i < frames.size(); ++i) {
    const FrameReport report = (*pipeline)->Process(frames[i], i / 30.0);
    const std::vector<std::string> names = StageNames(report.timings);
    EXPECT_EQ(std::count(names.begin(), names.end(), "igrac"), 1) << "frame " << i;
    const auto igrac = std::find(names.begin(), names.end(), "igrac");
    const auto pyramid = std::find(names.begin(), names.end(), "pyramid");
    ASSERT_NE(pyramid, names.end()) << "frame " << i;
    EXPECT_LT(igrac, pyramid) << "frame " << i;
    if (i == 0) {
      EXPECT_GT(report.features, 100) << "Shi-Tomasi on the shared derivatives found the corners";
    }
  }
}

TEST(FramePreprocessor, DerivativeOptionsAreCheckedByName) {
  FramePreprocessorOptions options;
  options.derivatives.gradient.op = GradientOperator::kSobel;
  EXPECT_EQ(ErrorField(options.Check()), "preprocess.derivatives.gradient.op");
  options = FramePreprocessorOptions();
  options.derivatives.margin_px = 1000;
  EXPECT_EQ(ErrorField(options.Check()), "preprocess.derivatives.margin_px");
}

TEST(FramePreprocessor, BadCameraAndWrongFrameSizeAreNamed) {
  CameraIntrinsics bad = Pair().lens;
  bad.distortion = {-0.2, std::nan(""), 0.0, 0.0};
  auto refused = FramePreprocessor::Create(Undistorting(), bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(ErrorField(refused.status()), "camera.distortion[1]");

  auto pre = FramePreprocessor::Create(Undistorting(), Pair().lens);
  ASSERT_TRUE(pre.ok()) << pre.status();
  StageTimings timings;
  auto out = pre->Process(cv::Mat(120, 160, CV_8UC1, cv::Scalar(7)), false, &timings);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(ErrorField(out.status()), "image");
  EXPECT_NE(std::string(out.status().message()).find("160x120"), std::string::npos) << out.status();
}

}  // namespace
}  // namespace marrt
