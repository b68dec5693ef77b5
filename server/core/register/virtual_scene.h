// Register (thesis 4.5.2–4.5.3): the session's virtual content — anchors fixed in the world frame
// and the models that hang on them. world_from_model = world_from_anchor · anchor_from_model ·
// (scale · size_unit); a model with no anchor hangs on the world origin.
// Sizes: an anchor carries the unit its models' scale is counted in. An anchor placed by a tap in
// a map that is not metric counts it in its tap distance (scale 0.3: a 1-unit model spans 0.3 of
// the distance from the camera to the anchor when it was placed, whatever the map's arbitrary
// unit), and such a model follows the scene when SCal rescales the map. Any other anchor (given
// by the client, or tapped in a metric map) and the world origin count it in map units — metres
// once the map is metric — and their models keep their size through a rescale. Anchor positions
// always follow the map (they are map lengths).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/util/rigid3.h"
#include "server/core/util/world_correction.h"

namespace marrt {

struct VirtualModelPlacement {
  std::string model_id;
  std::string anchor_id;  // "" = the world origin
  Rigid3d anchor_from_model;
  double scale = 1.0;  // uniform, applied before anchor_from_model
};

struct SceneAnchor {
  Rigid3d world_from_anchor;
  double size_unit = 1.0;        // map lengths per unit of its models' scale
  bool follows_rescale = false;  // size_unit is a map length (a tap distance): it rescales with the map
  uint64_t placed_at = 0;        // the frame it was placed on (FrameReport::sequence; 0: from the start)
};

class VirtualScene {
 public:
  // Adds or moves an anchor whose models are sized in map units. InvalidArgument for an empty id
  // or a non-finite transform.
  absl::Status SetAnchor(const std::string& anchor_id, const Rigid3d& world_from_anchor, uint64_t placed_at = 0);
  // Adds or moves an anchor whose models are sized relative to `distance` (map units, > 0): the
  // tap distance in a map that is not metric. InvalidArgument for a distance that is not
  // positive and finite.
  absl::Status SetRelativeAnchor(const std::string& anchor_id, const Rigid3d& world_from_anchor, double distance,
                                 uint64_t placed_at = 0);
  // InvalidArgument (field "model_id", "scale", "anchor_from_model") for a repeated or empty id
  // or a scale that is not positive and finite. The anchor may be placed later (a tap): until
  // then the model is not drawn.
  absl::Status AddModel(const VirtualModelPlacement& placement);

  std::optional<Rigid3d> WorldFromAnchor(const std::string& anchor_id) const;
  // The scale `model_id` is drawn at, in map units (its scale times its anchor's size unit);
  // FailedPrecondition while its anchor is not placed.
  absl::StatusOr<double> ModelSize(const std::string& model_id) const;
  // The 4x4 world_from_model (scale included); NotFound for an unknown model, FailedPrecondition
  // while its anchor is not placed.
  absl::StatusOr<Eigen::Matrix4d> WorldFromModel(const std::string& model_id) const;

  const std::vector<VirtualModelPlacement>& models() const { return models_; }
  const std::map<std::string, SceneAnchor>& anchors() const { return anchors_; }

  // The map's lengths were multiplied by `factor`: anchor positions follow, and so do the sizes
  // of models counted in a tap distance.
  void Rescale(double factor);
  // A loop closed (util/world_correction.h): each anchor follows the keyframe current when it was
  // placed, and an anchor sized in map lengths takes that keyframe's change of unit.
  void FollowWorld(const std::vector<WorldCorrection>& corrections);

 private:
  absl::Status PutAnchor(const std::string& anchor_id, const SceneAnchor& anchor);
  const VirtualModelPlacement* FindModel(const std::string& model_id) const;

  std::map<std::string, SceneAnchor> anchors_;
  std::vector<VirtualModelPlacement> models_;
};

}  // namespace marrt
