// Register (thesis 4.5.2–4.5.3): the session's virtual content — anchors fixed in the world frame
// and the models that hang on them. world_from_model = world_from_anchor · anchor_from_model ·
// scale; a model with no anchor hangs on the world origin. Anchors follow the map when SCal
// rescales it (their positions are map lengths); models keep their size.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct VirtualModelPlacement {
  std::string model_id;
  std::string anchor_id;  // "" = the world origin
  Rigid3d anchor_from_model;
  double scale = 1.0;  // uniform, applied before anchor_from_model
};

class VirtualScene {
 public:
  // Adds or moves an anchor. InvalidArgument for an empty id or a non-finite transform.
  absl::Status SetAnchor(const std::string& anchor_id, const Rigid3d& world_from_anchor);
  // InvalidArgument (field "model_id", "scale", "anchor_from_model") for a repeated or empty id
  // or a scale that is not positive and finite. The anchor may be placed later (a tap): until
  // then the model is not drawn.
  absl::Status AddModel(const VirtualModelPlacement& placement);

  std::optional<Rigid3d> WorldFromAnchor(const std::string& anchor_id) const;
  // The 4x4 world_from_model (scale included); NotFound for an unknown model, FailedPrecondition
  // while its anchor is not placed.
  absl::StatusOr<Eigen::Matrix4d> WorldFromModel(const std::string& model_id) const;

  const std::vector<VirtualModelPlacement>& models() const { return models_; }
  const std::map<std::string, Rigid3d>& anchors() const { return anchors_; }

  // The map's lengths were multiplied by `factor`: anchor positions follow.
  void Rescale(double factor);

 private:
  std::map<std::string, Rigid3d> anchors_;
  std::vector<VirtualModelPlacement> models_;
};

}  // namespace marrt
