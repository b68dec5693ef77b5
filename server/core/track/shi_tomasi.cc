#include "server/core/track/shi_tomasi.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <functional>
#include <vector>

#include <glog/logging.h>
#include <opencv2/core/hal/hal.hpp>
#include <opencv2/imgproc.hpp>

namespace marrt {
namespace {

// A product of two derivatives of an 8-bit image is at most 4080² = 16 646 400 in magnitude, so a
// window of up to 11 × 11 = 121 of them sums below 2^31: the tensor is exact in int32.
constexpr int kMaxBlock = 11;

// The box window of cv::boxFilter (anchor at the centre): offsets -before .. +after.
struct Window {
  int before, after;
  explicit Window(int size) : before(size / 2), after(size - 1 - size / 2) {}
};

// out[x] = in[x] + ... + in[x + size - 1] for x < cols (a short window: `size` vectorised passes).
void WindowSums(const int32_t* __restrict__ in, int cols, int size, int32_t* __restrict__ out) {
  for (int x = 0; x < cols; ++x) out[x] = in[x];
  for (int k = 1; k < size; ++k) {
    for (int x = 0; x < cols; ++x) out[x] += in[x + k];
  }
}

// Horizontal window sums of the three tensor products of every row, planar per row:
// [Σ dx² | Σ dx·dy | Σ dy²], int32 (exact: see kMaxBlock).
cv::Mat HorizontalSums(const cv::Mat& dxdy, const Window& w) {
  const int rows = dxdy.rows, cols = dxdy.cols, size = w.before + w.after + 1;
  cv::Mat sums(rows, 3 * cols, CV_32S);
  // A row of products with `before` and `after` reflected entries around it.
  const int extended = cols + size - 1;
  std::vector<int32_t> products(3 * static_cast<size_t>(extended));
  int32_t* __restrict__ xx = products.data();
  int32_t* __restrict__ xy = xx + extended;
  int32_t* __restrict__ yy = xy + extended;
  std::vector<int> border;  // extended index -> column, for the reflected entries
  border.reserve(extended);
  for (int i = 0; i < extended; ++i)
    border.push_back(cv::borderInterpolate(i - w.before, cols, cv::BORDER_REFLECT_101));
  for (int y = 0; y < rows; ++y) {
    const int16_t* __restrict__ g = dxdy.ptr<int16_t>(y);
    for (int x = 0; x < cols; ++x) {
      const int32_t dx = g[2 * x], dy = g[2 * x + 1];
      xx[w.before + x] = dx * dx;
      xy[w.before + x] = dx * dy;
      yy[w.before + x] = dy * dy;
    }
    for (int i = 0; i < extended; ++i) {
      if (i >= w.before && i < w.before + cols) continue;
      const int from = w.before + border[i];
      xx[i] = xx[from];
      xy[i] = xy[from];
      yy[i] = yy[from];
    }
    int32_t* s = sums.ptr<int32_t>(y);
    WindowSums(xx, cols, size, s);
    WindowSums(xy, cols, size, s + cols);
    WindowSums(yy, cols, size, s + 2 * cols);
  }
  return sums;
}

}  // namespace

cv::Mat MinEigenvalueImage(const cv::Mat& dxdy, int block_size) {
  CHECK(dxdy.type() == CV_16SC2 && !dxdy.empty());
  CHECK(block_size >= 1 && block_size <= kMaxBlock) << block_size;
  const int rows = dxdy.rows, cols = dxdy.cols;
  const Window w(block_size);
  const cv::Mat sums = HorizontalSums(dxdy, w);
  // Vertical window sums, slid down the rows (exact in integers, so taking away the leaving row
  // and adding the entering one loses nothing; in that order no partial sum exceeds a window's),
  // and the eigenvalue of each row from them.
  std::vector<int32_t> tensor(3 * static_cast<size_t>(cols), 0);
  int32_t* __restrict__ m11 = tensor.data();
  int32_t* __restrict__ m12 = m11 + cols;
  int32_t* __restrict__ m22 = m12 + cols;
  auto add_row = [&](int y, int sign) {
    const int32_t* __restrict__ s = sums.ptr<int32_t>(cv::borderInterpolate(y, rows, cv::BORDER_REFLECT_101));
    for (int i = 0; i < 3 * cols; ++i) m11[i] += sign * s[i];
  };
  for (int k = -w.before; k <= w.after; ++k) add_row(k, +1);
  cv::Mat eigen(rows, cols, CV_32FC1);
  std::vector<float> half_trace(cols), root(cols);
  for (int y = 0; y < rows; ++y) {
    if (y > 0) {
      add_row(y - 1 - w.before, -1);
      add_row(y + w.after, +1);
    }
    // λmin = (a + c) − sqrt((a − c)² + b²), a = M11 / 2, b = M12, c = M22 / 2.
    for (int x = 0; x < cols; ++x) {
      const float a = 0.5f * static_cast<float>(m11[x]), b = static_cast<float>(m12[x]),
                  c = 0.5f * static_cast<float>(m22[x]);
      half_trace[x] = a + c;
      root[x] = (a - c) * (a - c) + b * b;
    }
    cv::hal::sqrt32f(root.data(), root.data(), cols);
    float* __restrict__ e = eigen.ptr<float>(y);
    for (int x = 0; x < cols; ++x) e[x] = half_trace[x] - root[x];
  }
  return eigen;
}

std::vector<cv::Point2f> ShiTomasiCorners(const cv::Mat& dxdy, int block_size, double quality_level,
                                          const cv::Mat& mask) {
  CHECK(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == dxdy.size()));
  const cv::Mat eigen = MinEigenvalueImage(dxdy, block_size);
  double max_value = 0.0;
  cv::minMaxLoc(eigen, nullptr, &max_value, nullptr, nullptr, mask);
  // Only a positive response is a corner (λmin >= 0 but for rounding).
  const float threshold = static_cast<float>(std::max(0.0, max_value * quality_level));

  // 3×3 local maxima (a plateau keeps all its pixels) above the threshold: a pixel is one when it
  // equals the maximum of its neighbourhood, taken as the maximum over three rows of the
  // horizontal maxima of three. The test runs branch-free over a row into flags; the few set
  // ones are then picked out eight at a time.
  const int rows = eigen.rows, cols = eigen.cols;
  // (λmin, raster index) as one key that sorts like the pair: λmin > threshold >= 0 is a positive
  // float, whose bits order as an unsigned integer does; a sort of integers is about twice as
  // fast as one of pairs.
  std::vector<uint64_t> maxima;
  if (rows >= 3 && cols >= 3) {
    std::vector<float> buffer(3 * static_cast<size_t>(cols));
    std::vector<uint8_t> flags(static_cast<size_t>(cols) + 8, 0);
    auto horizontal_max = [&](int y) {
      float* __restrict__ out = buffer.data() + static_cast<size_t>(y % 3) * cols;
      const float* __restrict__ e = eigen.ptr<float>(y);
      for (int x = 1; x < cols - 1; ++x) out[x] = std::max(std::max(e[x - 1], e[x]), e[x + 1]);
    };
    horizontal_max(0);
    horizontal_max(1);
    for (int y = 1; y < rows - 1; ++y) {
      horizontal_max(y + 1);
      const float* __restrict__ up = buffer.data() + static_cast<size_t>((y - 1) % 3) * cols;
      const float* __restrict__ mid = buffer.data() + static_cast<size_t>(y % 3) * cols;
      const float* __restrict__ down = buffer.data() + static_cast<size_t>((y + 1) % 3) * cols;
      const float* __restrict__ e = eigen.ptr<float>(y);
      uint8_t* __restrict__ f = flags.data();
      for (int x = 1; x < cols - 1; ++x) {
        const float v = e[x];
        f[x] = static_cast<uint8_t>((v > threshold) & (v >= std::max(std::max(up[x], mid[x]), down[x])));
      }
      const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(y);
      for (int x0 = 0; x0 < cols - 1; x0 += 8) {
        uint64_t word;
        std::memcpy(&word, f + x0, sizeof(word));
        if (word == 0) continue;
        for (int x = std::max(x0, 1); x < std::min(x0 + 8, cols - 1); ++x) {
          if (!f[x] || (m && !m[x])) continue;
          uint32_t bits;
          std::memcpy(&bits, &e[x], sizeof(bits));
          maxima.push_back((static_cast<uint64_t>(bits) << 32) | static_cast<uint32_t>(y * cols + x));
        }
      }
    }
  }
  // Strongest first; equal ones later in raster order first (as cv::goodFeaturesToTrack).
  std::sort(maxima.begin(), maxima.end(), std::greater<uint64_t>());
  std::vector<cv::Point2f> corners;
  corners.reserve(maxima.size());
  for (const uint64_t key : maxima) {
    const int index = static_cast<int>(key & 0xffffffffu);
    const int row = index / cols, column = index % cols;
    corners.emplace_back(static_cast<float>(column), static_cast<float>(row));
  }
  return corners;
}

}  // namespace marrt
