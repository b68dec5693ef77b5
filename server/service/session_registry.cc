#include "server/service/session_registry.h"

#include "absl/strings/str_cat.h"

namespace marrt {

absl::StatusOr<SessionRegistry::Admission> SessionRegistry::Admit(const std::string& session_id,
                                                                  const std::string& camera_id, bool require_new,
                                                                  bool require_existing) {
  absl::MutexLock lock(&mu_);
  Admission admission;
  admission.session_id = session_id;
  if (admission.session_id.empty()) {
    if (require_existing) return absl::InvalidArgumentError("open.session_id is required to join a session");
    do {
      admission.session_id = absl::StrCat("s", next_id_++);
    } while (cameras_.count(admission.session_id) != 0);
  }
  auto it = cameras_.find(admission.session_id);
  if (it == cameras_.end()) {
    if (require_existing) return absl::NotFoundError(absl::StrCat("session '", admission.session_id, "' does not exist"));
    if (static_cast<int>(cameras_.size()) >= max_sessions_) {
      return absl::ResourceExhaustedError(
          absl::StrCat("the server holds its maximum of ", max_sessions_, " sessions (--max-sessions)"));
    }
    cameras_[admission.session_id].insert(camera_id);
    admission.created = true;
    return admission;
  }
  if (require_new) return absl::AlreadyExistsError(absl::StrCat("session '", admission.session_id, "' already exists"));
  if (it->second.count(camera_id) != 0) {
    return absl::AlreadyExistsError(
        absl::StrCat("camera '", camera_id, "' is already streaming in session '", admission.session_id, "'"));
  }
  it->second.insert(camera_id);
  return admission;
}

void SessionRegistry::Leave(const std::string& session_id, const std::string& camera_id) {
  absl::MutexLock lock(&mu_);
  auto it = cameras_.find(session_id);
  if (it == cameras_.end()) return;
  it->second.erase(camera_id);
  if (it->second.empty()) cameras_.erase(it);
}

int SessionRegistry::active_sessions() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(cameras_.size());
}

}  // namespace marrt
