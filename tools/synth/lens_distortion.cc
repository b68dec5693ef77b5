#include "tools/synth/lens_distortion.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt::synth {

absl::StatusOr<LensDistorter> LensDistorter::Create(const CameraIntrinsics& pinhole,
                                                    const CameraIntrinsics& distorted) {
  MARRT_RETURN_IF_ERROR(PrefixField(pinhole.Check(), "pinhole"));
  MARRT_RETURN_IF_ERROR(PrefixField(distorted.Check(), "distorted"));
  if (pinhole.HasDistortion())
    return InvalidField("pinhole.distortion", "must be empty: the renderer is a pinhole camera");
  LensDistorter d;
  d.distorted_ = distorted;
  cv::initInverseRectificationMap(cv::Mat(distorted.CvK()), distorted.CvDistortion(), cv::Mat(), cv::Mat(pinhole.CvK()),
                                  cv::Size(distorted.width, distorted.height), CV_32FC1, d.map_x_, d.map_y_);
  double min_x = 0, max_x = 0, min_y = 0, max_y = 0;
  cv::minMaxLoc(d.map_x_, &min_x, &max_x);
  cv::minMaxLoc(d.map_y_, &min_y, &max_y);
  if (min_x < 0.0 || min_y < 0.0 || max_x > pinhole.width - 1.0 || max_y > pinhole.height - 1.0) {
    return InvalidField(
        "pinhole", absl::StrCat("the distorted camera sees [", min_x, ", ", max_x, "] x [", min_y, ", ", max_y,
                                "] of the ", pinhole.width, "x", pinhole.height, " pinhole frame: render it larger"));
  }
  return d;
}

cv::Mat LensDistorter::Apply(const cv::Mat& pinhole_image) const {
  cv::Mat out;
  cv::remap(pinhole_image, out, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

CameraIntrinsics BarrelLensCamera(const CameraIntrinsics& render, int width, int height) {
  CameraIntrinsics cam;
  cam.width = width;
  cam.height = height;
  cam.fx = render.fx;
  cam.fy = render.fy;
  cam.cx = 0.5 * width;
  cam.cy = 0.5 * height;
  cam.distortion = {-0.2, 0.05, 5e-4, -3e-4};
  return cam;
}

absl::StatusOr<DistortedSequence> RenderDistortedSequence(const SynthOptions& render, int width, int height) {
  MARRT_ASSIGN_OR_RETURN(std::unique_ptr<SyntheticSequence> sequence, SyntheticSequence::Create(render));
  MARRT_ASSIGN_OR_RETURN(
      const LensDistorter lens,
      LensDistorter::Create(sequence->intrinsics(), BarrelLensCamera(sequence->intrinsics(), width, height)));
  DistortedSequence out;
  out.camera = lens.distorted_camera();
  out.ground_truth = sequence->GroundTruth();
  for (int i = 0; i < sequence->num_frames(); ++i) {
    MARRT_ASSIGN_OR_RETURN(const SynthFrame frame, sequence->Render(i));
    cv::Mat gray;
    cv::cvtColor(lens.Apply(frame.image), gray, cv::COLOR_BGR2GRAY);
    out.gray.push_back(std::move(gray));
    out.timestamps_s.push_back(frame.timestamp_s);
  }
  return out;
}

}  // namespace marrt::synth
