// The session's dense depth on a rendered orbit with the tracker's own poses: every keyframe depth
// the mapper produces matches the rendered depth of that frame (after the map's unknown scale is
// fitted), and two runs give identical depth maps (collection is frame-counted, not timed).
#include "server/core/pipeline/depth_mapper.h"
#include "server/core/util/median.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "server/core/pipeline/tracking_pipeline.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

struct Frames {
  std::vector<cv::Mat> gray, true_depth;
  CameraIntrinsics camera;
};

const Frames& OrbitFrames() {
  static const Frames* frames = [] {
    auto* f = new Frames;
    synth::SynthOptions so;
    so.scenario = "orbit";
    so.frames = 60;
    auto seq = synth::SyntheticSequence::Create(so);
    EXPECT_TRUE(seq.ok()) << seq.status();
    f->camera = (*seq)->intrinsics();
    for (int i = 0; i < so.frames; ++i) {
      auto frame = (*seq)->Render(i);
      EXPECT_TRUE(frame.ok()) << frame.status();
      cv::Mat gray;
      cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
      f->gray.push_back(gray);
      f->true_depth.push_back(frame->depth_m);
    }
    return f;
  }();
  return *frames;
}

// Depth keyframes by the sequence index of their frame.
std::map<int, std::shared_ptr<const DepthKeyframe>> RunMapper(const Frames& frames) {
  auto pipeline = TrackingPipeline::Create(frames.camera, PipelineOptions());
  EXPECT_TRUE(pipeline.ok()) << pipeline.status();
  DepthMapper mapper(frames.camera, DepthMapperOptions());
  std::map<int, std::shared_ptr<const DepthKeyframe>> out;
  std::vector<int> fed;  // sequence index of each AddFrame call
  for (size_t i = 0; i < frames.gray.size(); ++i) {
    const FrameReport report = (*pipeline)->Process(frames.gray[i], i / 30.0);
    if (!report.has_pose) continue;
    const Rigid3d cam_from_world = report.world_from_cam.Inverse();
    std::string note;
    fed.push_back(static_cast<int>(i));
    mapper.AddFrame(frames.gray[i], cam_from_world, (*pipeline)->PointsInView(), report.keyframe, &note);
    if (auto latest = mapper.Latest()) out[fed[latest->frame - 1]] = latest;
  }
  return out;
}

TEST(DepthMapperTest, KeyframeDepthMatchesRenderedDepthWithTrackedPoses) {
  const Frames& frames = OrbitFrames();
  const auto depths = RunMapper(frames);
  ASSERT_GE(depths.size(), 3u) << "too few depth keyframes";
  for (const auto& [index, key] : depths) {
    cv::Mat truth;
    cv::resize(frames.true_depth[index], truth, key->depth.depth.size(), 0, 0, cv::INTER_NEAREST);
    // The map's unit is its first baseline: fit the one scale factor, then judge the shape.
    std::vector<double> ratios;
    for (int y = 0; y < truth.rows; ++y) {
      for (int x = 0; x < truth.cols; ++x) {
        const float z = key->depth.depth.at<float>(y, x);
        if (z > 0.0f) ratios.push_back(truth.at<float>(y, x) / z);
      }
    }
    const double scale = Median(ratios);
    std::vector<double> errors;
    for (double r : ratios) errors.push_back(std::abs(r / scale - 1.0));
    const double error = Median(errors);
    std::printf("keyframe at frame %d: valid %.1f %%, median relative error %.2f %% (%s, %.1f ms)\n", index,
                100.0 * key->depth.valid_fraction, 100.0 * error, key->note.c_str(), key->micros / 1000.0);
    EXPECT_GE(key->depth.valid_fraction, 0.60) << "frame " << index;
    EXPECT_LE(error, 0.05) << "frame " << index;
  }
}

TEST(DepthMapperTest, SameInputGivesTheSameDepthMaps) {
  const Frames& frames = OrbitFrames();
  const auto first = RunMapper(frames), second = RunMapper(frames);
  ASSERT_EQ(first.size(), second.size());
  for (const auto& [index, key] : first) {
    ASSERT_EQ(second.count(index), 1u) << index;
    EXPECT_EQ(cv::norm(key->depth.depth, second.at(index)->depth.depth, cv::NORM_INF), 0.0) << index;
  }
}

TEST(DepthMapperTest, OptionsNameTheBadField) {
  DepthMapperOptions options;
  options.estimator.num_disparities = 10;
  EXPECT_EQ(options.Check().message().substr(0, 26), "estimator.num_disparities:");
  options = {};
  options.collect_after_frames = 0;
  EXPECT_FALSE(options.Check().ok());
}

}  // namespace
}  // namespace marrt
