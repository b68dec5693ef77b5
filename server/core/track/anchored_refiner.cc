#include "server/core/track/anchored_refiner.h"

#include <cmath>

#include <Eigen/Dense>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

// Bilinear sample of a CV_8UC1 image at (x, y), which the caller keeps inside [0, cols − 1) ×
// [0, rows − 1).
inline float SampleInside(const cv::Mat& image, float x, float y) {
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
  const uint8_t* r0 = image.ptr<uint8_t>(y0) + x0;
  const uint8_t* r1 = r0 + image.step[0];
  const float top = r0[0] + fx * (r0[1] - r0[0]);
  const float bottom = r1[0] + fx * (r1[1] - r1[0]);
  return top + fy * (bottom - top);
}

// Whether the patch of half-side h under `linear` at `centre` lies inside the image (its corners
// do: the warp is affine).
bool PatchInside(const cv::Mat& image, int h, const Eigen::Matrix2d& linear, const Eigen::Vector2d& centre) {
  const double reach_x = h * (std::abs(linear(0, 0)) + std::abs(linear(0, 1)));
  const double reach_y = h * (std::abs(linear(1, 0)) + std::abs(linear(1, 1)));
  return centre.x() - reach_x >= 0.0 && centre.y() - reach_y >= 0.0 && centre.x() + reach_x < image.cols - 1 &&
         centre.y() + reach_y < image.rows - 1;
}

}  // namespace

absl::Status AnchoredRefinerOptions::Check() const {
  if (patch_px < 5 || patch_px > 31 || patch_px % 2 == 0) {
    return InvalidField("tracker.anchor.patch_px", "must be odd and in [5, 31]");
  }
  if (max_iterations < 1 || max_iterations > 50) {
    return InvalidField("tracker.anchor.max_iterations", "must lie in [1, 50]");
  }
  if (!(epsilon_px > 0.0)) return InvalidField("tracker.anchor.epsilon_px", "must be positive");
  if (!(min_zncc >= -1.0 && min_zncc <= 1.0)) return InvalidField("tracker.anchor.min_zncc", "must lie in [-1, 1]");
  if (!(max_shift_px > 0.0)) return InvalidField("tracker.anchor.max_shift_px", "must be positive");
  if (!(min_scale > 0.0 && min_scale < 1.0)) return InvalidField("tracker.anchor.min_scale", "must lie in (0, 1)");
  if (!(max_scale > 1.0 && std::isfinite(max_scale))) {
    return InvalidField("tracker.anchor.max_scale", "must be finite and above 1");
  }
  if (!(min_conditioning >= 0.0 && min_conditioning < 1.0)) {
    return InvalidField("tracker.anchor.min_conditioning", "must lie in [0, 1)");
  }
  return absl::OkStatus();
}

std::shared_ptr<const TrackAnchor> AnchoredRefiner::MakeAnchor(const cv::Mat& image, cv::Point2f at,
                                                               bool* outside) const {
  const int side = options_.patch_px, h = side / 2, wide = side + 2;
  // The patch with a one-pixel rim for the central differences.
  const bool inside = PatchInside(image, h + 1, Eigen::Matrix2d::Identity(), Eigen::Vector2d(at.x, at.y));
  if (outside != nullptr) *outside = !inside;
  if (!inside) return nullptr;
  std::vector<float> raw(static_cast<size_t>(wide) * wide);
  for (int y = 0; y < wide; ++y) {
    for (int x = 0; x < wide; ++x) {
      raw[static_cast<size_t>(y) * wide + x] =
          SampleInside(image, at.x + static_cast<float>(x - h - 1), at.y + static_cast<float>(y - h - 1));
    }
  }
  double sum = 0.0, sum2 = 0.0;
  for (int y = 1; y <= side; ++y) {
    for (int x = 1; x <= side; ++x) {
      const double v = raw[static_cast<size_t>(y) * wide + x];
      sum += v;
      sum2 += v * v;
    }
  }
  const double n = static_cast<double>(side) * side;
  const double mean = sum / n, var = sum2 / n - mean * mean;
  if (!(var > 1e-3)) return nullptr;
  const double inv_std = 1.0 / std::sqrt(var);

  auto anchor = std::make_shared<TrackAnchor>();
  anchor->side = side;
  anchor->pixels.resize(TrackAnchor::kStride * static_cast<size_t>(n));
  anchor->sum_steepest.setZero();
  anchor->sum_steepest_value.setZero();
  Eigen::Matrix<double, 6, 6> hessian = Eigen::Matrix<double, 6, 6>::Zero();
  float* out = anchor->pixels.data();
  for (int y = 0; y < side; ++y) {
    for (int x = 0; x < side; ++x, out += TrackAnchor::kStride) {
      const float* c = &raw[static_cast<size_t>(y + 1) * wide + x + 1];
      const double value = (c[0] - mean) * inv_std;
      const double gx = 0.5 * (c[1] - c[-1]) * inv_std;
      const double gy = 0.5 * (c[wide] - c[-wide]) * inv_std;
      const double u = x - h, v = y - h;
      Eigen::Matrix<double, 6, 1> sd;
      sd << gx * u, gx * v, gy * u, gy * v, gx, gy;
      hessian.noalias() += sd * sd.transpose();
      anchor->sum_steepest += sd;
      anchor->sum_steepest_value += sd * value;
      for (int j = 0; j < 6; ++j) out[j] = static_cast<float>(sd[j]);
      out[6] = static_cast<float>(value);
      out[7] = 1.f;
    }
  }
  // The patch must pin its shape as well as its position (min_conditioning).
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(hessian, Eigen::EigenvaluesOnly);
  if (!(eig.eigenvalues()[0] > options_.min_conditioning * eig.eigenvalues()[5])) return nullptr;
  anchor->inverse_hessian = hessian.inverse();
  return anchor;
}

RefineOutcome AnchoredRefiner::Refine(const cv::Mat& image, const TrackAnchor& anchor, AnchorWarp* warp,
                                      cv::Point2f* pixel) const {
  const int side = anchor.side, h = side / 2;
  const double n = static_cast<double>(side) * side;
  Eigen::Matrix2d linear = warp->linear;
  const Eigen::Vector2d klt(pixel->x, pixel->y);
  Eigen::Vector2d centre = klt;
  double zncc = -1.0;
  for (int it = 0; it < options_.max_iterations; ++it) {
    if (!PatchInside(image, h, linear, centre)) {
      return it == 0 ? RefineOutcome::kUnchecked : RefineOutcome::kAnchorLost;
    }
    // One pass: Σ I, Σ I², Σ I·T and Σ sd·I over the warped patch.
    const float ax = static_cast<float>(linear(0, 0)), ay = static_cast<float>(linear(1, 0));
    const float bx = static_cast<float>(linear(0, 1)), by = static_cast<float>(linear(1, 1));
    float sums[TrackAnchor::kStride] = {};  // Σ sd·I (6), Σ T·I, Σ I
    float s2 = 0.f;
    const float* t = anchor.pixels.data();
    for (int y = -h; y <= h; ++y) {
      float px = static_cast<float>(centre.x()) - h * ax + y * bx;
      float py = static_cast<float>(centre.y()) - h * ay + y * by;
      for (int x = -h; x <= h; ++x, px += ax, py += ay, t += TrackAnchor::kStride) {
        const float v = SampleInside(image, px, py);
        s2 += v * v;
        for (int j = 0; j < TrackAnchor::kStride; ++j) sums[j] += t[j] * v;
      }
    }
    const float* sd = sums;
    const double s1 = sums[7], st = sums[6];
    const double mean = s1 / n, var = s2 / n - mean * mean;
    if (!(var > 1e-3)) return RefineOutcome::kAnchorLost;  // flat where the feature was
    const double inv_std = 1.0 / std::sqrt(var);
    // Both patches normalised: ZNCC = Σ Î·T / n, and Σ T = 0.
    zncc = inv_std * st / n;
    Eigen::Matrix<double, 6, 1> b;
    for (int j = 0; j < 6; ++j) b[j] = inv_std * (sd[j] - mean * anchor.sum_steepest[j]) - anchor.sum_steepest_value[j];
    const Eigen::Matrix<double, 6, 1> dp = anchor.inverse_hessian * b;
    Eigen::Matrix2d step;
    step << 1.0 + dp[0], dp[1], dp[2], 1.0 + dp[3];
    if (!(std::abs(step.determinant()) > 1e-3)) return RefineOutcome::kAnchorLost;
    // Inverse compositional: W(u) ← W(W(u; Δp)⁻¹).
    linear = linear * step.inverse();
    const Eigen::Vector2d moved = linear * Eigen::Vector2d(dp[4], dp[5]);
    centre -= moved;
    if (!moved.allFinite() || !linear.allFinite()) return RefineOutcome::kAnchorLost;
    if (moved.norm() < options_.epsilon_px) break;
  }
  // The correlation is that of the last patch sampled, a step short of the final warp.
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(linear);
  const Eigen::Vector2d& s = svd.singularValues();
  if (zncc < options_.min_zncc || (centre - klt).norm() > options_.max_shift_px || s[0] > options_.max_scale ||
      s[1] < options_.min_scale) {
    return RefineOutcome::kAnchorLost;
  }
  warp->linear = linear;
  *pixel = cv::Point2f(static_cast<float>(centre.x()), static_cast<float>(centre.y()));
  return RefineOutcome::kRefined;
}

}  // namespace marrt
