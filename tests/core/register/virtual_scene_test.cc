// The Register's virtual content (register/virtual_scene.h): a model's size in map units comes
// from its scale and its anchor's unit — the tap distance for an anchor placed in a map that is
// not metric, the map's unit otherwise — and a rescale moves anchors and resizes only the
// models counted in a tap distance.
#include "server/core/register/virtual_scene.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace marrt {
namespace {

Rigid3d At(double x, double y, double z) { return Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, y, z)); }

VirtualModelPlacement Model(const std::string& id, const std::string& anchor, double scale) {
  VirtualModelPlacement m;
  m.model_id = id;
  m.anchor_id = anchor;
  m.scale = scale;
  return m;
}

TEST(VirtualScene, ATappedAnchorInAMapWithoutUnitSizesItsModelsByTheTapDistance) {
  VirtualScene scene;
  ASSERT_TRUE(scene.AddModel(Model("cube", "tap", 0.3)).ok());
  EXPECT_EQ(scene.ModelSize("cube").status().code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(scene.SetRelativeAnchor("tap", At(1, 2, 3), 20.0).ok());
  EXPECT_DOUBLE_EQ(*scene.ModelSize("cube"), 6.0);
  const Eigen::Matrix4d world_from_model = *scene.WorldFromModel("cube");
  const double determinant = world_from_model.topLeftCorner<3, 3>().determinant();
  EXPECT_NEAR(determinant, 6.0 * 6.0 * 6.0, 1e-9);
  const Eigen::Vector3d translation = world_from_model.topRightCorner<3, 1>();
  EXPECT_TRUE(translation.isApprox(Eigen::Vector3d(1, 2, 3)));

  // SCal makes the map metric at 0.1 m a unit: the anchor moves, the cube keeps its size
  // relative to the scene.
  scene.Rescale(0.1);
  EXPECT_NEAR(*scene.ModelSize("cube"), 0.6, 1e-12);
  EXPECT_TRUE(scene.WorldFromAnchor("tap")->translation.isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
}

TEST(VirtualScene, OtherAnchorsAndTheOriginCountInMapUnitsAndKeepTheirSize) {
  VirtualScene scene;
  ASSERT_TRUE(scene.AddModel(Model("given", "table", 0.5)).ok());
  ASSERT_TRUE(scene.AddModel(Model("origin", "", 0.25)).ok());
  ASSERT_TRUE(scene.SetAnchor("table", At(4, 0, 0)).ok());
  EXPECT_DOUBLE_EQ(*scene.ModelSize("given"), 0.5);
  EXPECT_DOUBLE_EQ(*scene.ModelSize("origin"), 0.25);
  scene.Rescale(2.0);
  EXPECT_DOUBLE_EQ(*scene.ModelSize("given"), 0.5);
  EXPECT_TRUE(scene.WorldFromAnchor("table")->translation.isApprox(Eigen::Vector3d(8, 0, 0)));
}

TEST(VirtualScene, BadDistancesAndUnknownModelsAreNamed) {
  VirtualScene scene;
  for (const double d : {0.0, -1.0, std::numeric_limits<double>::infinity(), std::nan("")}) {
    const absl::Status s = scene.SetRelativeAnchor("tap", At(0, 0, 0), d);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << d;
    EXPECT_NE(std::string(s.message()).find("distance"), std::string::npos) << s;
  }
  EXPECT_EQ(scene.ModelSize("nope").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(scene.WorldFromModel("nope").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace marrt
