#include "server/core/preprocess/shot_boundary_detector.h"

#include <cmath>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include "server/core/preprocess/input_checks.h"
#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"

namespace marrt {

absl::Status ShotBoundaryDetectorOptions::Check() const {
  if (thumbnail_width < 8 || thumbnail_width > 512) return InvalidField("thumbnail_width", "must be in [8, 512]");
  if (thumbnail_height < 8 || thumbnail_height > 512) return InvalidField("thumbnail_height", "must be in [8, 512]");
  if (histogram_bins < 8 || histogram_bins > 256) return InvalidField("histogram_bins", "must be in [8, 256]");
  if (!(max_ncc >= -1.0 && max_ncc <= 1.0)) return InvalidField("max_ncc", "must be in [-1, 1]");
  if (!(min_histogram_distance >= 0.0 && min_histogram_distance <= 1.0)) {
    return InvalidField("min_histogram_distance", "must be in [0, 1]");
  }
  return absl::OkStatus();
}

double NormalisedCrossCorrelation(const cv::Mat& a, const cv::Mat& b) {
  CHECK(a.size() == b.size() && a.type() == CV_32FC1 && b.type() == CV_32FC1);
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(a, ma, sa);
  cv::meanStdDev(b, mb, sb);
  constexpr double kFlat = 1e-6;
  if (sa[0] < kFlat && sb[0] < kFlat) return 1.0;
  if (sa[0] < kFlat || sb[0] < kFlat) return 0.0;
  const cv::Mat za = a - ma[0], zb = b - mb[0];
  return za.dot(zb) / (static_cast<double>(a.total()) * sa[0] * sb[0]);
}

ShotBoundaryDetector::ShotBoundaryDetector(const ShotBoundaryDetectorOptions& options) : options_(options) {
  const absl::Status status = options.Check();
  CHECK(status.ok()) << status;
}

void ShotBoundaryDetector::Reset() {
  previous_thumbnail_.release();
  previous_histogram_.release();
}

absl::StatusOr<ShotBoundaryReport> ShotBoundaryDetector::Process(const cv::Mat& gray) {
  if (absl::Status s = RequireGray8(gray, "image"); !s.ok()) return s;
  Stopwatch watch;
  cv::Mat small, thumbnail;
  cv::resize(gray, small, cv::Size(options_.thumbnail_width, options_.thumbnail_height), 0, 0, cv::INTER_AREA);
  small.convertTo(thumbnail, CV_32F);
  cv::Mat histogram;
  const int channels[] = {0};
  const int bins[] = {options_.histogram_bins};
  const float range[] = {0.f, 256.f};
  const float* ranges[] = {range};
  cv::calcHist(&gray, 1, channels, cv::Mat(), histogram, 1, bins, ranges);
  histogram /= static_cast<double>(gray.total());

  ShotBoundaryReport report;
  if (previous_thumbnail_.empty()) {
    report.first_frame = true;
  } else {
    report.ncc = NormalisedCrossCorrelation(previous_thumbnail_, thumbnail);
    report.histogram_distance = cv::compareHist(previous_histogram_, histogram, cv::HISTCMP_BHATTACHARYYA);
    report.cut = report.ncc < options_.max_ncc && report.histogram_distance > options_.min_histogram_distance;
  }
  previous_thumbnail_ = thumbnail;
  previous_histogram_ = histogram;
  report.micros = watch.ElapsedMicros();
  return report;
}

}  // namespace marrt
