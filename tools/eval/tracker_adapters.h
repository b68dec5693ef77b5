// The two trackers of the thesis 5.3 comparison as TrackFunctions for RunTracker
// (tracker_run.h): marrt's TrackingPipeline through its public API only, and the OpenCV-only
// baseline (opencv_vo_baseline.h) configured like the pipeline, so that the comparison is
// like for like: the same feature budget, corner quality, spacing and block, the same KLT window,
// levels, termination and forward-backward bound, the same parallax gate before initialising,
// the same inlier thresholds and the same rule for adding features.
#pragma once

#include "server/core/pipeline/pipeline_options.h"
#include "server/core/pipeline/tracking_pipeline.h"
#include "tools/eval/opencv_vo_baseline.h"
#include "tools/eval/tracker_run.h"

namespace marrt::eval {

// `pipeline` and `baseline` must outlive the returned functions.
TrackFunction TrackWith(TrackingPipeline* pipeline);
TrackFunction TrackWith(OpenCvVoBaseline* baseline);

// Baseline options taken from the pipeline's where the two have the same setting.
OpenCvVoOptions BaselineOptionsLike(const PipelineOptions& options);

}  // namespace marrt::eval
