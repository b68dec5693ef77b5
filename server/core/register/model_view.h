// Register, Model View Calculator (thesis 4.5.2): the OpenGL matrices that place each virtual
// model in the camera image, with the conventions written down once.
//
// Two conventions, both reproducing the pinhole K exactly (u, v) = (fx x/z + cx, fy y/z + cy),
// with OpenCV's continuous pixel coordinates (pixel (i, j)'s centre at (i, j); GL window centres
// sit at +0.5 and the projections absorb the shift):
//
//  * Internal (the Inserter, tools/synth): the model-view is cam_from_model itself, in OpenCV
//    camera axes (x right, y down, z forward), and GlProjectionFromIntrinsics maps v onto GL's
//    window y, so GL window row y = v + 0.5: glReadPixels' first row is image row 0 (the TOP row)
//    and no flip is needed. The y mapping mirrors the window, so triangle winding flips: draw
//    without face culling (or cull GL_FRONT for counter-clockwise models).
//
//  * Standard OpenGL (the wire, proto ModelView "OpenGL axes"): camera looks down -z with y up,
//    model_view_gl = diag(1, -1, -1, 1) * cam_from_model (a rotation: winding is kept, so
//    back-face culling works as usual) and projection_gl puts image row v at window y =
//    H - (v + 0.5): a client that sets glViewport(0, 0, W, H) over the camera image and shows
//    the framebuffer the usual way (window y = 0 at the bottom of the screen, i.e. image row 0
//    at the top) sees each vertex where K projects it. Note that glReadPixels then returns the
//    image's BOTTOM row first: flip vertically to get OpenCV row order.
//
// Both projections map camera depth z = near to NDC -1 and z = far to +1 (GL's default depth
// range). Cost: O(1) per model per frame.
#pragma once

#include <array>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/rigid3.h"

namespace marrt {

// near > 0, far > near, both finite; errors name "near" / "far".
absl::Status CheckClipRange(double near, double far);

// cam_from_model as a 4x4 with the model's uniform scale: x_cam = cam_from_world *
// world_from_model * (model_scale * x_model). The internal model-view.
Eigen::Matrix4d GlModelView(const Rigid3d& cam_from_world, const Rigid3d& world_from_model, double model_scale);

// Internal clip_from_cam for OpenCV camera coordinates (see above). Distortion is ignored.
Eigen::Matrix4d GlProjectionFromIntrinsics(const CameraIntrinsics& camera, double near, double far);

// The standard-OpenGL pair for the wire (see above).
struct StandardGlMatrices {
  Eigen::Matrix4d model_view;  // gl_camera_from_model = diag(1, -1, -1, 1) * cam_from_model
  Eigen::Matrix4d projection;  // clip_from_gl_camera
};
StandardGlMatrices StandardGlFromCamFromModel(const CameraIntrinsics& camera, const Eigen::Matrix4d& cam_from_model,
                                              double near, double far);
// clip_from_gl_camera alone.
Eigen::Matrix4d StandardGlProjectionFromIntrinsics(const CameraIntrinsics& camera, double near, double far);

// Column-major floats, the order of glUniformMatrix4fv(transpose = GL_FALSE) and of the proto.
std::array<float, 16> ColumnMajor(const Eigen::Matrix4d& m);

}  // namespace marrt
