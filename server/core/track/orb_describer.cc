#include "server/core/track/orb_describer.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core/hal/hal.hpp>
#include <opencv2/features2d.hpp>

namespace marrt {
namespace {

constexpr int kPatchSize = 31;
constexpr int kHalfPatch = kPatchSize / 2;

// The orientation ORB gives a corner: the angle of the intensity centroid of the disc of radius
// 15 around it, degrees in [0, 360).
float IntensityCentroidAngle(const cv::Mat& gray, cv::Point center) {
  double m01 = 0.0, m10 = 0.0;
  for (int dy = -kHalfPatch; dy <= kHalfPatch; ++dy) {
    const uchar* row = gray.ptr<uchar>(center.y + dy);
    const int span = static_cast<int>(std::sqrt(static_cast<double>(kHalfPatch * kHalfPatch - dy * dy)));
    for (int dx = -span; dx <= span; ++dx) {
      const double v = row[center.x + dx];
      m10 += dx * v;
      m01 += dy * v;
    }
  }
  float angle = static_cast<float>(std::atan2(m01, m10) * 180.0 / M_PI);
  if (angle < 0.f) angle += 360.f;
  return angle;
}

}  // namespace

OrbFeatures DescribePoints(const cv::Mat& gray, const std::vector<cv::Point2f>& points, std::vector<int>* kept) {
  OrbFeatures out;
  if (kept != nullptr) kept->clear();
  // The rotated BRIEF pattern reaches ~√2 · 15 px from the centre; ORB's own border is 31 px.
  const int border = kPatchSize;
  std::vector<cv::KeyPoint> keypoints;
  std::vector<int> index;
  for (size_t i = 0; i < points.size(); ++i) {
    const cv::Point c(cvRound(points[i].x), cvRound(points[i].y));
    if (c.x < border || c.y < border || c.x >= gray.cols - border || c.y >= gray.rows - border) continue;
    keypoints.emplace_back(points[i], static_cast<float>(kPatchSize), IntensityCentroidAngle(gray, c), 0.f, 0);
    index.push_back(static_cast<int>(i));
  }
  if (keypoints.empty()) return out;
  const cv::Ptr<cv::ORB> orb =
      cv::ORB::create(static_cast<int>(keypoints.size()), 1.2f, 1, border, 0, 2, cv::ORB::HARRIS_SCORE, kPatchSize);
  std::vector<cv::KeyPoint> described = keypoints;
  orb->compute(gray, described, out.descriptors);
  // compute() may drop keypoints; map the survivors back by position.
  size_t j = 0;
  for (size_t k = 0; k < described.size(); ++k) {
    while (j < keypoints.size() && cv::norm(keypoints[j].pt - described[k].pt) > 1e-3f) ++j;
    if (j == keypoints.size()) break;
    out.points.push_back(keypoints[j].pt);
    if (kept != nullptr) kept->push_back(index[j]);
    ++j;
  }
  if (out.points.size() != static_cast<size_t>(out.descriptors.rows)) {  // defensive: never misalign
    out.points.clear();
    out.descriptors.release();
    if (kept != nullptr) kept->clear();
  }
  return out;
}

std::vector<DescriptorMatch> MatchDescriptors(const cv::Mat& query, const cv::Mat& train, int max_distance,
                                              double ratio) {
  std::vector<DescriptorMatch> matches;
  if (query.empty() || train.empty()) return matches;
  std::vector<DescriptorMatch> best_of_train(train.rows, DescriptorMatch{-1, -1, 1 << 30});
  for (int q = 0; q < query.rows; ++q) {
    int best = 1 << 30, second = 1 << 30, best_t = -1;
    const uchar* qd = query.ptr<uchar>(q);
    for (int t = 0; t < train.rows; ++t) {
      const int d = cv::hal::normHamming(qd, train.ptr<uchar>(t), query.cols);
      if (d < best) {
        second = best;
        best = d;
        best_t = t;
      } else if (d < second) {
        second = d;
      }
    }
    if (best_t < 0 || best > max_distance || best > ratio * second) continue;
    if (best < best_of_train[best_t].distance) best_of_train[best_t] = DescriptorMatch{q, best_t, best};
  }
  for (const DescriptorMatch& m : best_of_train) {
    if (m.query >= 0) matches.push_back(m);
  }
  return matches;
}

}  // namespace marrt
