#include "server/core/preprocess/deinterlacer.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"

namespace marrt {
namespace {

absl::Status CheckImage(const cv::Mat& image, const char* field) {
  if (image.empty()) return InvalidField(field, "is empty");
  if (image.type() != CV_8UC1 && image.type() != CV_8UC3) {
    return InvalidField(field, absl::StrCat("must be CV_8UC1 or CV_8UC3, got type ", image.type()));
  }
  if (image.rows < 2) return InvalidField(field, "needs at least 2 rows to hold two fields");
  return absl::OkStatus();
}

// Rebuilds the other field's rows (those with y % 2 != parity) of `out` in place.
double RebuildOtherField(cv::Mat& out, int parity, const DeinterlacerOptions& options) {
  const int rows = out.rows;
  const int n = out.cols * out.channels();
  const int channels = out.channels();
  int64_t interpolated = 0, total = 0;
  if (options.method == DeinterlaceMethod::kLinearBlend) {
    const cv::Mat woven = out.clone();
    for (int y = 0; y < rows; ++y) {
      const uint8_t* a = woven.ptr<uint8_t>(std::max(y - 1, 0));
      const uint8_t* c = woven.ptr<uint8_t>(y);
      const uint8_t* b = woven.ptr<uint8_t>(std::min(y + 1, rows - 1));
      uint8_t* o = out.ptr<uint8_t>(y);
      for (int i = 0; i < n; ++i) o[i] = static_cast<uint8_t>((a[i] + 2 * c[i] + b[i] + 2) / 4);
    }
    return 1.0;
  }
  for (int y = 0; y < rows; ++y) {
    if (y % 2 == parity) continue;
    const int ya = y - 1 >= 0 ? y - 1 : y + 1;  // current-field rows are the neighbours of y
    const int yb = y + 1 < rows ? y + 1 : y - 1;
    const uint8_t* a = out.ptr<uint8_t>(ya);
    const uint8_t* b = out.ptr<uint8_t>(yb);
    uint8_t* o = out.ptr<uint8_t>(y);
    switch (options.method) {
      case DeinterlaceMethod::kWeave: break;
      case DeinterlaceMethod::kBob:
        std::copy(a, a + n, o);
        interpolated += out.cols;
        break;
      case DeinterlaceMethod::kMotionAdaptive:
        for (int x = 0; x < out.cols; ++x) {
          bool moving = false;
          for (int c = 0; c < channels; ++c) {
            const int i = x * channels + c;
            const int lo = std::min(a[i], b[i]) - options.motion_threshold;
            const int hi = std::max(a[i], b[i]) + options.motion_threshold;
            if (o[i] < lo || o[i] > hi) moving = true;
          }
          if (moving) {
            for (int c = 0; c < channels; ++c) {
              const int i = x * channels + c;
              o[i] = static_cast<uint8_t>((a[i] + b[i] + 1) / 2);
            }
            ++interpolated;
          }
        }
        break;
      case DeinterlaceMethod::kLinearBlend: break;  // handled above
    }
    total += out.cols;
  }
  return total > 0 ? static_cast<double>(interpolated) / static_cast<double>(total) : 0.0;
}

}  // namespace

const char* DeinterlaceMethodName(DeinterlaceMethod method) {
  switch (method) {
    case DeinterlaceMethod::kWeave: return "weave";
    case DeinterlaceMethod::kBob: return "bob";
    case DeinterlaceMethod::kLinearBlend: return "linear_blend";
    case DeinterlaceMethod::kMotionAdaptive: return "motion_adaptive";
  }
  return "unknown";
}

absl::Status DeinterlacerOptions::Check() const {
  if (motion_threshold < 0 || motion_threshold > 255) return InvalidField("motion_threshold", "must be in [0, 255]");
  return absl::OkStatus();
}

absl::StatusOr<DeinterlaceResult> Deinterlace(const cv::Mat& interlaced, const DeinterlacerOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (absl::Status s = CheckImage(interlaced, "image"); !s.ok()) return s;
  Stopwatch watch;
  DeinterlaceResult result;
  result.image = interlaced.clone();
  const int parity = options.field_order == FieldOrder::kTopFieldFirst ? 0 : 1;
  result.report.method = options.method;
  result.report.interpolated_fraction = RebuildOtherField(result.image, parity, options);
  result.report.micros = watch.ElapsedMicros();
  return result;
}

absl::StatusOr<cv::Mat> WeaveFields(const cv::Mat& first, const cv::Mat& second, FieldOrder order) {
  if (absl::Status s = CheckImage(first, "first"); !s.ok()) return s;
  if (absl::Status s = CheckImage(second, "second"); !s.ok()) return s;
  if (first.size() != second.size() || first.type() != second.type()) {
    return InvalidField("second", "must have the size and type of first");
  }
  const int parity = order == FieldOrder::kTopFieldFirst ? 0 : 1;
  cv::Mat out = first.clone();
  for (int y = 0; y < out.rows; ++y) {
    if (y % 2 != parity) second.row(y).copyTo(out.row(y));
  }
  return out;
}

}  // namespace marrt
