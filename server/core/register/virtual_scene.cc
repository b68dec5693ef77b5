#include "server/core/register/virtual_scene.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt {

absl::Status VirtualScene::PutAnchor(const std::string& anchor_id, const SceneAnchor& anchor) {
  if (anchor_id.empty()) return InvalidField("anchor_id", "is empty");
  if (!anchor.world_from_anchor.translation.allFinite() || !anchor.world_from_anchor.rotation.coeffs().allFinite()) {
    return InvalidField("world_from_anchor", "holds a non-finite number");
  }
  anchors_[anchor_id] = anchor;
  return absl::OkStatus();
}

absl::Status VirtualScene::SetAnchor(const std::string& anchor_id, const Rigid3d& world_from_anchor,
                                     uint64_t placed_at) {
  return PutAnchor(anchor_id, SceneAnchor{world_from_anchor, 1.0, false, placed_at});
}

absl::Status VirtualScene::SetRelativeAnchor(const std::string& anchor_id, const Rigid3d& world_from_anchor,
                                             double distance, uint64_t placed_at) {
  if (!(distance > 0.0) || !std::isfinite(distance)) return InvalidField("distance", "must be positive and finite");
  return PutAnchor(anchor_id, SceneAnchor{world_from_anchor, distance, true, placed_at});
}

absl::Status VirtualScene::AddModel(const VirtualModelPlacement& placement) {
  if (placement.model_id.empty()) return InvalidField("model_id", "is empty");
  for (const VirtualModelPlacement& m : models_) {
    if (m.model_id == placement.model_id) return InvalidField("model_id", absl::StrCat("\"", m.model_id, "\" repeats"));
  }
  if (!(placement.scale > 0.0) || !std::isfinite(placement.scale)) {
    return InvalidField("scale", "must be positive and finite");
  }
  if (!placement.anchor_from_model.translation.allFinite() ||
      !placement.anchor_from_model.rotation.coeffs().allFinite()) {
    return InvalidField("anchor_from_model", "holds a non-finite number");
  }
  models_.push_back(placement);
  return absl::OkStatus();
}

std::optional<Rigid3d> VirtualScene::WorldFromAnchor(const std::string& anchor_id) const {
  const auto it = anchors_.find(anchor_id);
  if (it == anchors_.end()) return std::nullopt;
  return it->second.world_from_anchor;
}

const VirtualModelPlacement* VirtualScene::FindModel(const std::string& model_id) const {
  for (const VirtualModelPlacement& m : models_) {
    if (m.model_id == model_id) return &m;
  }
  return nullptr;
}

absl::StatusOr<double> VirtualScene::ModelSize(const std::string& model_id) const {
  const VirtualModelPlacement* m = FindModel(model_id);
  if (m == nullptr) return absl::NotFoundError(absl::StrCat("no model \"", model_id, "\""));
  if (m->anchor_id.empty()) return m->scale;
  const auto it = anchors_.find(m->anchor_id);
  if (it == anchors_.end()) {
    return absl::FailedPreconditionError(absl::StrCat("anchor \"", m->anchor_id, "\" is not placed yet"));
  }
  return m->scale * it->second.size_unit;
}

absl::StatusOr<Eigen::Matrix4d> VirtualScene::WorldFromModel(const std::string& model_id) const {
  MARRT_ASSIGN_OR_RETURN(const double size, ModelSize(model_id));
  const VirtualModelPlacement& m = *FindModel(model_id);
  const Rigid3d world_from_anchor = m.anchor_id.empty() ? Rigid3d() : anchors_.at(m.anchor_id).world_from_anchor;
  Eigen::Matrix4d scale = Eigen::Matrix4d::Identity();
  scale.topLeftCorner<3, 3>() *= size;
  return (world_from_anchor * m.anchor_from_model).Matrix4() * scale;
}

void VirtualScene::Rescale(double factor) {
  for (auto& [id, anchor] : anchors_) {
    anchor.world_from_anchor.translation *= factor;
    if (anchor.follows_rescale) anchor.size_unit *= factor;
  }
}

void VirtualScene::FollowWorld(const std::vector<WorldCorrection>& corrections) {
  if (corrections.empty()) return;
  for (auto& [id, anchor] : anchors_) {
    const Sim3d moved = CorrectionAt(corrections, anchor.placed_at);
    anchor.world_from_anchor = MoveWorldFrom(moved, anchor.world_from_anchor);
    if (anchor.follows_rescale) anchor.size_unit *= moved.scale;
  }
}

}  // namespace marrt
