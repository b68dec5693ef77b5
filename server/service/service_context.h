// What every reactor of one server shares: configuration, the session registry, the counters,
// and the set of live Track streams (so that shutdown can end them).
#pragma once

#include <set>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "server/core/pipeline/pipeline_options.h"
#include "server/core/preprocess/pixel_format.h"
#include "server/service/calibration_store.h"
#include "server/service/service_metrics.h"
#include "server/service/session_registry.h"

namespace marrt {

class TrackReactor;
class IngestReactor;

struct ServiceOptions {
  int max_sessions = 16;
  ImageLimits image_limits;
  // Responses queued for a client that does not read; beyond it the oldest are dropped.
  int max_queued_responses = 256;
  PipelineOptions pipeline_defaults;
  absl::Status Check() const;
};

struct ServiceContext {
  explicit ServiceContext(const ServiceOptions& o) : options(o), registry(o.max_sessions) {}

  const ServiceOptions options;
  SessionRegistry registry;
  ServiceMetrics metrics;
  CalibrationStore calibrations;

  absl::Mutex streams_mu;
  std::set<TrackReactor*> streams ABSL_GUARDED_BY(streams_mu);
  std::set<IngestReactor*> ingests ABSL_GUARDED_BY(streams_mu);
  bool shutting_down ABSL_GUARDED_BY(streams_mu) = false;
};

}  // namespace marrt
