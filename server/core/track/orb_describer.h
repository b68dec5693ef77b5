// ORB descriptors for the Tracker's keyframes and for relocalisation (thesis 4.3.2, FeaM's
// descriptor side; E. Rublee et al., "ORB: an efficient alternative to SIFT or SURF", ICCV 2011):
// 256-bit rotated BRIEF descriptors of 31×31 patches, oriented by the patch's intensity centroid.
// Keyframes describe the corners they already track (their map points), so a later frame can
// match its own ORB corners against them when KLT has lost the scene (relocalisation) or for a
// second camera joining the session; matching is by Hamming distance with Lowe's ratio test.
// Complexity: O(n) per described point (a fixed 31×31 patch), O(n·m) to match n against m.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace marrt {

struct OrbFeatures {
  std::vector<cv::Point2f> points;
  cv::Mat descriptors;  // CV_8U, one 32-byte row per point
};

// Describes the given points of an 8-bit grey image. Points too close to the border for a
// patch are left out; `kept` (if given) receives the input index of every described point.
OrbFeatures DescribePoints(const cv::Mat& gray, const std::vector<cv::Point2f>& points, std::vector<int>* kept);

struct DescriptorMatch {
  int query = 0;  // row in the query descriptors
  int train = 0;  // row in the train descriptors
  int distance = 0;
};

// Nearest train descriptor of every query descriptor with Hamming distance <= max_distance and
// at most `ratio` times the second nearest's (Lowe's test), each train row used at most once.
std::vector<DescriptorMatch> MatchDescriptors(const cv::Mat& query, const cv::Mat& train, int max_distance = 64,
                                              double ratio = 0.8);

}  // namespace marrt
