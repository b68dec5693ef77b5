// Register (thesis 4.5.1 → 4.5.3): carries a keyframe's dense depth (DeEst,
// register/depth_estimator.h) into the view of a later frame, so that every frame — not only
// keyframes — has the real depth its virtual content is occluded by, and clients get a depth map
// aligned with the frame they sent.
//
// Method: each key point with a depth is moved into the frame's camera and projected (lens
// distortion applied) into a z-buffer of the requested size, nearest pixel, the nearest surface
// winning. Holes up to `hole_radius_px` from a depth — gaps of the forward mapping (a closer or
// turned view spreads the points) and of the matcher at occluding edges — take the nearest
// surface around them (a min filter), so that at a real edge the occluder wins and virtual
// content beside it is hidden rather than shown. Parts of the frame the keyframe did not see
// stay unknown (0).
//
// Complexity: O(Wk·Hk + W·H·r) for a Wk x Hk keyframe depth, a W x H output and radius r.
#pragma once

#include <opencv2/core.hpp>

#include "server/core/camera/camera_intrinsics.h"
#include "server/core/register/depth_estimator.h"
#include "server/core/util/rigid3.h"

namespace marrt {

// CV_32F z in the frame's camera, of `camera`'s size (0: unknown). `cam_from_key`: the frame's
// camera from the keyframe's camera; `camera`: the frame's camera at the output size.
cv::Mat ReprojectDepth(const KeyframeDepth& key, const Rigid3d& cam_from_key, const CameraIntrinsics& camera,
                       int hole_radius_px = 2);

// The fraction of pixels with a depth.
double ValidDepthFraction(const cv::Mat& depth);

}  // namespace marrt
