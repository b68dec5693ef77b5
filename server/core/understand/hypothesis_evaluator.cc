#include "server/core/understand/hypothesis_evaluator.h"

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {
// Cauchy costs stop growing at a residual 1000 thresholds away.
constexpr double kCauchyCapRatioSquared = 1e6;
}  // namespace

const char* CostFunctionName(CostFunction cost) {
  switch (cost) {
    case CostFunction::kInlierCount: return "inlier-count";
    case CostFunction::kMsac: return "msac";
    case CostFunction::kCauchy: return "cauchy";
  }
  return "unknown";
}

absl::Status HypothesisEvaluatorOptions::Check() const {
  if (!(inlier_threshold > 0.0) || !std::isfinite(inlier_threshold)) {
    return InvalidField("inlier_threshold", absl::StrCat("must be finite and > 0, got ", inlier_threshold));
  }
  if (!std::isfinite(inlier_threshold * inlier_threshold * kCauchyCapRatioSquared)) {
    return InvalidField("inlier_threshold", absl::StrCat("is too large to square: ", inlier_threshold));
  }
  switch (cost) {
    case CostFunction::kInlierCount:
    case CostFunction::kMsac:
    case CostFunction::kCauchy: return absl::OkStatus();
  }
  return InvalidField("cost", absl::StrCat("unknown cost function ", static_cast<int>(cost)));
}

HypothesisEvaluator::HypothesisEvaluator(const HypothesisEvaluatorOptions& options) : options_(options) {
  const absl::Status status = options.Check();
  CHECK(status.ok()) << status;
  squared_threshold_ = options.inlier_threshold * options.inlier_threshold;
  cauchy_cap_ = squared_threshold_ * kCauchyCapRatioSquared;
  cauchy_cap_cost_ = std::log1p(kCauchyCapRatioSquared);
  switch (options.cost) {
    case CostFunction::kInlierCount: outlier_cost_ = 1.0; break;
    case CostFunction::kMsac: outlier_cost_ = squared_threshold_; break;
    case CostFunction::kCauchy: outlier_cost_ = cauchy_cap_cost_; break;
  }
}

}  // namespace marrt
