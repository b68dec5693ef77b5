#include "server/service/session_registry.h"

#include "absl/strings/str_cat.h"

namespace marrt {

absl::StatusOr<SessionRegistry::Admission> SessionRegistry::Admit(const std::string& session_id,
                                                                  const std::string& camera_id, bool require_new,
                                                                  bool require_existing, const std::string& principal) {
  absl::MutexLock lock(&mu_);
  Admission admission;
  admission.session_id = session_id;
  if (admission.session_id.empty()) {
    if (require_existing) return absl::InvalidArgumentError("open.session_id is required to join a session");
    do {
      admission.session_id = absl::StrCat("s", next_id_++);
    } while (sessions_.count(admission.session_id) != 0);
  }
  auto it = sessions_.find(admission.session_id);
  if (it == sessions_.end()) {
    if (require_existing)
      return absl::NotFoundError(absl::StrCat("session '", admission.session_id, "' does not exist"));
    if (static_cast<int>(sessions_.size()) >= max_sessions_) {
      return absl::ResourceExhaustedError(
          absl::StrCat("the server holds its maximum of ", max_sessions_, " sessions (--max-sessions)"));
    }
    Session& session = sessions_[admission.session_id];
    session.principal = principal;
    session.cameras.insert(camera_id);
    admission.created = true;
    admission.shared_map = session.shared_map;
    return admission;
  }
  if (require_new) return absl::AlreadyExistsError(absl::StrCat("session '", admission.session_id, "' already exists"));
  if (it->second.principal != principal) {
    return absl::PermissionDeniedError(
        absl::StrCat("session '", admission.session_id, "' belongs to another principal"));
  }
  if (it->second.cameras.count(camera_id) != 0) {
    return absl::AlreadyExistsError(
        absl::StrCat("camera '", camera_id, "' is already streaming in session '", admission.session_id, "'"));
  }
  if (static_cast<int>(it->second.cameras.size()) >= max_cameras_per_session_) {
    return absl::ResourceExhaustedError(absl::StrCat("session '", admission.session_id, "' holds its maximum of ",
                                                     max_cameras_per_session_, " cameras (--max-cameras-per-session)"));
  }
  it->second.cameras.insert(camera_id);
  admission.shared_map = it->second.shared_map;
  return admission;
}

void SessionRegistry::Leave(const std::string& session_id, const std::string& camera_id) {
  absl::MutexLock lock(&mu_);
  auto it = sessions_.find(session_id);
  if (it == sessions_.end()) return;
  it->second.cameras.erase(camera_id);
  if (it->second.cameras.empty()) sessions_.erase(it);
}

int SessionRegistry::active_sessions() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(sessions_.size());
}

int SessionRegistry::active_cameras() const {
  absl::MutexLock lock(&mu_);
  int cameras = 0;
  for (const auto& [id, session] : sessions_) cameras += static_cast<int>(session.cameras.size());
  return cameras;
}

}  // namespace marrt
