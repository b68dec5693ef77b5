// What every reactor of one server shares: configuration, the session registry, the counters,
// and the set of live Track streams (so that shutdown can end them).
#pragma once

#include <memory>
#include <set>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "media/pixel_format.h"
#include "media/source_policy.h"
#include "server/core/pipeline/pipeline_options.h"
#include "server/service/auth_tokens.h"
#include "server/service/calibration_store.h"
#include "server/service/capacity_guard.h"
#include "server/service/service_metrics.h"
#include "server/service/session_config_proto.h"
#include "server/service/session_registry.h"
#include "server/service/tracking_executor.h"

namespace marrt {

class TrackReactor;
class IngestReactor;
class CalibrateReactor;

struct ServiceOptions {
  int max_sessions = 16;            // Track and Ingest sessions together (--max-sessions)
  int max_cameras_per_session = 4;  // streams in one session, the creator's included
  int max_calibrations = 2;         // Calibrate streams at once (each holds a worker thread)
  // Threads that track every session's frames (tracking_executor.h, --tracking-threads); 0: the
  // cores the server may use.
  int tracking_threads = 0;
  static constexpr int kMaxTrackingThreads = 256;
  CapacityGuardOptions capacity;  // admission by the measured CPU load (--max-cpu-load)
  OpenLimits limits;              // what one open may ask for (frame size, models, meshes)
  // Frames one stream may send per second; faster ones are answered DROPPED (RATE_LIMITED).
  // A second's worth may come in a burst. 0: no limit.
  double max_fps_per_session = 240.0;
  // What Ingest may open (closed by default: network sources only).
  SourcePolicy ingest_policy;
  // Bearer tokens every marrt.v1.MarrtService rpc must carry; null: none needed.
  std::shared_ptr<const TokenTable> tokens;
  // A Track or Calibrate stream that sends nothing for this long ends with DEADLINE_EXCEEDED
  // and frees its slot (Ingest streams send nothing by design and are exempt); a stream whose
  // client takes no response for this long is cancelled. 0: never.
  double idle_timeout_s = 30.0;
  // Responses queued for a client that does not read; beyond it the oldest are dropped.
  int max_queued_responses = 256;
  PipelineOptions pipeline_defaults;
  // This server's name among replicas (SessionStarted.server_id, --server-id).
  std::string server_id = "marrt-server";
  absl::Status Check() const;
};

// Who opened a stream: the token's principal ("" without tokens) and the peer address.
struct Caller {
  std::string principal;
  std::string peer;
};

// "session=… camera=… peer=… [principal=…]": what every log line about a stream starts with
// (the JSON log format turns these into fields).
std::string LogTag(const std::string& session_id, const std::string& camera_id, const Caller& caller);

struct ServiceContext {
  explicit ServiceContext(const ServiceOptions& o)
      : tracking(TrackingThreads(o.tracking_threads)),
        options(o),
        registry(o.max_sessions, o.max_cameras_per_session),
        capacity(o.capacity) {}

  // First, so that it is the last to go: the sessions' workers run on it.
  TrackingExecutor tracking;
  const ServiceOptions options;
  SessionRegistry registry;
  CapacityGuard capacity;
  ServiceMetrics metrics;
  CalibrationStore calibrations;

  absl::Mutex streams_mu;
  std::set<TrackReactor*> streams ABSL_GUARDED_BY(streams_mu);
  std::set<IngestReactor*> ingests ABSL_GUARDED_BY(streams_mu);
  std::set<CalibrateReactor*> calibrate_reactors ABSL_GUARDED_BY(streams_mu);
  bool shutting_down ABSL_GUARDED_BY(streams_mu) = false;
  int calibrate_streams ABSL_GUARDED_BY(streams_mu) = 0;
};

}  // namespace marrt
