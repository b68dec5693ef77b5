#include "server/core/understand/robust_report.h"

namespace marrt {

const char* RobustStopName(RobustStop stop) {
  switch (stop) {
    case RobustStop::kConverged: return "converged";
    case RobustStop::kMaxIterations: return "max-iterations";
    case RobustStop::kHypothesesExhausted: return "hypotheses-exhausted";
    case RobustStop::kObservationsExhausted: return "observations-exhausted";
    case RobustStop::kTimeBudget: return "time-budget";
    case RobustStop::kNoHypothesis: return "no-hypothesis";
  }
  return "unknown";
}

}  // namespace marrt
