#include "tools/synth/procedural_texture.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "tools/synth/splitmix64.h"

namespace marrt::synth {
namespace {

constexpr double kPrimitivesPerSquareMetre = 90.0;
constexpr double kMinFeatureM = 0.012;
constexpr double kMaxFeatureM = 0.8;

cv::Scalar RandomColour(SplitMix64& rng) {
  if (rng.Bernoulli(0.45)) {
    const int g = rng.UniformInt(0, 255);
    return cv::Scalar(g, g, g);
  }
  return cv::Scalar(rng.UniformInt(0, 255), rng.UniformInt(0, 255), rng.UniformInt(0, 255));
}

cv::Point Pt(double x, double y) {
  return cv::Point(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
}

void FillRotatedRect(cv::Mat& img, double cx, double cy, double w, double h, double angle, const cv::Scalar& c) {
  const double ca = std::cos(angle), sa = std::sin(angle);
  const double dx[4] = {-0.5, 0.5, 0.5, -0.5}, dy[4] = {-0.5, -0.5, 0.5, 0.5};
  cv::Point pts[4];
  for (int k = 0; k < 4; ++k) {
    const double x = dx[k] * w, y = dy[k] * h;
    pts[k] = Pt(cx + ca * x - sa * y, cy + sa * x + ca * y);
  }
  cv::fillConvexPoly(img, pts, 4, c, cv::LINE_8);
}

// One primitive of about `s` texels across, centred at (cx, cy).
void DrawPrimitive(cv::Mat& img, SplitMix64& rng, double cx, double cy, double s) {
  const cv::Scalar colour = RandomColour(rng);
  const int thickness = std::max(1, static_cast<int>(std::lround(s * rng.Uniform(0.08, 0.22))));
  switch (rng.UniformInt(0, 9)) {
    case 0:
    case 1: {  // axis-aligned block
      const double aspect = rng.Uniform(0.3, 1.0);
      const bool wide = rng.Bernoulli(0.5);
      const double w = wide ? s : s * aspect, h = wide ? s * aspect : s;
      cv::rectangle(img, Pt(cx - w / 2, cy - h / 2), Pt(cx + w / 2, cy + h / 2), colour, cv::FILLED, cv::LINE_8);
      break;
    }
    case 2:
    case 3:  // rotated block
      FillRotatedRect(img, cx, cy, s, s * rng.Uniform(0.25, 1.0), rng.Uniform(0.0, CV_PI), colour);
      break;
    case 4:  // disc
      cv::circle(img, Pt(cx, cy), std::max(1, static_cast<int>(std::lround(s / 2))), colour, cv::FILLED, cv::LINE_8);
      break;
    case 5:  // ring
      cv::circle(img, Pt(cx, cy), std::max(1, static_cast<int>(std::lround(s / 2))), colour, thickness, cv::LINE_8);
      break;
    case 6: {  // thick line
      const double a = rng.Uniform(0.0, CV_PI), r = s / 2;
      cv::line(img, Pt(cx - r * std::cos(a), cy - r * std::sin(a)), Pt(cx + r * std::cos(a), cy + r * std::sin(a)),
               colour, thickness, cv::LINE_8);
      break;
    }
    case 7: {  // triangle
      cv::Point pts[3];
      for (auto& p : pts) p = Pt(cx + rng.Uniform(-s / 2, s / 2), cy + rng.Uniform(-s / 2, s / 2));
      cv::fillConvexPoly(img, pts, 3, colour, cv::LINE_8);
      break;
    }
    case 8: {  // cross
      const double a = rng.Uniform(0.0, CV_PI / 2), r = s / 2;
      for (double b : {a, a + CV_PI / 2}) {
        cv::line(img, Pt(cx - r * std::cos(b), cy - r * std::sin(b)), Pt(cx + r * std::cos(b), cy + r * std::sin(b)),
                 colour, thickness, cv::LINE_8);
      }
      break;
    }
    default: {  // small checkerboard, n x n cells
      const int n = rng.UniformInt(2, 4);
      const cv::Scalar other = RandomColour(rng);
      const double cell = s / n, x0 = cx - s / 2, y0 = cy - s / 2;
      for (int r = 0; r < n; ++r) {
        for (int c = 0; c < n; ++c) {
          cv::rectangle(img, Pt(x0 + c * cell, y0 + r * cell), Pt(x0 + (c + 1) * cell - 1, y0 + (r + 1) * cell - 1),
                        (r + c) % 2 == 0 ? colour : other, cv::FILLED, cv::LINE_8);
        }
      }
      break;
    }
  }
}

}  // namespace

cv::Mat PaintTexture(const TextureSpec& spec) {
  SplitMix64 rng(spec.seed);
  const int w = std::max(1, spec.width_px), h = std::max(1, spec.height_px);
  cv::Mat img(h, w, CV_8UC3, RandomColour(rng));

  const double min_side_m = std::min(w, h) * spec.texel_m;
  const double s_min = std::max(kMinFeatureM, 3.0 * spec.texel_m);
  const double s_max = std::max(1.5 * s_min, std::min(kMaxFeatureM, 0.8 * min_side_m));
  const double area_m2 = w * h * spec.texel_m * spec.texel_m;
  const int n = std::clamp(static_cast<int>(std::lround(area_m2 * kPrimitivesPerSquareMetre)), 12, 200000);

  std::vector<double> sizes_px(n);
  for (double& s : sizes_px) s = rng.LogUniform(s_min, s_max) / spec.texel_m;
  std::sort(sizes_px.begin(), sizes_px.end(), [](double a, double b) { return a > b; });  // large first
  for (double s : sizes_px) {
    const double cx = rng.Uniform(-0.3 * s, w + 0.3 * s), cy = rng.Uniform(-0.3 * s, h + 0.3 * s);
    DrawPrimitive(img, rng, cx, cy, s);
  }
  if (spec.shade != 1.0) img.convertTo(img, CV_8UC3, spec.shade);
  return img;
}

}  // namespace marrt::synth
