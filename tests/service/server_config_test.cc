// marrt-server's configuration file (server/service/server_config.h) and its JSON log lines
// (server/service/log_setup.h): keys, session defaults through the open's own validation, and
// errors that name the key.
#include "server/service/server_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/service/log_setup.h"

namespace marrt {
namespace {

using ::testing::HasSubstr;

TEST(ServerConfigTest, FlagsAndSessionDefaults) {
  const absl::StatusOr<ServerConfigFile> file = ParseServerConfig(R"(
# a comment
max-sessions: 8
idle_timeout_s: 12.5
ingest-allow: rtsp,file
session_defaults:
  tracker:
    max_features: 321
    detector: FEATURE_DETECTOR_FAST
  estimator:
    scheme: ROBUST_SCHEME_RANSAC
    inlier_threshold_px: 0.75
  seed: 7
)",
                                                                  "marrt.yaml");
  ASSERT_TRUE(file.ok()) << file.status();
  ASSERT_EQ(file->flags.size(), 3u);
  EXPECT_EQ(file->flags[0], (std::pair<std::string, std::string>{"max_sessions", "8"}));
  EXPECT_EQ(file->flags[1], (std::pair<std::string, std::string>{"idle_timeout_s", "12.5"}));
  EXPECT_EQ(file->flags[2], (std::pair<std::string, std::string>{"ingest_allow", "rtsp,file"}));
  const absl::StatusOr<PipelineOptions> defaults = ApplySessionDefaults(*file, PipelineOptions{});
  ASSERT_TRUE(defaults.ok()) << defaults.status();
  EXPECT_EQ(defaults->features.max_features, 321);
  EXPECT_EQ(defaults->features.detector, FeatureDetector::kFast);
  EXPECT_EQ(defaults->pnp.robust.scheme, RobustScheme::kRansac);
  EXPECT_DOUBLE_EQ(defaults->initializer.ransac_threshold_px, 0.75);
  EXPECT_EQ(defaults->seed, 7u);
  EXPECT_THAT(SessionDefaultsText(file->session_defaults), HasSubstr("\"max_features\":321"));
}

TEST(ServerConfigTest, ErrorsNameTheKey) {
  auto message = [](const std::string& yaml) {
    const absl::StatusOr<ServerConfigFile> file = ParseServerConfig(yaml, "c.yaml");
    if (!file.ok()) return std::string(file.status().message());
    const absl::StatusOr<PipelineOptions> defaults = ApplySessionDefaults(*file, PipelineOptions{});
    return defaults.ok() ? std::string("ok") : std::string(defaults.status().message());
  };
  EXPECT_THAT(message("max-sessions: [1, 2]\n"), HasSubstr("c.yaml: max-sessions: must be a single value"));
  EXPECT_THAT(message("- a\n- b\n"), HasSubstr("mapping"));
  EXPECT_THAT(message("key: [unclosed\n"), HasSubstr("c.yaml: not YAML"));
  EXPECT_THAT(message("session_defaults:\n  tracker:\n    max_featres: 3\n"), HasSubstr("max_featres"));
  EXPECT_THAT(message("session_defaults:\n  tracker:\n    detector: NO_SUCH\n"), HasSubstr("detector"));
  EXPECT_THAT(message("session_defaults:\n  estimator:\n    inlier_threshold_px: -1\n"),
              HasSubstr("session_defaults.estimator.inlier_threshold_px"));
  EXPECT_THAT(message("session_defaults:\n  depth:\n    working_width: 200\n"), HasSubstr("session_defaults.depth"));
  EXPECT_EQ(message(""), "ok");
}

TEST(JsonLogTest, LeadingKeyValueWordsBecomeFields) {
  const std::string line = JsonLogLine("info", "2026-12-19T10:00:00.000001Z", "track_reactor.cc:12",
                                       "session=s1 camera=cam0 peer=ipv4:127.0.0.1:5000 opened (320x240) a=b");
  EXPECT_EQ(line,
            "{\"ts\":\"2026-12-19T10:00:00.000001Z\",\"level\":\"info\",\"source\":\"track_reactor.cc:12\","
            "\"session\":\"s1\",\"camera\":\"cam0\",\"peer\":\"ipv4:127.0.0.1:5000\","
            "\"msg\":\"session=s1 camera=cam0 peer=ipv4:127.0.0.1:5000 opened (320x240) a=b\"}");
  EXPECT_EQ(JsonLogLine("error", "t", "s", "quote \" and\nnewline"),
            "{\"ts\":\"t\",\"level\":\"error\",\"source\":\"s\",\"msg\":\"quote \\\" and\\nnewline\"}");
}

}  // namespace
}  // namespace marrt
