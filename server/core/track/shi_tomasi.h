// Shi-Tomasi corners [SHI&TOMASI 1994] from a frame's shared derivatives: FeEx's default detector
// (thesis 4.3.1 / 5.3.1). The gradients are not computed here: they are the frame's
// FrameDerivatives (IGraC, thesis 4.2.6, computed once per frame and shared with the KLT
// pyramid and ShaCal). From them:
//   structure tensor  M = Σ_w [Ix² IxIy; IxIy Iy²] over a block_size × block_size window w (an
//                     unnormalised box filter, ICon's box kernel, reflected borders), summed
//                     exactly in integers (block_size <= 11 keeps it within int32);
//   response          its smaller eigenvalue λmin = (a + c) − sqrt((a − c)² + b²) with
//                     a = M₁₁/2, b = M₁₂, c = M₂₂/2, at every pixel;
//   corners           the pixels (1-pixel border excluded, mask set) whose λmin is a 3×3 local
//                     maximum and exceeds quality_level × the largest λmin under the mask,
//                     strongest first (ties: later in raster order first).
// That is cv::goodFeaturesToTrack's min-eigenvalue contract up to its minimum distance and
// count, which FeatureExtractor applies: for the same operator (Sobel 3x3, or Scharr as
// gradientSize CV_SCHARR) it finds OpenCV's corners at the very pixels; the pipeline's Scharr
// corners lie 86–90 % within 1 px of the Sobel ones FeEx took before (shi_tomasi_test.cc).
// Complexity: t = k_FeEx · P (three products, a separable box filter — b adds per pixel across, a
// sliding sum down —, one eigenvalue and one 3×3 comparison per pixel) + O(n log n) to rank the
// n local maxima.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace marrt {

// λmin of the structure tensor at every pixel of `dxdy` (CV_16SC2 (dx, dy) pairs, any scale),
// CV_32FC1, in the derivatives' squared units. block_size in [1, 11] (CHECKed).
cv::Mat MinEigenvalueImage(const cv::Mat& dxdy, int block_size);

// The corners above; `mask`: empty or CV_8UC1 of dxdy's size. quality_level in (0, 1).
std::vector<cv::Point2f> ShiTomasiCorners(const cv::Mat& dxdy, int block_size, double quality_level,
                                          const cv::Mat& mask);

}  // namespace marrt
