// What a replica behind a load balancer relies on (issue 17): the session affinity header
// (session_affinity.h) is held to the open message's session id — taken as the id when the open
// leaves it empty, refused naming both when they differ, refused when sent twice or malformed —
// and the drain (MarrtService::BeginDrain): every open stream is told, with the grace and the
// reason, new streams are refused with UNAVAILABLE, a told client that half-closes finishes
// cleanly, and the metrics count the notices. Real gRPC on loopback (in-process server, port 0).
#include "server/service/session_affinity.h"

#include <memory>
#include <string>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "marrt/v1/marrt.grpc.pb.h"
#include "server/service/marrt_service.h"
#include "tests/support/loopback_service.h"

namespace marrt {
namespace {

using ::testing::HasSubstr;

TEST(SessionAffinity, TheHeaderAndTheOpenAgreeOnOneId) {
  EXPECT_EQ(*ResolveSessionId(std::nullopt, "s7", "open.session_id"), "s7");
  EXPECT_EQ(*ResolveSessionId(std::string("cam-a"), "", "open.session_id"), "cam-a");
  EXPECT_EQ(*ResolveSessionId(std::string("cam-a"), "cam-a", "open.session_id"), "cam-a");
  EXPECT_EQ(*ResolveSessionId(std::string(""), "s7", "open.session_id"), "s7");  // an empty header routes nothing
  const absl::Status differs = ResolveSessionId(std::string("b"), "a", "open.session_id").status();
  EXPECT_EQ(differs.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(differs.message(), HasSubstr("open.session_id"));
  EXPECT_THAT(differs.message(), HasSubstr("x-marrt-session"));
  const absl::Status malformed = ResolveSessionId(std::string("a b\""), "", "open.session_id").status();
  EXPECT_EQ(malformed.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(malformed.message(), HasSubstr("metadata x-marrt-session"));
  EXPECT_FALSE(ResolveSessionId(std::string(129, 'a'), "", "open.session_id").ok());
}

using testing::LoopbackService;
using testing::SmallCameraOpen;

class ScaleOutTest : public ::testing::Test {
 protected:
  static ServiceOptions Options() {
    ServiceOptions options;
    options.server_id = "replica-a";
    return options;
  }
  void SetUp() override {
    ASSERT_TRUE(loopback_.ok());
    stub_ = loopback_.NewStub();
  }

  using Stream = grpc::ClientReaderWriter<v1::TrackRequest, v1::TrackResponse>;

  // A stream opened with `headers` (each an x-marrt-session value) and `open`; its first response.
  std::unique_ptr<Stream> OpenStream(grpc::ClientContext* context, const std::vector<std::string>& headers,
                                     const v1::TrackRequest& open, v1::TrackResponse* first) {
    for (const std::string& h : headers) context->AddMetadata(kSessionHeader, h);
    std::unique_ptr<Stream> stream = stub_->Track(context);
    stream->Write(open);  // fails when the server refused the stream at once: Finish() says why
    if (!stream->Read(first)) first->Clear();
    return stream;
  }

  // Half-closes `stream` and reads it to its end.
  static grpc::Status Finish(Stream* stream) {
    stream->WritesDone();
    v1::TrackResponse rest;
    while (stream->Read(&rest)) {
    }
    return stream->Finish();
  }

  LoopbackService loopback_{Options()};
  MarrtService* const service_ = &loopback_.service();
  std::unique_ptr<v1::MarrtService::Stub> stub_;
};

TEST_F(ScaleOutTest, TheSessionHeaderNamesTheSessionOrIsRefused) {
  {
    grpc::ClientContext context;
    v1::TrackResponse first;
    auto stream = OpenStream(&context, {"cam-a"}, SmallCameraOpen(""), &first);
    ASSERT_TRUE(first.has_started());
    EXPECT_EQ(first.started().session_id(), "cam-a");
    EXPECT_EQ(first.started().server_id(), "replica-a");
    EXPECT_TRUE(Finish(stream.get()).ok());
  }
  struct Case {
    std::vector<std::string> headers;
    std::string session_id;
    std::string named;
  };
  for (const Case& c : {Case{{"b"}, "a", "open.session_id"}, Case{{"a", "a"}, "a", "sent more than once"},
                        Case{{"a b"}, "", "metadata x-marrt-session"}}) {
    grpc::ClientContext context;
    v1::TrackResponse first;
    auto stream = OpenStream(&context, c.headers, SmallCameraOpen(c.session_id), &first);
    EXPECT_FALSE(first.has_started());
    const grpc::Status status = Finish(stream.get());
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr(c.named));
  }
}

TEST_F(ScaleOutTest, ADrainTellsOpenStreamsAndRefusesNewOnes) {
  grpc::ClientContext context;
  v1::TrackResponse response;
  auto stream = OpenStream(&context, {"held"}, SmallCameraOpen("held"), &response);
  ASSERT_TRUE(response.has_started());
  EXPECT_FALSE(service_->draining());

  EXPECT_EQ(service_->BeginDrain(7.5, "the server is shutting down (test)"), 1);
  EXPECT_TRUE(service_->draining());
  ASSERT_TRUE(stream->Read(&response));
  ASSERT_TRUE(response.has_draining());
  EXPECT_EQ(response.draining().grace_s(), 7.5);
  EXPECT_EQ(response.draining().reason(), "the server is shutting down (test)");
  EXPECT_EQ(response.session_id(), "held");
  EXPECT_EQ(service_->metrics().drain_notices.load(), 1);

  grpc::ClientContext late_context;
  v1::TrackResponse late_first;
  auto late = OpenStream(&late_context, {"late"}, SmallCameraOpen("late"), &late_first);
  EXPECT_FALSE(late_first.has_started());
  const grpc::Status refused = Finish(late.get());
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_THAT(refused.error_message(), HasSubstr("draining"));

  // The told client moves: it half-closes, and its stream ends cleanly.
  EXPECT_TRUE(Finish(stream.get()).ok());
}

}  // namespace
}  // namespace marrt
