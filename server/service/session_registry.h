// The sessions a server holds: ids, their cameras, and the --max-sessions limit. A session is
// created by the first stream that opens it; several cameras (streams) may share it.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "server/core/map/shared_map.h"

namespace marrt {

class SessionRegistry {
 public:
  SessionRegistry(int max_sessions, int max_cameras_per_session)
      : max_sessions_(max_sessions), max_cameras_per_session_(max_cameras_per_session) {}

  struct Admission {
    std::string session_id;
    bool created = false;
    // The session's map as joining cameras see it (map/shared_map.h).
    std::shared_ptr<SharedMap> shared_map;
  };

  // Admits camera `camera_id` into `session_id` (empty: a fresh id). Errors: RESOURCE_EXHAUSTED
  // beyond the limit, ALREADY_EXISTS / NOT_FOUND by `require_new` / `require_existing`,
  // ALREADY_EXISTS for a camera id already streaming in that session, RESOURCE_EXHAUSTED for a
  // camera beyond the session's limit.
  // A session belongs to the principal that created it: another principal's camera is refused
  // with PERMISSION_DENIED (without tokens every caller is the principal "").
  absl::StatusOr<Admission> Admit(const std::string& session_id, const std::string& camera_id, bool require_new,
                                  bool require_existing, const std::string& principal = "");

  // Removes the camera; the session goes when its last camera leaves.
  void Leave(const std::string& session_id, const std::string& camera_id);

  int active_sessions() const;
  // Cameras streaming in all sessions together.
  int active_cameras() const;
  int max_sessions() const { return max_sessions_; }

 private:
  const int max_sessions_;
  const int max_cameras_per_session_;
  mutable absl::Mutex mu_;
  struct Session {
    std::string principal;
    std::set<std::string> cameras;
    std::shared_ptr<SharedMap> shared_map = std::make_shared<SharedMap>();
  };
  std::map<std::string, Session> sessions_ ABSL_GUARDED_BY(mu_);
  uint64_t next_id_ ABSL_GUARDED_BY(mu_) = 1;
};

}  // namespace marrt
