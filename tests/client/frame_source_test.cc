// The client's frame sources (client/frame_source.h): GStreamer URIs captured through the
// server's ingest library — a test pattern yields N frames of the requested size, a live one
// keeps only its newest frame, file:// reads a clip encoded at test time, and a URI that cannot
// open is an error naming it — while folders, plain video files and synthetic scenes keep
// working. Every wait is bounded.
#include "client/frame_source.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "media/gst_runtime.h"
#include "tests/media/gst_test_media.h"

namespace marrt::client {
namespace {

using ::testing::HasSubstr;

// Reads the source to its end (at most `limit` frames); the frames read.
std::vector<SourceFrame> ReadAll(FrameSource& source, int limit = 200) {
  std::vector<SourceFrame> frames;
  while (static_cast<int>(frames.size()) < limit) {
    absl::StatusOr<std::optional<SourceFrame>> next = source.Next();
    EXPECT_TRUE(next.ok()) << next.status();
    if (!next.ok() || !next->has_value()) break;
    frames.push_back(std::move(**next));
  }
  return frames;
}

TEST(ClientFrameSource, TestsrcUriYieldsFramesOfTheRequestedSize) {
  auto source = OpenFrameSource("testsrc:width=160,height=120,num-buffers=7,live=false", SourceOptions());
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_FALSE((*source)->live());
  EXPECT_THAT((*source)->description(), HasSubstr("testsrc:width=160,height=120"));
  const std::vector<SourceFrame> frames = ReadAll(**source);
  ASSERT_EQ(frames.size(), 7u);
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].image.size(), cv::Size(160, 120));
    EXPECT_EQ(frames[i].image.type(), CV_8UC3);
    EXPECT_EQ(frames[i].index, static_cast<int>(i));
    ASSERT_TRUE(frames[i].timestamp_s.has_value());
    if (i > 0) {
      EXPECT_GT(*frames[i].timestamp_s, *frames[i - 1].timestamp_s);
    }
  }
  // The end stays the end.
  auto after = (*source)->Next();
  ASSERT_TRUE(after.ok());
  EXPECT_FALSE(after->has_value());
}

TEST(ClientFrameSource, LiveTestsrcSendsTheNewestFrameAndStopsAtMaxFrames) {
  SourceOptions options;
  options.max_frames = 4;
  auto source = OpenFrameSource("testsrc:width=160,height=120,fps=100", options);
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_TRUE((*source)->live());
  auto first = (*source)->Next();
  ASSERT_TRUE(first.ok() && first->has_value()) << first.status();
  // A slow reader: the frames made meanwhile are not queued for it; the next one is fresh.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  auto fresh = (*source)->Next();
  ASSERT_TRUE(fresh.ok() && fresh->has_value()) << fresh.status();
  EXPECT_GE(*(*fresh)->timestamp_s - *(*first)->timestamp_s, 0.25)
      << "the frame after a 300 ms pause was captured right after the previous one: a backlog was kept";
  EXPECT_EQ(ReadAll(**source).size(), 2u) << "--max-frames 4 in all";
}

TEST(ClientFrameSource, FileUriAndPlainVideoPathReadTheSameClip) {
  ASSERT_TRUE(EnsureGstreamerInitialized().ok());
  const std::filesystem::path dir = testing::MakeTempDir();
  const std::filesystem::path clip = dir / "bars.avi";
  ASSERT_EQ(testing::EncodeTestClip(clip, 12, 320, 240), "");
  auto via_gstreamer = OpenFrameSource("file://" + clip.string(), SourceOptions());
  ASSERT_TRUE(via_gstreamer.ok()) << via_gstreamer.status();
  EXPECT_FALSE((*via_gstreamer)->live());
  auto via_videocapture = OpenFrameSource(clip.string(), SourceOptions());
  ASSERT_TRUE(via_videocapture.ok()) << via_videocapture.status();
  const auto a = ReadAll(**via_gstreamer);
  const auto b = ReadAll(**via_videocapture);
  ASSERT_EQ(a.size(), 12u);
  ASSERT_EQ(b.size(), 12u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].image.size(), cv::Size(320, 240));
    EXPECT_NEAR(*a[i].timestamp_s, i / 30.0, 1e-3);
    EXPECT_EQ(b[i].image.size(), a[i].image.size());
  }
  std::filesystem::remove_all(dir);
}

TEST(ClientFrameSource, FoldersAndSyntheticScenesStillWork) {
  const std::filesystem::path dir = testing::MakeTempDir();
  for (int i : {2, 0, 1}) {
    ASSERT_TRUE(
        cv::imwrite((dir / absl::StrCat("frame", i, ".png")).string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(10 * i))));
  }
  auto folder = OpenFrameSource(dir.string(), SourceOptions());
  ASSERT_TRUE(folder.ok()) << folder.status();
  EXPECT_FALSE((*folder)->live());
  const auto images = ReadAll(**folder);
  ASSERT_EQ(images.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(images[i].image.at<uint8_t>(0, 0), 10 * i) << "sorted by name";
  std::filesystem::remove_all(dir);

  SourceOptions options;
  options.frames = 2;
  options.width = 160;
  options.height = 120;
  auto synthetic = OpenFrameSource("synthetic:orbit", options);
  ASSERT_TRUE(synthetic.ok()) << synthetic.status();
  ASSERT_TRUE((*synthetic)->intrinsics().has_value());
  const auto rendered = ReadAll(**synthetic);
  ASSERT_EQ(rendered.size(), 2u);
  EXPECT_EQ(rendered[0].image.size(), cv::Size(160, 120));
}

TEST(ClientFrameSource, UriThatCannotOpenIsAnErrorNamingIt) {
  SourceOptions options;
  options.capture_timeout_s = 5.0;
  auto camera = OpenFrameSource("v4l2:///dev/video99", options);
  ASSERT_FALSE(camera.ok());
  EXPECT_THAT(camera.status().message(), HasSubstr("/dev/video99"));

  auto bad_parameter = OpenFrameSource("testsrc:width=wide", options);
  ASSERT_FALSE(bad_parameter.ok());
  EXPECT_EQ(bad_parameter.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad_parameter.status().message(), HasSubstr("testsrc:width=wide"));

  auto missing = OpenFrameSource("file:///nonexistent/marrt/clip.avi", options);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("file:///nonexistent/marrt/clip.avi"));

  auto pipeline = OpenFrameSource("gst:nosuchelement_marrt ! videoconvert", options);
  ASSERT_FALSE(pipeline.ok());
  EXPECT_THAT(pipeline.status().message(), HasSubstr("nosuchelement_marrt"));

  auto nothing = OpenFrameSource("/nonexistent/marrt/frames", options);
  ASSERT_FALSE(nothing.ok());
  EXPECT_THAT(nothing.status().message(), HasSubstr("v4l2:///dev/videoN")) << "the error lists the URI forms";

  options.capture_timeout_s = 0.0;
  auto bad_timeout = OpenFrameSource("testsrc:", options);
  ASSERT_FALSE(bad_timeout.ok());
  EXPECT_THAT(bad_timeout.status().message(), HasSubstr("capture timeout"));
}

}  // namespace
}  // namespace marrt::client
