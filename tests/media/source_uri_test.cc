// Pins the source URI grammar of media/source_uri.h (thesis 4.2.1, FraGra).
#include "media/source_uri.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace marrt {
namespace {

using ::testing::HasSubstr;

TEST(SourceUriTest, TestPatternParametersAreParsed) {
  absl::StatusOr<SourceUri> uri =
      ParseSourceUri("testsrc:pattern=ball,width=320,height=200,fps=15,num-buffers=7,live=false");
  ASSERT_TRUE(uri.ok()) << uri.status();
  EXPECT_EQ(uri->kind, SourceKind::kTestPattern);
  EXPECT_EQ(uri->test.pattern, "ball");
  EXPECT_EQ(uri->test.width, 320);
  EXPECT_EQ(uri->test.height, 200);
  EXPECT_EQ(uri->test.fps, 15);
  EXPECT_EQ(uri->test.num_buffers, 7);
  EXPECT_FALSE(uri->live);
}

TEST(SourceUriTest, BareTestPatternIsLive) {
  absl::StatusOr<SourceUri> uri = ParseSourceUri("testsrc:");
  ASSERT_TRUE(uri.ok()) << uri.status();
  EXPECT_TRUE(uri->live);
  EXPECT_EQ(uri->test.width, 640);
}

TEST(SourceUriTest, SchemesMapToKindsAndLiveness) {
  EXPECT_EQ(ParseSourceUri("v4l2:///dev/video0")->location, "/dev/video0");
  EXPECT_TRUE(ParseSourceUri("v4l2:///dev/video0")->live);
  EXPECT_TRUE(ParseSourceUri("rtsp://127.0.0.1:8554/cam")->live);
  EXPECT_EQ(ParseSourceUri("https://example.org/a.mp4")->kind, SourceKind::kHttp);
  EXPECT_FALSE(ParseSourceUri("https://example.org/a.mp4")->live);
  EXPECT_EQ(ParseSourceUri("gst:videotestsrc")->location, "videotestsrc");
}

TEST(SourceUriTest, SchemesAreToldFromPlainPaths) {
  for (const char* uri : {"v4l2:///dev/video0", "rtsp://h/p", "file:///a.mp4", "http://h/a", "https://h/a",
                          "testsrc:", "gst:videotestsrc", "v4l2:/dev/video0"}) {
    EXPECT_TRUE(HasSourceUriScheme(uri)) << uri;
  }
  for (const char* path : {"/data/clip.mp4", "clip.mp4", "images/", "synthetic:orbit", "webcam:0", ""}) {
    EXPECT_FALSE(HasSourceUriScheme(path)) << path;
  }
}

TEST(SourceUriTest, UnknownSchemeIsRejectedNamingTheUri) {
  absl::StatusOr<SourceUri> uri = ParseSourceUri("ftp://host/file.avi");
  ASSERT_FALSE(uri.ok());
  EXPECT_EQ(uri.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(uri.status().message(), HasSubstr("ftp://host/file.avi"));
  EXPECT_THAT(uri.status().message(), HasSubstr("unknown scheme"));
}

TEST(SourceUriTest, BadTestPatternParametersAreRejected) {
  EXPECT_THAT(ParseSourceUri("testsrc:colour=red").status().message(), HasSubstr("unknown testsrc parameter 'colour'"));
  EXPECT_THAT(ParseSourceUri("testsrc:width=0").status().message(), HasSubstr("width"));
  EXPECT_THAT(ParseSourceUri("testsrc:pattern=a b").status().message(), HasSubstr("pattern"));
  EXPECT_THAT(ParseSourceUri("testsrc:width").status().message(), HasSubstr("key=value"));
}

TEST(SourceUriTest, MissingFileIsNotFound) {
  absl::StatusOr<SourceUri> uri = ParseSourceUri("file:///nonexistent/marrt/clip.avi");
  ASSERT_FALSE(uri.ok());
  EXPECT_EQ(uri.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(uri.status().message(), HasSubstr("file:///nonexistent/marrt/clip.avi"));
}

TEST(SourceUriTest, MalformedLocationsAreRejected) {
  EXPECT_FALSE(ParseSourceUri("v4l2://video0").ok());
  EXPECT_FALSE(ParseSourceUri("file://relative.avi").ok());
  EXPECT_FALSE(ParseSourceUri("gst:   ").ok());
  EXPECT_FALSE(ParseSourceUri("rtsp://").ok());
}

}  // namespace
}  // namespace marrt
