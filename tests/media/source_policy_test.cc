// Ingest's source policy (media/source_policy.h): schemes, the file root with `..` and
// symlinks, and the flag parsing, on real files in a temp dir.
#include "media/source_policy.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace marrt {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class SourcePolicyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = fs::path(::testing::TempDir()) / ("policy_" + std::to_string(::getpid()));
    fs::remove_all(base_);
    fs::create_directories(base_ / "root" / "sub");
    fs::create_directories(base_ / "outside");
    std::ofstream(base_ / "root" / "sub" / "clip.avi") << "x";
    std::ofstream(base_ / "outside" / "secret.avi") << "x";
    fs::create_symlink(base_ / "outside" / "secret.avi", base_ / "root" / "link.avi");
    fs::create_symlink(base_ / "root" / "sub" / "clip.avi", base_ / "root" / "inner_link.avi");
  }
  void TearDown() override { fs::remove_all(base_); }

  SourcePolicy Policy(std::set<std::string> schemes) {
    SourcePolicyOptions options;
    options.allowed_schemes = std::move(schemes);
    options.file_root = (base_ / "root").string();
    absl::StatusOr<SourcePolicy> policy = SourcePolicy::Create(options);
    EXPECT_TRUE(policy.ok()) << policy.status();
    return *policy;
  }
  std::string File(const fs::path& p) { return "file://" + p.string(); }
  fs::path base_;
};

TEST_F(SourcePolicyTest, TheDefaultAllowsNetworkSourcesOnly) {
  const SourcePolicy policy;
  EXPECT_TRUE(policy.Resolve("rtsp://camera.local/stream").ok());
  EXPECT_TRUE(policy.Resolve("https://example.org/clip.mp4").ok());
  for (const std::string uri : {"file:///etc/passwd", "v4l2:///dev/video0", "gst:videotestsrc ! fakesink",
                                "testsrc:", "ftp://x/y", "no-scheme"}) {
    const absl::StatusOr<std::string> r = policy.Resolve(uri);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kPermissionDenied) << uri;
    EXPECT_THAT(std::string(r.status().message()), HasSubstr("--ingest-allow")) << uri;
  }
}

TEST_F(SourcePolicyTest, FilesOnlyUnderTheRoot) {
  const SourcePolicy policy = Policy({"file"});
  const absl::StatusOr<std::string> inside = policy.Resolve(File(base_ / "root" / "sub" / "clip.avi"));
  ASSERT_TRUE(inside.ok()) << inside.status();
  EXPECT_EQ(*inside, File(fs::canonical(base_ / "root" / "sub" / "clip.avi")));
  // A link that stays inside is followed (and opened by its target).
  EXPECT_EQ(*policy.Resolve(File(base_ / "root" / "inner_link.avi")), *inside);
  for (const fs::path& p : {base_ / "outside" / "secret.avi", base_ / "root" / "link.avi",
                            base_ / "root" / ".." / "outside" / "secret.avi", fs::path("/etc/passwd")}) {
    const absl::StatusOr<std::string> r = policy.Resolve(File(p));
    EXPECT_EQ(r.status().code(), absl::StatusCode::kPermissionDenied) << p;
    EXPECT_THAT(std::string(r.status().message()), HasSubstr("--ingest-root")) << p;
  }
  // %-escapes are decoded before the check, and the URI handed on is escaped again.
  std::ofstream(base_ / "root" / "my clip.avi") << "x";
  const absl::StatusOr<std::string> spaced = policy.Resolve(File(base_ / "root" / "my%20clip.avi"));
  ASSERT_TRUE(spaced.ok()) << spaced.status();
  EXPECT_NE(spaced->find("my%20clip.avi"), std::string::npos) << *spaced;
  EXPECT_EQ(policy.Resolve(File(base_ / "root" / "%2E%2E" / "outside" / "secret.avi")).status().code(),
            absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(policy.Resolve(File(base_ / "root" / "bad%0a.avi")).status().code(), absl::StatusCode::kInvalidArgument);
  // A root given through a link accepts paths written through the link.
  fs::create_symlink(base_ / "root", base_ / "root_link");
  SourcePolicyOptions linked;
  linked.allowed_schemes = {"file"};
  linked.file_root = (base_ / "root_link").string();
  const absl::StatusOr<SourcePolicy> through_link = SourcePolicy::Create(linked);
  ASSERT_TRUE(through_link.ok());
  EXPECT_TRUE(through_link->Resolve(File(base_ / "root_link" / "sub" / "clip.avi")).ok());
  EXPECT_EQ(through_link->Resolve(File(base_ / "root_link" / "link.avi")).status().code(),
            absl::StatusCode::kPermissionDenied);
  // Inside the root, a missing file says so; outside it, nothing is looked up.
  EXPECT_EQ(policy.Resolve(File(base_ / "root" / "none.avi")).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(policy.Resolve(File(base_ / "outside" / "none.avi")).status().code(), absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(policy.Resolve(File(base_ / "root" / "sub")).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(policy.Resolve("file://relative/clip.avi").status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(SourcePolicyTest, ElementsAndFlags) {
  const SourcePolicy policy = Policy({"gst"});
  EXPECT_TRUE(policy.AllowsElement("videotestsrc"));
  EXPECT_TRUE(policy.AllowsElement("appsink"));
  EXPECT_FALSE(policy.AllowsElement("filesink"));
  EXPECT_FALSE(policy.AllowsElement("filesrc"));
  EXPECT_FALSE(policy.AllowsElement("multifilesink"));
  EXPECT_TRUE(SourcePolicy::AllowAll().AllowsElement("filesink"));

  const auto schemes = SourcePolicyOptions::ParseSchemes("rtsp, file,gst");
  ASSERT_TRUE(schemes.ok());
  EXPECT_EQ(*schemes, (std::set<std::string>{"rtsp", "file", "gst"}));
  EXPECT_THAT(std::string(SourcePolicyOptions::ParseSchemes("rtsp,smb").status().message()), HasSubstr("'smb'"));
  SourcePolicyOptions no_root;
  no_root.allowed_schemes = {"file"};
  EXPECT_THAT(std::string(SourcePolicy::Create(no_root).status().message()), HasSubstr("--ingest-root"));
  SourcePolicyOptions bad_root;
  bad_root.allowed_schemes = {"file"};
  bad_root.file_root = (base_ / "missing").string();
  EXPECT_FALSE(SourcePolicy::Create(bad_root).ok());
}

}  // namespace
}  // namespace marrt
