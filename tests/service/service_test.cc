// The service over real gRPC on loopback (port 0): the open message is validated field by
// field, bad frames get a per-frame error naming the problem while the stream goes on, limits
// answer RESOURCE_EXHAUSTED, fields not served answer UNIMPLEMENTED, every frame is answered
// exactly once, and a client that vanishes costs the server nothing.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <thread>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "marrt/v1/marrt.grpc.pb.h"
#include "server/service/marrt_service.h"
#include "tools/eval/gl_matrices.h"
#include "tools/synth/lens_distortion.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

using ::testing::HasSubstr;
using Stream = grpc::ClientReaderWriter<v1::TrackRequest, v1::TrackResponse>;

// Rendered orbit frames, shared by the tests (rendering is the slow part).
class Frames {
 public:
  static Frames& Get() {
    static Frames* frames = new Frames();
    return *frames;
  }
  const cv::Mat& gray(int i) const { return gray_[i]; }
  int size() const { return static_cast<int>(gray_.size()); }
  const CameraIntrinsics& camera() const { return camera_; }
  const Rigid3d& world_from_cam(int i) const { return ground_truth_[i].world_from_cam; }
  const synth::Scene& scene() const { return scene_; }

 private:
  Frames() {
    synth::SynthOptions so;
    so.frames = 24;
    so.width = 320;
    so.height = 240;
    auto seq = synth::SyntheticSequence::Create(so);
    EXPECT_TRUE(seq.ok()) << seq.status();
    camera_ = (*seq)->intrinsics();
    ground_truth_ = (*seq)->GroundTruth();
    scene_ = (*seq)->scene();
    for (int i = 0; i < so.frames; ++i) {
      auto f = (*seq)->Render(i);
      cv::Mat g;
      cv::cvtColor(f->image, g, cv::COLOR_BGR2GRAY);
      gray_.push_back(g);
    }
  }
  CameraIntrinsics camera_;
  std::vector<cv::Mat> gray_;
  Trajectory ground_truth_;
  synth::Scene scene_;
};

class ServiceTest : public ::testing::Test {
 protected:
  void StartServer(int max_sessions = 4) {
    ServiceOptions options;
    options.max_sessions = max_sessions;
    // These tests exercise Ingest itself; its closed default policy is tested in edge_test.
    SourcePolicyOptions ingest;
    ingest.allowed_schemes = {"testsrc", "file", "gst", "rtsp", "http", "https"};
    ingest.file_root = "/";
    options.ingest_policy = *SourcePolicy::Create(ingest);
    service_ = std::make_unique<MarrtService>(options);
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    builder.RegisterService(service_.get());
    server_ = builder.BuildAndStart();
    ASSERT_NE(port, 0);
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials());
    stub_ = v1::MarrtService::NewStub(channel_);
  }
  void SetUp() override { StartServer(); }
  void TearDown() override {
    if (server_) {
      service_->BeginShutdown();
      server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
    }
  }

  static v1::TrackRequest Open(const CameraIntrinsics& cam) {
    v1::TrackRequest r;
    v1::CameraModel* m = r.mutable_open()->mutable_camera();
    m->set_width(cam.width);
    m->set_height(cam.height);
    m->set_fx(cam.fx);
    m->set_fy(cam.fy);
    m->set_cx(cam.cx);
    m->set_cy(cam.cy);
    return r;
  }
  static v1::TrackRequest RawFrame(const cv::Mat& gray, double t) {
    v1::TrackRequest r;
    r.mutable_frame()->set_timestamp_s(t);
    v1::RawImage* raw = r.mutable_frame()->mutable_raw();
    raw->set_format(v1::PIXEL_FORMAT_GRAY8);
    raw->set_width(gray.cols);
    raw->set_height(gray.rows);
    raw->set_data(gray.data, gray.total());
    return r;
  }
  static v1::TrackRequest JpegFrame(const cv::Mat& gray, double t, size_t keep_bytes = 0) {
    std::vector<uchar> buf;
    cv::imencode(".jpg", gray, buf, {cv::IMWRITE_JPEG_QUALITY, 95});
    if (keep_bytes > 0) buf.resize(keep_bytes);
    v1::TrackRequest r;
    r.mutable_frame()->set_timestamp_s(t);
    r.mutable_frame()->mutable_encoded()->set_encoding(v1::IMAGE_ENCODING_JPEG);
    r.mutable_frame()->mutable_encoded()->set_data(buf.data(), buf.size());
    return r;
  }

  // Sends `open`, then each request after the previous frame's answer; returns frame responses.
  std::vector<v1::TrackResponse> RunLockstep(const v1::TrackRequest& open, const std::vector<v1::TrackRequest>& frames,
                                             grpc::Status* status) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    auto stream = stub_->Track(&ctx);
    std::vector<v1::TrackResponse> out;
    v1::TrackResponse r;
    if (stream->Write(open) && stream->Read(&r) && r.has_started()) {
      for (const auto& f : frames) {
        if (!stream->Write(f) || !stream->Read(&r)) break;
        out.push_back(r);
      }
    }
    stream->WritesDone();
    while (stream->Read(&r)) out.push_back(r);
    *status = stream->Finish();
    return out;
  }

  grpc::Status OpenOnly(const v1::TrackRequest& open) {
    grpc::Status status;
    RunLockstep(open, {}, &status);
    return status;
  }

  std::unique_ptr<MarrtService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::MarrtService::Stub> stub_;
};

TEST_F(ServiceTest, GoodFramesAreTracked) {
  const Frames& f = Frames::Get();
  std::vector<v1::TrackRequest> frames;
  for (int i = 0; i < f.size(); ++i)
    frames.push_back(i % 2 ? JpegFrame(f.gray(i), i / 30.0) : RawFrame(f.gray(i), i / 30.0));
  grpc::Status status;
  const auto responses = RunLockstep(Open(f.camera()), frames, &status);
  EXPECT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(responses.size(), frames.size());
  int with_pose = 0;
  std::vector<bool> posed(responses.size(), false);
  int revised_in = -1;  // the response that carried revised poses
  for (size_t i = 0; i < responses.size(); ++i) {
    EXPECT_EQ(responses[i].frame_index(), i);
    with_pose += responses[i].has_pose();
    posed[i] = posed[i] || responses[i].has_pose();
    if (responses[i].has_pose()) {
      EXPECT_EQ(responses[i].view_matrix_size(), 16);
      EXPECT_GT(responses[i].timings_size(), 2);
    }
    const auto& t = responses[i].timings();
    EXPECT_TRUE(std::none_of(t.begin(), t.end(), [](const auto& s) { return s.stage() == "anchor"; }))
        << "frame " << i << ": anchored tracks are off by default";
    for (const v1::RevisedPose& revised : responses[i].revised_poses()) {
      ASSERT_LT(revised.frame_index(), i) << "a revision names a frame not yet answered";
      EXPECT_EQ(revised.timestamp_s(), responses[revised.frame_index()].timestamp_s());
      posed[revised.frame_index()] = true;
      revised_in = static_cast<int>(i);
    }
  }
  // The first frame is the world origin, its orientation known before any map.
  EXPECT_EQ(responses[0].state(), v1::TRACKING_STATE_ROTATION_ONLY);
  EXPECT_TRUE(responses[0].has_pose());
  EXPECT_EQ(responses[0].world_from_cam().translation().x(), 0.0);
  // The frames before the map are revised in it, in the response of the frame that initialised.
  ASSERT_GT(revised_in, 0) << "no revised poses";
  EXPECT_EQ(responses[revised_in].state(), v1::TRACKING_STATE_TRACKING);
  EXPECT_EQ(std::count(posed.begin(), posed.end(), true), f.size()) << "a frame got no pose, live or revised";
  EXPECT_GE(with_pose, f.size() - 8);
  EXPECT_EQ(service_->metrics().frames_processed.load(), f.size());
}

TEST_F(ServiceTest, BadFramesGetAnErrorAndTheNextGoodFrameIsTracked) {
  const Frames& f = Frames::Get();
  std::vector<v1::TrackRequest> frames;
  for (int i = 0; i < 16; ++i) frames.push_back(RawFrame(f.gray(i), i / 30.0));
  // A truncated JPEG.
  std::vector<uchar> full;
  cv::imencode(".jpg", f.gray(16), full);
  frames.push_back(JpegFrame(f.gray(16), 16 / 30.0, full.size() / 2));
  // A raw frame whose buffer is shorter than stride x height.
  v1::TrackRequest short_raw = RawFrame(f.gray(17), 17 / 30.0);
  short_raw.mutable_frame()->mutable_raw()->set_stride(f.gray(17).cols + 16);
  frames.push_back(short_raw);
  // A frame of the wrong size.
  cv::Mat small;
  cv::resize(f.gray(18), small, cv::Size(160, 120));
  frames.push_back(RawFrame(small, 18 / 30.0));
  // A NaN timestamp.
  frames.push_back(RawFrame(f.gray(19), std::nan("")));
  for (int i = 18; i < 24; ++i) frames.push_back(RawFrame(f.gray(i), i / 30.0));

  grpc::Status status;
  const auto r = RunLockstep(Open(f.camera()), frames, &status);
  EXPECT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(r.size(), frames.size());
  ASSERT_TRUE(r[15].has_pose()) << "not tracking before the bad frames";

  EXPECT_EQ(r[16].state(), v1::TRACKING_STATE_REJECTED);
  EXPECT_EQ(r[16].error().field(), "frame.encoded.data");
  EXPECT_THAT(r[16].error().message(), HasSubstr("truncated"));
  EXPECT_EQ(r[17].state(), v1::TRACKING_STATE_REJECTED);
  EXPECT_EQ(r[17].error().field(), "frame.raw.data");
  EXPECT_THAT(r[17].error().message(), HasSubstr("stride"));
  EXPECT_EQ(r[18].error().field(), "frame.raw.width");
  EXPECT_THAT(r[18].error().message(), HasSubstr("160x120"));
  EXPECT_EQ(r[19].error().field(), "frame.timestamp_s");
  for (size_t i = 20; i < r.size(); ++i) EXPECT_TRUE(r[i].has_pose()) << "frame " << i << " after the bad ones";

  EXPECT_EQ(service_->metrics().frames_rejected.load(), 4);
  EXPECT_EQ(service_->metrics().Rejections("frame.encoded.data"), 1);
  EXPECT_EQ(service_->metrics().Rejections("frame.raw.data"), 1);
}

TEST_F(ServiceTest, OpenIsValidatedFieldByField) {
  const Frames& f = Frames::Get();
  v1::TrackRequest open = Open(f.camera());
  open.mutable_open()->mutable_camera()->set_fx(std::nan(""));
  grpc::Status st = OpenOnly(open);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.camera.fx"));

  open = Open(f.camera());
  open.mutable_open()->mutable_camera()->set_cx(-5);
  st = OpenOnly(open);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.camera.cx"));

  open = Open(f.camera());
  open.mutable_open()->mutable_camera()->set_readout_s(std::nan(""));
  st = OpenOnly(open);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.camera.readout_s"));
  open.mutable_open()->mutable_camera()->set_readout_s(1.0);  // a second to read a frame: not a camera
  EXPECT_THAT(OpenOnly(open).error_message(), HasSubstr("open.camera.readout_s"));

  open = Open(f.camera());
  open.mutable_open()->clear_camera();
  EXPECT_EQ(OpenOnly(open).error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  open = Open(f.camera());
  open.mutable_open()->mutable_options()->mutable_tracker()->set_max_features(2);
  st = OpenOnly(open);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.options.tracker.max_features"));
  EXPECT_GE(service_->metrics().streams_refused.load(), 4);
}

TEST_F(ServiceTest, FieldsNotServedAreRefusedAsUnimplemented) {
  const Frames& f = Frames::Get();
  v1::TrackRequest open = Open(f.camera());
  open.mutable_open()->mutable_options()->mutable_estimator()->set_sampler(v1::SAMPLER_KIND_WEIGHTED);
  grpc::Status st = OpenOnly(open);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::UNIMPLEMENTED);
  EXPECT_THAT(st.error_message(), HasSubstr("open.options.estimator.sampler"));
}

// RaR per session: frames of a distorted camera are undistorted whole before tracking.
TEST_F(ServiceTest, UndistortFramesTracksADistortedCamera) {
  synth::SynthOptions so;
  so.frames = 24;
  so.width = 400;  // rendered larger than the lens' 320x240 view so it covers every pixel
  so.height = 300;
  auto seq = synth::RenderDistortedSequence(so, 320, 240);
  ASSERT_TRUE(seq.ok()) << seq.status();
  v1::TrackRequest open = Open(seq->camera);
  for (double d : seq->camera.distortion) open.mutable_open()->mutable_camera()->add_distortion(d);
  open.mutable_open()->mutable_options()->mutable_preprocess()->set_undistort_frames(true);
  std::vector<v1::TrackRequest> frames;
  for (size_t i = 0; i < seq->gray.size(); ++i) frames.push_back(RawFrame(seq->gray[i], seq->timestamps_s[i]));
  grpc::Status status;
  const auto r = RunLockstep(open, frames, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(r.size(), frames.size());
  int with_pose = 0;
  for (size_t i = 0; i < r.size(); ++i) {
    EXPECT_FALSE(r[i].has_error()) << "frame " << i << ": " << r[i].error().message();
    EXPECT_NE(r[i].state(), v1::TRACKING_STATE_REJECTED);
    with_pose += r[i].has_pose();
    int rar = 0;
    for (const auto& t : r[i].timings()) rar += t.stage() == "rar";
    EXPECT_EQ(rar, 1) << "frame " << i << " has no `rar` stage timing";
  }
  EXPECT_GE(with_pose, static_cast<int>(r.size()) - 8);
}

// The tracker's switches reach the session: with bundle adjustment every keyframe after the
// first window reports its solve time (stage `ba`); without ROTATION_ONLY poses the first frame
// has none; with anchored tracks every frame after the first reports the `anchor` stage (off by
// default, none does: GoodFramesAreTracked).
TEST_F(ServiceTest, TrackerSwitchesReachTheSession) {
  const Frames& f = Frames::Get();
  std::vector<v1::TrackRequest> frames;
  for (int i = 0; i < f.size(); ++i) frames.push_back(RawFrame(f.gray(i), i / 30.0));
  v1::TrackRequest open = Open(f.camera());
  open.mutable_open()->mutable_options()->mutable_tracker()->set_bundle_adjustment(true);
  open.mutable_open()->mutable_options()->mutable_tracker()->set_rotation_only_poses(false);
  open.mutable_open()->mutable_options()->mutable_tracker()->set_anchored_tracks(true);
  grpc::Status status;
  const auto r = RunLockstep(open, frames, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(r.size(), frames.size());
  EXPECT_EQ(r[0].state(), v1::TRACKING_STATE_INITIALIZING);
  EXPECT_FALSE(r[0].has_pose());
  int keyframes = 0, adjusted = 0, anchored = 0;
  for (const auto& response : r) {
    keyframes += response.keyframe();
    for (const auto& t : response.timings()) {
      adjusted += t.stage() == "ba";
      anchored += t.stage() == "anchor";
    }
  }
  EXPECT_EQ(anchored, static_cast<int>(r.size()) - 1);
  EXPECT_GE(keyframes, 3);
  EXPECT_GE(adjusted, 1) << "no keyframe reported a bundle adjustment";
  EXPECT_TRUE(r.back().has_pose()) << r.back().note();
}

TEST_F(ServiceTest, EverySchemeAndSamplerTracks) {
  const Frames& f = Frames::Get();
  std::vector<v1::TrackRequest> frames;
  for (int i = 0; i < f.size(); ++i) frames.push_back(RawFrame(f.gray(i), i / 30.0));
  for (auto scheme : {v1::ROBUST_SCHEME_RANSAC, v1::ROBUST_SCHEME_PREEMPTIVE_NISTER, v1::ROBUST_SCHEME_BRUMA,
                      v1::ROBUST_SCHEME_BREADTH_FIRST, v1::ROBUST_SCHEME_TIME_BUDGET}) {
    for (auto sampler : {v1::SAMPLER_KIND_UNIFORM, v1::SAMPLER_KIND_VALEN}) {
      v1::TrackRequest open = Open(f.camera());
      v1::EstimatorOptions* est = open.mutable_open()->mutable_options()->mutable_estimator();
      est->set_scheme(scheme);
      est->set_sampler(sampler);
      if (scheme == v1::ROBUST_SCHEME_BRUMA) {
        for (uint32_t b : {64, 70, 72, 80, 96, 192, 320, 1106}) est->add_block_sizes(b);
      }
      grpc::Status status;
      const auto r = RunLockstep(open, frames, &status);
      ASSERT_TRUE(status.ok()) << v1::RobustScheme_Name(scheme) << ": " << status.error_message();
      int with_pose = 0;
      for (const auto& response : r) with_pose += response.has_pose();
      EXPECT_GE(with_pose, f.size() - 8) << v1::RobustScheme_Name(scheme) << " " << v1::SamplerKind_Name(sampler);
    }
  }
  v1::TrackRequest open = Open(f.camera());
  open.mutable_open()->mutable_options()->mutable_estimator()->set_rejection_factor(1.5);
  const grpc::Status bad = OpenOnly(open);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(bad.error_message(), HasSubstr("rejection_factor"));
}

TEST_F(ServiceTest, PreprocessorDropsBlurredAndStaticFramesAndDeinterlaces) {
  const Frames& f = Frames::Get();
  v1::TrackRequest open = Open(f.camera());
  open.mutable_open()->mutable_options()->mutable_preprocess()->set_drop_blurred(true);
  open.mutable_open()->mutable_options()->mutable_preprocess()->set_clahe(true);
  std::vector<v1::TrackRequest> frames;
  for (int i = 0; i < 8; ++i) frames.push_back(RawFrame(f.gray(i), i / 30.0));
  cv::Mat blurred;
  cv::GaussianBlur(f.gray(8), blurred, cv::Size(0, 0), 4.0);
  frames.push_back(RawFrame(blurred, 8 / 30.0));  // 8: blurred
  frames.push_back(RawFrame(f.gray(9), 9 / 30.0));
  frames.push_back(RawFrame(f.gray(9), 10 / 30.0));  // 10: the same picture again
  v1::TrackRequest interlaced = RawFrame(f.gray(11), 11 / 30.0);
  interlaced.mutable_frame()->set_interlaced(true);  // 11: deinterlaced, then tracked
  frames.push_back(interlaced);
  grpc::Status status;
  const auto r = RunLockstep(open, frames, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(r.size(), frames.size());
  EXPECT_EQ(r[8].state(), v1::TRACKING_STATE_DROPPED);
  EXPECT_EQ(r[8].drop_reason(), v1::DROP_REASON_BLURRED);
  EXPECT_FALSE(r[8].note().empty());
  EXPECT_EQ(r[10].state(), v1::TRACKING_STATE_DROPPED);
  EXPECT_EQ(r[10].drop_reason(), v1::DROP_REASON_NO_MOTION);
  EXPECT_NE(r[11].state(), v1::TRACKING_STATE_REJECTED);
  auto stage_names = [](const v1::TrackResponse& response) {
    std::set<std::string> names;
    for (const auto& t : response.timings()) names.insert(t.stage());
    return names;
  };
  EXPECT_TRUE(stage_names(r[11]).count("videin"));
  EXPECT_TRUE(stage_names(r[5]).count("hequal"));
  EXPECT_TRUE(stage_names(r[5]).count("frade"));
}

// Runs an Ingest stream to its end; returns the frame responses.
std::vector<v1::TrackResponse> RunIngest(v1::MarrtService::Stub* stub, const v1::IngestRequest& request,
                                         grpc::Status* status) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto reader = stub->Ingest(&ctx, request);
  std::vector<v1::TrackResponse> out;
  v1::TrackResponse r;
  while (reader->Read(&r)) {
    if (r.state() != v1::TRACKING_STATE_UNSPECIFIED) out.push_back(r);
  }
  *status = reader->Finish();
  return out;
}

TEST_F(ServiceTest, IngestReadsAGStreamerSourceItOpensItself) {
  v1::IngestRequest request;
  request.set_source("testsrc:width=320,height=240,live=false,num-buffers=12");
  *request.mutable_session() = Open(Frames::Get().camera()).open();
  grpc::Status status;
  const auto r = RunIngest(stub_.get(), request, &status);
  EXPECT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(r.size(), 12u);
  for (size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i].frame_index(), i);
    EXPECT_NE(r[i].state(), v1::TRACKING_STATE_DROPPED) << "a finite source must not lose frames";
    if (i > 0) {
      EXPECT_GT(r[i].timestamp_s(), r[i - 1].timestamp_s());
    }
  }
}

TEST_F(ServiceTest, IngestTracksARenderedVideoFile) {
  // The rendered orbit as an MJPEG AVI, made with GStreamer as a camera recording would be.
  const Frames& f = Frames::Get();
  const std::string dir = ::testing::TempDir() + "/ingest_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  for (int i = 0; i < f.size(); ++i) cv::imwrite(cv::format("%s/%06d.png", dir.c_str(), i), f.gray(i));
  const std::string video = dir + "/orbit.avi";
  const std::string cmd = "gst-launch-1.0 -q multifilesrc location=" + dir +
                          "/%06d.png index=0 caps=image/png,framerate=30/1 ! pngdec ! videoconvert ! "
                          "jpegenc quality=98 ! avimux ! filesink location=" +
                          video + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;

  v1::IngestRequest request;
  request.set_source("file://" + video);
  *request.mutable_session() = Open(f.camera()).open();
  grpc::Status status;
  const auto r = RunIngest(stub_.get(), request, &status);
  EXPECT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(static_cast<int>(r.size()), f.size());
  int with_pose = 0;
  for (const auto& response : r) with_pose += response.has_pose();
  EXPECT_GE(with_pose, f.size() - 8);
  std::filesystem::remove_all(dir);
}

TEST_F(ServiceTest, IngestNamesWhatIsWrong) {
  v1::IngestRequest request;
  request.set_source("file:///nonexistent/clip.mp4");
  *request.mutable_session() = Open(Frames::Get().camera()).open();
  grpc::Status status;
  RunIngest(stub_.get(), request, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(status.error_message(), HasSubstr("/nonexistent/clip.mp4"));

  request.set_source("testsrc:width=160,height=120,live=false,num-buffers=3");
  RunIngest(stub_.get(), request, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("160x120"));

  request.set_source("");
  RunIngest(stub_.get(), request, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("request.source"));

  request.set_source("ftp://example/x");
  RunIngest(stub_.get(), request, &status);
  EXPECT_NE(status.error_code(), grpc::StatusCode::OK);
  EXPECT_THAT(status.error_message(), HasSubstr("ftp://example/x"));
}

TEST_F(ServiceTest, FirstMessageMustBeOpen) {
  const Frames& f = Frames::Get();
  grpc::ClientContext ctx;
  auto stream = stub_->Track(&ctx);
  stream->Write(RawFrame(f.gray(0), 0));
  stream->WritesDone();
  v1::TrackResponse r;
  while (stream->Read(&r)) {
  }
  const grpc::Status st = stream->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open"));
}

TEST_F(ServiceTest, MaxSessionsAnswersResourceExhausted) {
  server_->Shutdown();
  StartServer(/*max_sessions=*/1);
  const Frames& f = Frames::Get();
  grpc::ClientContext first_ctx;
  auto first = stub_->Track(&first_ctx);
  ASSERT_TRUE(first->Write(Open(f.camera())));
  v1::TrackResponse r;
  ASSERT_TRUE(first->Read(&r));
  ASSERT_TRUE(r.has_started());

  EXPECT_EQ(OpenOnly(Open(f.camera())).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);

  first->WritesDone();
  while (first->Read(&r)) {
  }
  EXPECT_TRUE(first->Finish().ok());
  // The slot is free again.
  EXPECT_TRUE(OpenOnly(Open(f.camera())).ok());
}

TEST_F(ServiceTest, EveryFrameIsAnsweredOnceEvenWhenFramesAreDropped) {
  const Frames& f = Frames::Get();
  grpc::ClientContext ctx;
  auto stream = stub_->Track(&ctx);
  ASSERT_TRUE(stream->Write(Open(f.camera())));
  // Send everything without waiting: frames arriving while the worker is busy are superseded.
  constexpr int kFrames = 48;
  std::thread writer([&] {
    for (int i = 0; i < kFrames; ++i) stream->Write(RawFrame(f.gray(i % f.size()), i / 30.0));
    stream->WritesDone();
  });
  std::multiset<uint64_t> answered;
  int dropped = 0;
  v1::TrackResponse r;
  while (stream->Read(&r)) {
    if (r.has_started()) continue;
    answered.insert(r.frame_index());
    if (r.state() == v1::TRACKING_STATE_DROPPED) {
      EXPECT_EQ(r.drop_reason(), v1::DROP_REASON_SUPERSEDED);
      ++dropped;
    }
  }
  writer.join();
  EXPECT_TRUE(stream->Finish().ok());
  ASSERT_EQ(answered.size(), static_cast<size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) EXPECT_EQ(answered.count(i), 1u) << "frame " << i;
  EXPECT_EQ(service_->metrics().frames_dropped.load(), dropped);
  EXPECT_EQ(service_->metrics().frames_processed.load() + dropped, kFrames);
}

TEST_F(ServiceTest, ClientThatVanishesCostsNothing) {
  const Frames& f = Frames::Get();
  for (int round = 0; round < 3; ++round) {
    auto ctx = std::make_unique<grpc::ClientContext>();
    auto stream = stub_->Track(ctx.get());
    ASSERT_TRUE(stream->Write(Open(f.camera())));
    for (int i = 0; i < 4; ++i) stream->Write(RawFrame(f.gray(i), i / 30.0));
    ctx->TryCancel();  // the client disappears mid-stream
    v1::TrackResponse r;
    while (stream->Read(&r)) {
    }
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
  }
  // The server still serves, and the vanished streams are gone.
  grpc::Status status;
  const auto r = RunLockstep(Open(f.camera()), {RawFrame(f.gray(0), 0)}, &status);
  EXPECT_TRUE(status.ok());
  EXPECT_EQ(r.size(), 1u);
  for (int i = 0; i < 100 && service_->active_streams() > 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(service_->active_streams(), 0);
}

v1::CalibrateRequest ChessboardConfig(const std::string& store_as = "") {
  v1::CalibrateRequest r;
  r.mutable_config()->set_board(v1::BOARD_TYPE_CHESSBOARD);
  r.mutable_config()->set_columns(9);
  r.mutable_config()->set_rows(6);
  r.mutable_config()->set_square_size_m(0.025);
  r.mutable_config()->set_store_as(store_as);
  return r;
}

v1::CalibrateRequest PngView(const cv::Mat& gray) {
  std::vector<uchar> png;
  cv::imencode(".png", gray, png);
  v1::CalibrateRequest r;
  r.mutable_frame()->mutable_encoded()->set_encoding(v1::IMAGE_ENCODING_PNG);
  r.mutable_frame()->mutable_encoded()->set_data(png.data(), png.size());
  return r;
}

TEST_F(ServiceTest, CalibrateMatchesTheReferenceAndStoresTheResultForTrack) {
  grpc::ClientContext ctx;
  v1::CalibrateResponse result;
  auto writer = stub_->Calibrate(&ctx, &result);
  ASSERT_TRUE(writer->Write(ChessboardConfig("left")));
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    const cv::Mat view =
        cv::imread(std::string(MARRT_SOURCE_DIR) + cv::format("/tests/data/calib_chessboard/left%02d.jpg", i),
                   cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(view.empty());
    ASSERT_TRUE(writer->Write(PngView(view)));
  }
  ASSERT_TRUE(writer->Write(PngView(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)))));  // no board
  v1::CalibrateRequest truncated = PngView(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)));
  truncated.mutable_frame()->mutable_encoded()->mutable_data()->resize(100);
  ASSERT_TRUE(writer->Write(truncated));
  writer->WritesDone();
  const grpc::Status status = writer->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  // OpenCV's reference calibration of this sample (tests/data/left_intrinsics.yml).
  EXPECT_NEAR(result.camera().fx(), 535.92, 1.0);
  EXPECT_NEAR(result.camera().fy(), 535.92, 1.0);
  EXPECT_NEAR(result.camera().cx(), 342.28, 1.0);
  EXPECT_NEAR(result.camera().cy(), 235.57, 1.0);
  EXPECT_EQ(result.views_used(), 13u);
  EXPECT_EQ(result.per_view_error_px_size(), 13);
  ASSERT_EQ(result.rejected_size(), 2);
  EXPECT_EQ(result.rejected(0).index(), 13u);
  EXPECT_THAT(result.rejected(0).reason(), HasSubstr("no 9x6 chessboard"));
  EXPECT_EQ(result.rejected(1).index(), 14u);
  EXPECT_THAT(result.rejected(1).reason(), HasSubstr("frame.encoded.data"));
  EXPECT_THAT(result.yaml(), HasSubstr("camera_matrix"));

  // A Track session opens with the stored calibration instead of explicit intrinsics.
  v1::TrackRequest open;
  open.mutable_open()->set_calibration_name("left");
  EXPECT_TRUE(OpenOnly(open).ok());
  open.mutable_open()->set_calibration_name("right");
  const grpc::Status missing = OpenOnly(open);
  EXPECT_EQ(missing.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(missing.error_message(), HasSubstr("open.calibration_name"));
}

TEST_F(ServiceTest, CalibrateRefusesBadConfigAndTooFewViews) {
  {
    grpc::ClientContext ctx;
    v1::CalibrateResponse result;
    auto writer = stub_->Calibrate(&ctx, &result);
    v1::CalibrateRequest bad = ChessboardConfig();
    bad.mutable_config()->set_square_size_m(-1);
    writer->Write(bad);
    writer->WritesDone();
    const grpc::Status st = writer->Finish();
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(st.error_message(), HasSubstr("square_size_m"));
  }
  {
    grpc::ClientContext ctx;
    v1::CalibrateResponse result;
    auto writer = stub_->Calibrate(&ctx, &result);
    writer->Write(PngView(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90))));
    writer->WritesDone();
    EXPECT_EQ(writer->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {
    grpc::ClientContext ctx;
    v1::CalibrateResponse result;
    auto writer = stub_->Calibrate(&ctx, &result);
    writer->Write(ChessboardConfig());
    writer->Write(PngView(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90))));
    writer->WritesDone();
    const grpc::Status st = writer->Finish();
    EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_THAT(st.error_message(), HasSubstr("0 accepted, 1 rejected"));
    EXPECT_THAT(st.error_message(), HasSubstr("no 9x6 chessboard found"));
  }
}

TEST_F(ServiceTest, ResetAndCloseAreAcknowledged) {
  const Frames& f = Frames::Get();
  grpc::ClientContext ctx;
  auto stream = stub_->Track(&ctx);
  ASSERT_TRUE(stream->Write(Open(f.camera())));
  v1::TrackResponse r;
  ASSERT_TRUE(stream->Read(&r));
  v1::TrackRequest reset;
  reset.mutable_control()->mutable_reset();
  ASSERT_TRUE(stream->Write(reset));
  ASSERT_TRUE(stream->Read(&r));
  EXPECT_TRUE(r.control().has_reset());
  v1::TrackRequest anchor;
  anchor.mutable_control()->mutable_place_anchor()->set_u(10);
  ASSERT_TRUE(stream->Write(anchor));
  ASSERT_TRUE(stream->Read(&r));
  EXPECT_EQ(r.error().field(), "control.place_anchor.anchor_id");
  EXPECT_EQ(r.error().code(), v1::ERROR_CODE_INVALID_ARGUMENT);
  // Before any pose there is nothing to hit.
  anchor.mutable_control()->mutable_place_anchor()->set_anchor_id("table");
  ASSERT_TRUE(stream->Write(anchor));
  ASSERT_TRUE(stream->Read(&r));
  EXPECT_EQ(r.error().field(), "control.place_anchor");
  EXPECT_EQ(r.error().code(), v1::ERROR_CODE_FAILED_PRECONDITION);
  EXPECT_THAT(r.error().message(), HasSubstr("no pose"));
  v1::TrackRequest close;
  close.mutable_control()->mutable_close();
  ASSERT_TRUE(stream->Write(close));
  ASSERT_TRUE(stream->Read(&r));
  EXPECT_TRUE(r.control().has_close());
  EXPECT_FALSE(stream->Read(&r));
  EXPECT_TRUE(stream->Finish().ok());
}

// SCal over gRPC: a reference in the open message or as a control; a known distance between two
// tracked pixels upgrades the map and every later response says it is metric; bad references
// name their field.
TEST_F(ServiceTest, SetScaleMakesTheMapMetricAndNamesBadFields) {
  const Frames& f = Frames::Get();
  v1::TrackRequest bad_open = Open(f.camera());
  bad_open.mutable_open()->mutable_scale_reference()->mutable_chessboard()->set_columns(8);
  bad_open.mutable_open()->mutable_scale_reference()->mutable_chessboard()->set_rows(6);
  const grpc::Status refused = OpenOnly(bad_open);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(refused.error_message(), HasSubstr("open.scale_reference.chessboard.square_size_m"));

  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto stream = stub_->Track(&ctx);
  v1::TrackRequest open = Open(f.camera());
  open.mutable_open()->mutable_outputs()->set_features(true);
  ASSERT_TRUE(stream->Write(open));
  v1::TrackResponse r;
  ASSERT_TRUE(stream->Read(&r));
  // Before any map: a camera height waits for one.
  v1::TrackRequest height;
  height.mutable_control()->mutable_set_scale()->mutable_camera_height()->set_height_m(1.45);
  ASSERT_TRUE(stream->Write(height));
  ASSERT_TRUE(stream->Read(&r));
  EXPECT_TRUE(r.control().scale_set().pending()) << r.DebugString();
  EXPECT_FALSE(r.control().scale_set().applied());
  v1::TrackRequest bad;
  bad.mutable_control()->mutable_set_scale()->mutable_camera_height()->set_height_m(-1.0);
  ASSERT_TRUE(stream->Write(bad));
  ASSERT_TRUE(stream->Read(&r));
  EXPECT_EQ(r.error().field(), "control.set_scale.camera_height.height_m");
  EXPECT_EQ(r.error().code(), v1::ERROR_CODE_INVALID_ARGUMENT);

  const int half = f.size() * 2 / 3;
  v1::TrackResponse last;
  for (int i = 0; i < half; ++i) {
    ASSERT_TRUE(stream->Write(RawFrame(f.gray(i), i / 30.0)));
    ASSERT_TRUE(stream->Read(&last));
  }
  ASSERT_TRUE(last.has_pose()) << last.note();
  // Two tracked features with map points, far apart: "they are 1.5 m apart".
  const v1::Feature* a = nullptr;
  const v1::Feature* b = nullptr;
  double best = 0.0;
  for (const v1::Feature& p : last.features()) {
    for (const v1::Feature& q : last.features()) {
      const double d = std::hypot(p.u() - q.u(), p.v() - q.v());
      if (p.point_id() != 0 && q.point_id() != 0 && d > best) best = d, a = &p, b = &q;
    }
  }
  ASSERT_NE(a, nullptr);
  v1::TrackRequest known;
  v1::KnownDistance* k = known.mutable_control()->mutable_set_scale()->mutable_known_distance();
  k->set_u1(a->u());
  k->set_v1(a->v());
  k->set_u2(b->u());
  k->set_v2(b->v());
  k->set_distance_m(1.5);
  ASSERT_TRUE(stream->Write(known));
  ASSERT_TRUE(stream->Read(&r));
  ASSERT_TRUE(r.control().scale_set().applied()) << r.DebugString();
  EXPECT_GT(r.control().scale_set().metres_per_unit(), 0.0);
  EXPECT_GT(r.control().scale_set().support(), 0u);
  int metric = 0, posed = 0;
  for (int i = half; i < f.size(); ++i) {
    ASSERT_TRUE(stream->Write(RawFrame(f.gray(i), i / 30.0)));
    ASSERT_TRUE(stream->Read(&r));
    posed += r.has_pose();
    metric += r.scale_is_metric();
  }
  EXPECT_GT(posed, 0);
  EXPECT_EQ(metric, posed);
  stream->WritesDone();
  while (stream->Read(&r)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
}

// The Register over gRPC: a tap places an anchor, the model on it comes back as model-view and
// projection matrices that put it where it was tapped, depth maps arrive as 16-bit PNG of the
// frame's view, and composited frames are JPEGs of the frame with the model drawn in.
TEST_F(ServiceTest, RegisterPlacesAModelByTapAndSendsDepthAndComposites) {
  const Frames& f = Frames::Get();
  v1::TrackRequest open = Open(f.camera());
  v1::OutputSpec* outputs = open.mutable_open()->mutable_outputs();
  outputs->mutable_depth()->set_enabled(true);
  outputs->mutable_composite()->set_enabled(true);
  v1::VirtualModel* model = open.mutable_open()->add_models();
  model->set_model_id("box");
  model->set_primitive(v1::PRIMITIVE_CUBE);
  model->set_anchor_id("tap");
  // The map is not metric: a cube a tenth of the tap distance across, standing on the surface.
  constexpr double kCubeScale = 0.1;
  model->set_scale(kCubeScale);

  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  auto stream = stub_->Track(&ctx);
  v1::TrackResponse r;
  ASSERT_TRUE(stream->Write(open));
  ASSERT_TRUE(stream->Read(&r));
  ASSERT_TRUE(r.has_started());
  const cv::Point2d tap(0.5 * f.camera().width, 0.6 * f.camera().height);
  bool placed = false;
  int depth_maps = 0, composites = 0, model_views = 0;
  Eigen::Vector3d tapped_world;  // ground truth: the surface point under the tap
  int drawn = 0, hidden = 0;     // frames where the model is seen / hidden by the real scene
  // Pixels around the cube's centre where ground truth has it in view / behind a real surface,
  // and how many of them show the model. Judged over the run: at a real edge the estimated
  // depth's edge lies a few pixels off, frame by frame.
  int visible_pixels = 0, visible_coloured = 0, hidden_pixels = 0, hidden_coloured = 0;
  double cube_half_diagonal_m = 0.0;
  std::vector<double> errors;
  for (int i = 0; i < f.size(); ++i) {
    ASSERT_TRUE(stream->Write(RawFrame(f.gray(i), i / 30.0)));
    ASSERT_TRUE(stream->Read(&r));
    ASSERT_EQ(r.frame_index(), static_cast<uint64_t>(i));
    if (r.has_composite()) {
      ++composites;
      const std::string& jpeg = r.composite().data();
      const cv::Mat image = cv::imdecode(
          cv::Mat(1, static_cast<int>(jpeg.size()), CV_8U, const_cast<char*>(jpeg.data())), cv::IMREAD_COLOR);
      ASSERT_EQ(image.cols, f.camera().width);
      ASSERT_EQ(image.rows, f.camera().height);
      if (r.model_views_size() == 1) {
        // The cube is drawn around its centre (half a side above the tapped point) where that
        // point is in view, and hidden where a real surface lies in front of it (ground truth by
        // ray casting).
        const cv::Point2d at =
            eval::ProjectModelPoint(r.model_views(0), image.cols, image.rows, Eigen::Vector3d(0.0, 0.0, 0.5));
        // The frames are grey and the cube's faces coloured (JPEG keeps grey within a few
        // levels): the coloured pixels around its centre say where it was drawn.
        const cv::Rect box(static_cast<int>(at.x) - 2, static_cast<int>(at.y) - 2, 5, 5);
        const Eigen::Vector3d centre = f.world_from_cam(i).translation;
        const double tapped_distance = (tapped_world - centre).norm();
        int coloured = 0, behind = 0, coloured_behind = 0;
        for (int y = box.y; y < box.y + box.height; ++y) {
          for (int x = box.x; x < box.x + box.width; ++x) {
            const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
            const bool colour = std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) > 30;
            coloured += colour ? 1 : 0;
            // Ground truth: a real surface in front of the whole cube along this pixel's ray and
            // those 3 px around it (the pose and the depth edges are good to a pixel or two).
            bool blocked = true;
            for (const cv::Point d :
                 {cv::Point(0, 0), cv::Point(3, 0), cv::Point(-3, 0), cv::Point(0, 3), cv::Point(0, -3)}) {
              const Eigen::Vector2d xy = f.camera().PixelToNormalized({x + d.x, y + d.y});
              const Eigen::Vector3d dir =
                  f.world_from_cam(i).rotation * Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
              const auto hit = f.scene().RayCast(centre, dir);
              blocked = blocked && hit && hit->t < tapped_distance - 2.0 * cube_half_diagonal_m;
            }
            if (blocked) {
              ++behind;
              coloured_behind += colour ? 1 : 0;
            }
          }
        }
        const auto blocker = f.scene().RayCast(centre, tapped_world - centre);
        ASSERT_TRUE(blocker.has_value());
        if (blocker->t > 0.97 && behind == 0) {
          ++drawn;
          visible_pixels += box.area();
          visible_coloured += coloured;
        }
        if (behind >= 10) {
          ++hidden;
          hidden_pixels += behind;
          hidden_coloured += coloured_behind;
        }
      }
    }
    if (r.has_depth()) {
      ++depth_maps;
      EXPECT_EQ(r.depth().encoding(), v1::DEPTH_ENCODING_PNG16_MM);
      const std::string& png = r.depth().data();
      const cv::Mat mm = cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8U, const_cast<char*>(png.data())),
                                      cv::IMREAD_UNCHANGED);
      ASSERT_EQ(mm.type(), CV_16U);
      EXPECT_EQ(mm.cols, static_cast<int>(r.depth().width()));
      EXPECT_GT(cv::countNonZero(mm) / static_cast<double>(mm.total()), 0.3) << "frame " << i;
      EXPECT_FALSE(r.depth().metric());
    }
    if (r.model_views_size() > 0) {
      ++model_views;
      EXPECT_EQ(r.model_views(0).model_id(), "box");
      EXPECT_EQ(r.model_views(0).model_view_size(), 16);
      EXPECT_EQ(r.model_views(0).projection_size(), 16);
      // The anchor stays on the surface point that was tapped: its ground-truth projection.
      const cv::Point2d at = eval::ProjectModelOrigin(r.model_views(0), f.camera().width, f.camera().height);
      const Eigen::Vector3d p = f.world_from_cam(i).Inverse() * tapped_world;
      const Eigen::Vector2d truth = f.camera().NormalizedToPixel(p.head<2>() / p.z());
      errors.push_back(std::hypot(at.x - truth.x(), at.y - truth.y()));
    }
    // The tap waits for the third depth map: the map initialised on frame 1 of this fast orbit
    // is locally off by several per cent for its first frames (measured: 11 % at the tap on
    // frame 4, 1 % from frame 6 on), and an anchor placed then stays where the young map put it.
    if (!placed && r.has_pose() && depth_maps >= 3) {
      v1::TrackRequest place;
      place.mutable_control()->mutable_place_anchor()->set_anchor_id("tap");
      place.mutable_control()->mutable_place_anchor()->set_u(tap.x);
      place.mutable_control()->mutable_place_anchor()->set_v(tap.y);
      ASSERT_TRUE(stream->Write(place));
      ASSERT_TRUE(stream->Read(&r));
      ASSERT_TRUE(r.control().has_anchor_placed()) << r.error().field() << ": " << r.error().message();
      EXPECT_EQ(r.control().anchor_placed().anchor_id(), "tap");
      EXPECT_FALSE(r.note().empty());
      std::printf("anchor placed at frame %d: %s\n", i, r.note().c_str());
      placed = true;
      const Rigid3d& world_from_cam = f.world_from_cam(i);
      const Eigen::Vector2d ray = f.camera().PixelToNormalized({tap.x, tap.y});
      const auto hit = f.scene().RayCast(world_from_cam.translation,
                                         world_from_cam.rotation * Eigen::Vector3d(ray.x(), ray.y(), 1.0));
      ASSERT_TRUE(hit.has_value());
      tapped_world =
          world_from_cam.translation + hit->t * (world_from_cam.rotation * Eigen::Vector3d(ray.x(), ray.y(), 1.0));
      // The cube's side is kCubeScale of the tap distance, in metres too.
      cube_half_diagonal_m = 0.5 * std::sqrt(3.0) * kCubeScale * (tapped_world - world_from_cam.translation).norm();
    }
  }
  stream->WritesDone();
  EXPECT_TRUE(stream->Finish().ok());
  EXPECT_TRUE(placed);
  EXPECT_EQ(composites, f.size()) << "every frame is composited (without models before the tap)";
  EXPECT_GE(depth_maps, 5);
  EXPECT_GE(model_views, 5);
  std::sort(errors.begin(), errors.end());
  ASSERT_FALSE(errors.empty());
  std::printf("anchor against ground truth over %zu frames: median %.2f px, max %.2f px\n", errors.size(),
              errors[errors.size() / 2], errors.back());
  EXPECT_LE(errors[errors.size() / 2], 2.0);
  std::printf("model in view in %d frames (%d of %d pixels show it), behind real surfaces in %d (%d of %d show it)\n",
              drawn, visible_coloured, visible_pixels, hidden, hidden_coloured, hidden_pixels);
  EXPECT_GE(drawn, 3);
  EXPECT_GE(hidden, 3);
  EXPECT_GE(visible_coloured, 0.8 * visible_pixels) << "the model is not drawn where it is in view";
  EXPECT_LE(hidden_coloured, 0.25 * hidden_pixels) << "the model shows through real surfaces";
}

TEST_F(ServiceTest, BadModelsAndAnchorsAreRefusedNamingTheField) {
  const Frames& f = Frames::Get();
  v1::TrackRequest open = Open(f.camera());
  open.mutable_open()->add_models()->set_model_id("m");
  grpc::Status st = OpenOnly(open);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.models[0].source"));

  open = Open(f.camera());
  v1::VirtualModel* m = open.mutable_open()->add_models();
  m->set_model_id("m");
  m->set_mesh_data("v 0 0 0\nf 1 2 3\n");
  m->set_mesh_format(v1::MESH_FORMAT_OBJ);
  st = OpenOnly(open);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.models[0]"));
  EXPECT_THAT(st.error_message(), HasSubstr("out of range"));

  open = Open(f.camera());
  for (const char* id : {"a", "a"}) {
    v1::VirtualModel* cube = open.mutable_open()->add_models();
    cube->set_model_id(id);
    cube->set_primitive(v1::PRIMITIVE_CUBE);
  }
  st = OpenOnly(open);
  EXPECT_THAT(st.error_message(), HasSubstr("open.models[1].model_id"));

  open = Open(f.camera());
  v1::Anchor* anchor = open.mutable_open()->add_anchors();
  anchor->set_anchor_id("x");
  anchor->mutable_world_from_anchor()->mutable_translation()->set_x(NAN);
  st = OpenOnly(open);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.anchors[0].world_from_anchor"));

  open = Open(f.camera());
  open.mutable_open()->mutable_options()->mutable_depth()->set_num_disparities(40);
  st = OpenOnly(open);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.options.depth.num_disparities"));

  open = Open(f.camera());
  open.mutable_open()->mutable_outputs()->set_composite_jpeg_quality(101);
  EXPECT_THAT(OpenOnly(open).error_message(), HasSubstr("open.outputs.composite_jpeg_quality"));
}

// Without an OpenGL ES context (here: an EGL platform that does not exist) a session that asks
// for composited frames is refused naming the output; one that does not ask is served.
TEST_F(ServiceTest, CompositesAreRefusedWhenEglCannotStart) {
  const Frames& f = Frames::Get();
  setenv("MARRT_EGL_PLATFORM", "none", 1);
  v1::TrackRequest open = Open(f.camera());
  open.mutable_open()->mutable_outputs()->mutable_composite()->set_enabled(true);
  const grpc::Status refused = OpenOnly(open);
  open.mutable_open()->mutable_outputs()->mutable_composite()->set_enabled(false);
  open.mutable_open()->mutable_outputs()->mutable_depth()->set_enabled(true);
  const grpc::Status served = OpenOnly(open);
  unsetenv("MARRT_EGL_PLATFORM");
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(refused.error_message(), HasSubstr("open.outputs.composite"));
  EXPECT_THAT(refused.error_message(), HasSubstr("MARRT_EGL_PLATFORM"));
  EXPECT_TRUE(served.ok()) << served.error_message();
  EXPECT_GE(service_->metrics().streams_refused.load(), 1);
}

// Two cameras in one session: the second joins the first one's map (it sees the scene from views
// the first has mapped) and from then on reports its poses in the same world frame, as equal to
// the first camera's for the same view as tracking allows; until then it waits, without a map
// of its own.
TEST_F(ServiceTest, ASecondCameraJoinsTheSessionsMapAndWorldFrame) {
  const Frames& f = Frames::Get();
  auto pose_of = [](const v1::TrackResponse& r) {
    const auto& q = r.world_from_cam().rotation();
    const auto& t = r.world_from_cam().translation();
    return Rigid3d(Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()), Eigen::Vector3d(t.x(), t.y(), t.z()));
  };
  grpc::ClientContext ctx_a, ctx_b;
  ctx_a.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  ctx_b.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  auto a = stub_->Track(&ctx_a);
  v1::TrackRequest open_a = Open(f.camera());
  open_a.mutable_open()->set_session_id("shared");
  open_a.mutable_open()->set_camera_id("cam0");
  v1::TrackResponse r;
  ASSERT_TRUE(a->Write(open_a));
  ASSERT_TRUE(a->Read(&r));
  ASSERT_TRUE(r.started().created());
  std::map<int, Rigid3d> poses_a;
  auto step_a = [&](int i) {
    ASSERT_TRUE(a->Write(RawFrame(f.gray(i), i / 30.0)));
    ASSERT_TRUE(a->Read(&r));
    if (r.has_pose()) poses_a[i] = pose_of(r);
  };
  for (int i = 0; i < 12; ++i) step_a(i);

  auto b = stub_->Track(&ctx_b);
  v1::TrackRequest open_b = Open(f.camera());
  open_b.mutable_open()->set_session_id("shared");
  open_b.mutable_open()->set_camera_id("cam1");
  open_b.mutable_open()->set_join_mode(v1::JOIN_MODE_JOIN);
  ASSERT_TRUE(b->Write(open_b));
  ASSERT_TRUE(b->Read(&r));
  ASSERT_TRUE(r.has_started()) << r.error().message();
  EXPECT_FALSE(r.started().created());
  // The second camera replays the first one's views from frame 8 on, a frame behind it.
  int joined_at = -1, waited = 0;
  std::vector<double> translation_gap, rotation_gap_deg;
  for (int i = 12; i < f.size(); ++i) {
    // The second camera's frame first: its first one finds no map shared yet, and waits.
    const int j = i - 4;
    ASSERT_TRUE(b->Write(RawFrame(f.gray(j), j / 30.0)));
    ASSERT_TRUE(b->Read(&r));
    const v1::TrackResponse response_b = r;
    step_a(i);
    r = response_b;
    if (joined_at < 0 && r.state() == v1::TRACKING_STATE_INITIALIZING) {
      EXPECT_EQ(r.state(), v1::TRACKING_STATE_INITIALIZING);
      EXPECT_THAT(r.note(), HasSubstr("joining the session's map"));
      ++waited;
      continue;
    }
    if (joined_at < 0) {
      joined_at = j;
      EXPECT_EQ(r.state(), v1::TRACKING_STATE_RELOCALIZED);
      EXPECT_THAT(r.note(), HasSubstr("joined the session's map"));
    }
    ASSERT_TRUE(r.has_pose()) << "frame " << j << ": " << r.note();
    ASSERT_EQ(poses_a.count(j), 1u);
    const Rigid3d pa = poses_a.at(j), pb = pose_of(r);
    translation_gap.push_back((pa.translation - pb.translation).norm());
    rotation_gap_deg.push_back(RotationAngleDeg(pa.rotation, pb.rotation));
  }
  a->WritesDone();
  b->WritesDone();
  while (a->Read(&r)) {
  }
  while (b->Read(&r)) {
  }
  EXPECT_TRUE(a->Finish().ok());
  EXPECT_TRUE(b->Finish().ok());
  ASSERT_GE(joined_at, 0) << "the second camera never joined";
  EXPECT_GE(waited, 1);
  EXPECT_LE(waited, 4);
  // The first camera moves about one map unit a frame here, the scene is ~15 units away: the two
  // cameras agree on the same view to a tenth of a frame's motion (measured 0.10-0.11 units,
  // 0.36-0.45 deg: the first camera's pose came from its map of that moment, the second's from
  // the map a few frames later).
  std::sort(translation_gap.begin(), translation_gap.end());
  std::sort(rotation_gap_deg.begin(), rotation_gap_deg.end());
  std::printf(
      "joined at frame %d after %d frames; same view, two cameras: median %.4f units (max %.4f), %.3f deg (max %.3f)\n",
      joined_at, waited, translation_gap[translation_gap.size() / 2], translation_gap.back(),
      rotation_gap_deg[rotation_gap_deg.size() / 2], rotation_gap_deg.back());
  EXPECT_LE(translation_gap.back(), 0.2);
  EXPECT_LE(rotation_gap_deg.back(), 1.0);
  // Camera ids are unique in a session.
  grpc::ClientContext ctx_c;
  auto c = stub_->Track(&ctx_c);
  open_b.mutable_open()->set_session_id("shared");
  open_b.mutable_open()->set_camera_id("cam9");
  ASSERT_TRUE(c->Write(open_b));
  c->WritesDone();
  while (c->Read(&r)) {
  }
  EXPECT_EQ(c->Finish().error_code(), grpc::StatusCode::NOT_FOUND) << "the session ended with its cameras";
}

}  // namespace
}  // namespace marrt
