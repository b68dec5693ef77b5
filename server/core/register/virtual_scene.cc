#include "server/core/register/virtual_scene.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status VirtualScene::SetAnchor(const std::string& anchor_id, const Rigid3d& world_from_anchor) {
  if (anchor_id.empty()) return InvalidField("anchor_id", "is empty");
  if (!world_from_anchor.translation.allFinite() || !world_from_anchor.rotation.coeffs().allFinite()) {
    return InvalidField("world_from_anchor", "holds a non-finite number");
  }
  anchors_[anchor_id] = world_from_anchor;
  return absl::OkStatus();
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
  return it->second;
}

absl::StatusOr<Eigen::Matrix4d> VirtualScene::WorldFromModel(const std::string& model_id) const {
  for (const VirtualModelPlacement& m : models_) {
    if (m.model_id != model_id) continue;
    Rigid3d world_from_anchor;
    if (!m.anchor_id.empty()) {
      const auto it = anchors_.find(m.anchor_id);
      if (it == anchors_.end()) {
        return absl::FailedPreconditionError(absl::StrCat("anchor \"", m.anchor_id, "\" is not placed yet"));
      }
      world_from_anchor = it->second;
    }
    Eigen::Matrix4d scale = Eigen::Matrix4d::Identity();
    scale.topLeftCorner<3, 3>() *= m.scale;
    return (world_from_anchor * m.anchor_from_model).Matrix4() * scale;
  }
  return absl::NotFoundError(absl::StrCat("no model \"", model_id, "\""));
}

void VirtualScene::Rescale(double factor) {
  for (auto& [id, world_from_anchor] : anchors_) world_from_anchor.translation *= factor;
}

}  // namespace marrt
