// The anchored track refinement (track/anchored_refiner.h) on a rendered frame warped by known
// affine maps, so every feature's true position is exact: one alignment lands on the truth from
// a start a pixel off, under a warp that scales and shears the patch and an exposure change;
// over a zoom of 1.5× in 30 frames KLT alone drifts and KLT with the refinement does not; an
// occluded patch loses its anchor, one leaving the image is left unchecked, a flat one gets none.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <opencv2/imgproc.hpp>

#include "server/core/track/anchored_refiner.h"
#include "server/core/track/feature_extractor.h"
#include "server/core/track/feature_matcher.h"
#include "server/core/util/field_error.h"
#include "tests/core/preprocess/rendered_frames.h"

namespace marrt {
namespace {

using preprocess_test::RenderGray;
using preprocess_test::RenderRequest;

// `base` under x ↦ linear·(x − centre) + centre + shift, with the same map applied to points.
struct AffineView {
  cv::Mat image;
  cv::Matx23d map;
  cv::Point2f Apply(cv::Point2f p) const {
    return {static_cast<float>(map(0, 0) * p.x + map(0, 1) * p.y + map(0, 2)),
            static_cast<float>(map(1, 0) * p.x + map(1, 1) * p.y + map(1, 2))};
  }
};

AffineView Warp(const cv::Mat& base, const cv::Matx22d& linear, cv::Point2d centre, cv::Point2d shift) {
  AffineView view;
  const cv::Vec2d c(centre.x, centre.y);
  const cv::Vec2d t = c - linear * c + cv::Vec2d(shift.x, shift.y);
  view.map = cv::Matx23d(linear(0, 0), linear(0, 1), t[0], linear(1, 0), linear(1, 1), t[1]);
  cv::warpAffine(base, view.image, cv::Mat(view.map), base.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  return view;
}

cv::Mat BaseFrame() {
  const std::vector<cv::Mat> frames = RenderGray(RenderRequest{.scenario = "orbit", .width = 640, .height = 480}, 0, 1);
  EXPECT_EQ(frames.size(), 1u);
  return frames.empty() ? cv::Mat() : frames[0];
}

std::vector<cv::Point2f> Corners(const cv::Mat& image, int count) {
  FeatureExtractorOptions options;
  options.max_features = count;
  return FeatureExtractor(options).Detect(image, {});
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

TEST(AnchoredRefiner, OneAlignmentLandsOnTheTruthUnderScaleShearAndExposure) {
  const cv::Mat base = BaseFrame();
  ASSERT_FALSE(base.empty());
  const cv::Matx22d linear(1.12, 0.06, -0.04, 0.95);
  const cv::Point2d centre(320, 240);
  AffineView view = Warp(base, linear, centre, {3.3, -2.1});
  view.image.convertTo(view.image, CV_8U, 0.8, 30);  // the exposure changed
  const AnchoredRefiner refiner{AnchoredRefinerOptions{}};
  int anchored = 0, refined = 0;
  std::vector<double> errors, warp_errors;
  for (const cv::Point2f& p : Corners(base, 150)) {
    const auto anchor = refiner.MakeAnchor(base, p);
    if (anchor == nullptr) continue;
    const cv::Point2f truth = view.Apply(p);
    if (!cv::Rect2f(12, 12, base.cols - 24, base.rows - 24).contains(truth)) continue;  // warped out of view
    ++anchored;
    cv::Point2f pixel = truth + cv::Point2f(0.7f, -0.6f);  // where KLT might have put it
    AnchorWarp warp;
    warp.linear << 1.1, 0.0, 0.0, 1.0;  // roughly the last frame's
    if (refiner.Refine(view.image, *anchor, &warp, &pixel) != RefineOutcome::kRefined) continue;
    ++refined;
    errors.push_back(cv::norm(pixel - truth));
    warp_errors.push_back(
        (warp.linear - Eigen::Matrix2d{{linear(0, 0), linear(0, 1)}, {linear(1, 0), linear(1, 1)}}).norm());
  }
  ASSERT_GE(anchored, 100);
  EXPECT_GE(refined, anchored * 17 / 20);
  ASSERT_FALSE(errors.empty());
  std::printf("%d anchored, %d refined: median error %.4f px, median warp error %.4f\n", anchored, refined,
              Median(errors), Median(warp_errors));
  EXPECT_LT(Median(errors), 0.08);  // from 0.92 px off
  EXPECT_LT(Median(warp_errors), 0.08);
}

// The frames zoom in by 1.4 % a frame about a point off the centre: each feature's patch grows
// by half over the run, as the floor does in front of a camera walking forward.
TEST(AnchoredRefiner, KltDriftsOverAZoomAndTheAnchoredTracksDoNot) {
  const cv::Mat base = BaseFrame();
  ASSERT_FALSE(base.empty());
  const cv::Point2d centre(300, 260);
  constexpr int kFrames = 30;
  std::vector<AffineView> views;
  for (int k = 0; k <= kFrames; ++k) {
    const double s = std::pow(1.014, k);
    views.push_back(Warp(base, cv::Matx22d(s, 0, 0, s), centre, {0.4 * k, -0.25 * k}));
  }
  const FeatureMatcher matcher{FeatureMatcherOptions{}};
  const AnchoredRefiner refiner{AnchoredRefinerOptions{}};
  // Corners near the zoom's centre stay in view; those whose patch pins an affine warp are anchored.
  std::vector<cv::Point2f> start;
  for (const cv::Point2f& p : Corners(base, 400)) {
    if (std::abs(p.x - centre.x) < 170 && std::abs(p.y - centre.y) < 120 && refiner.MakeAnchor(base, p) != nullptr) {
      start.push_back(p);
    }
  }
  ASSERT_GE(start.size(), 40u);

  struct Tracked {
    cv::Point2f klt, anchored;
    bool alive = true;
    std::shared_ptr<const TrackAnchor> anchor;
    AnchorWarp warp;
  };
  std::vector<Tracked> tracks(start.size());
  for (size_t i = 0; i < start.size(); ++i) {
    tracks[i].klt = tracks[i].anchored = start[i];
    tracks[i].anchor = refiner.MakeAnchor(base, start[i]);
    tracks[i].alive = tracks[i].anchor != nullptr;
  }
  int lost_anchors = 0;
  ImagePyramid prev = matcher.BuildPyramid(views[0].image);
  for (int k = 1; k <= kFrames; ++k) {
    const ImagePyramid cur = matcher.BuildPyramid(views[k].image);
    std::vector<cv::Point2f> from_klt, from_anchored, to_klt, to_anchored;
    for (const Tracked& t : tracks) {
      from_klt.push_back(t.klt);
      from_anchored.push_back(t.anchored);
    }
    std::vector<unsigned char> ok_klt, ok_anchored;
    matcher.Track(prev, cur, from_klt, &to_klt, &ok_klt);
    matcher.Track(prev, cur, from_anchored, &to_anchored, &ok_anchored);
    for (size_t i = 0; i < tracks.size(); ++i) {
      Tracked& t = tracks[i];
      t.alive = t.alive && ok_klt[i] && ok_anchored[i];
      if (!t.alive) continue;
      t.klt = to_klt[i];
      t.anchored = to_anchored[i];
      if (refiner.Refine(cur.levels[0], *t.anchor, &t.warp, &t.anchored) == RefineOutcome::kAnchorLost) {
        // As the tracker does: anchored afresh where KLT put it (max_scale: the patch has grown).
        ++lost_anchors;
        t.anchor = refiner.MakeAnchor(cur.levels[0], t.anchored);
        t.warp = AnchorWarp();
        t.alive = t.anchor != nullptr;
      }
    }
    prev = cur;
  }
  std::vector<double> klt_errors, anchored_errors;
  for (size_t i = 0; i < tracks.size(); ++i) {
    if (!tracks[i].alive) continue;
    const cv::Point2f truth = views[kFrames].Apply(start[i]);
    klt_errors.push_back(cv::norm(tracks[i].klt - truth));
    anchored_errors.push_back(cv::norm(tracks[i].anchored - truth));
  }
  ASSERT_GE(klt_errors.size(), start.size() * 3 / 4);
  const double klt = Median(klt_errors), anchored = Median(anchored_errors);
  std::printf(
      "%zu tracks over %d frames (zoom %.2fx): median error KLT alone %.3f px, anchored %.3f px (%d anchored afresh)\n",
      klt_errors.size(), kFrames, std::pow(1.014, kFrames), klt, anchored, lost_anchors);
  EXPECT_LT(anchored, 0.15);
  EXPECT_LT(anchored, 0.25 * klt);
}

TEST(AnchoredRefiner, AnOccludedPatchLosesItsAnchorAndOneLeavingTheImageIsUnchecked) {
  const cv::Mat base = BaseFrame();
  ASSERT_FALSE(base.empty());
  const AnchoredRefiner refiner{AnchoredRefinerOptions{}};
  const std::vector<cv::Point2f> corners = Corners(base, 100);
  ASSERT_FALSE(corners.empty());
  int checked = 0;
  for (const cv::Point2f& p : corners) {
    const auto anchor = refiner.MakeAnchor(base, p);
    if (anchor == nullptr) continue;
    // Another part of the scene where the feature was: its anchor no longer matches.
    cv::Mat occluded = base.clone();
    const cv::Rect patch(static_cast<int>(p.x) - 10, static_cast<int>(p.y) - 10, 21, 21);
    const cv::Rect inside = patch & cv::Rect(0, 0, base.cols, base.rows);
    const cv::Rect source((inside.x + 200) % (base.cols - inside.width), (inside.y + 150) % (base.rows - inside.height),
                          inside.width, inside.height);
    base(source).copyTo(occluded(inside));
    AnchorWarp warp;
    cv::Point2f pixel = p;
    EXPECT_EQ(refiner.Refine(occluded, *anchor, &warp, &pixel), RefineOutcome::kAnchorLost) << p;
    EXPECT_EQ(pixel, p);  // KLT's answer stands
    ++checked;
  }
  EXPECT_GE(checked, 50);

  const auto anchor = refiner.MakeAnchor(base, corners[0]);
  ASSERT_NE(anchor, nullptr);
  AnchorWarp warp;
  cv::Point2f at_edge(2.5f, 100.f);
  EXPECT_EQ(refiner.Refine(base, *anchor, &warp, &at_edge), RefineOutcome::kUnchecked);
  EXPECT_EQ(at_edge, cv::Point2f(2.5f, 100.f));

  bool outside = true;
  EXPECT_EQ(refiner.MakeAnchor(cv::Mat(100, 100, CV_8UC1, cv::Scalar(90)), {50.f, 50.f}, &outside), nullptr);  // flat
  EXPECT_FALSE(outside);
  EXPECT_EQ(refiner.MakeAnchor(base, {3.f, 3.f}, &outside), nullptr);  // the patch leaves the image
  EXPECT_TRUE(outside);
}

TEST(AnchoredRefinerOptions, CheckNamesTheBadField) {
  EXPECT_TRUE(AnchoredRefinerOptions{}.Check().ok());
  auto field = [](auto&& edit) {
    AnchoredRefinerOptions o;
    edit(o);
    return ErrorField(o.Check());
  };
  EXPECT_EQ(field([](auto& o) { o.patch_px = 12; }), "tracker.anchor.patch_px");
  EXPECT_EQ(field([](auto& o) { o.max_iterations = 0; }), "tracker.anchor.max_iterations");
  EXPECT_EQ(field([](auto& o) { o.epsilon_px = 0.0; }), "tracker.anchor.epsilon_px");
  EXPECT_EQ(field([](auto& o) { o.min_zncc = 2.0; }), "tracker.anchor.min_zncc");
  EXPECT_EQ(field([](auto& o) { o.max_shift_px = std::nan(""); }), "tracker.anchor.max_shift_px");
  EXPECT_EQ(field([](auto& o) { o.min_scale = 1.0; }), "tracker.anchor.min_scale");
  EXPECT_EQ(field([](auto& o) { o.max_scale = INFINITY; }), "tracker.anchor.max_scale");
  EXPECT_EQ(field([](auto& o) { o.min_conditioning = 1.0; }), "tracker.anchor.min_conditioning");
}

}  // namespace
}  // namespace marrt
