// Admission by CPU load (capacity_guard.h, cpu_load.h): the meter's average follows the CPU
// time per second of a clock driven by hand; the verdict admits while one more stream's expected
// cost fits under the limit and refuses past it naming the load, the limit and the flag; and a
// real server refuses a second stream with RESOURCE_EXHAUSTED and a retry trailer while the
// first one keeps its cores busy, and admits it once the first has gone.
#include "server/service/capacity_guard.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "marrt/v1/marrt.grpc.pb.h"
#include "server/service/marrt_service.h"
#include "tests/support/loopback_service.h"

namespace marrt {
namespace {

using ::testing::HasSubstr;

TEST(CpuLoadMeter, FollowsTheCoresUsedAndForgetsThem) {
  double cpu = 0.0, now = 0.0;
  CpuLoadMeterOptions options;
  options.window_s = 1.0;
  options.period_s = 0.0;  // no thread: sampled by hand
  CpuLoadMeter meter(
      options, [&] { return cpu; }, [&] { return now; });
  EXPECT_EQ(meter.cores_used(), 0.0);
  for (int i = 0; i < 40; ++i) {  // 1.5 cores for 10 s
    now += 0.25;
    cpu += 1.5 * 0.25;
    meter.Sample();
  }
  EXPECT_NEAR(meter.cores_used(), 1.5, 1e-3);
  const double busy = meter.cores_used();
  for (int i = 0; i < 4; ++i) {  // idle for one window: e^-1 of it left
    now += 0.25;
    meter.Sample();
  }
  EXPECT_NEAR(meter.cores_used(), busy * std::exp(-1.0), 1e-12);
  meter.Sample();  // no time passed: nothing changes
  EXPECT_NEAR(meter.cores_used(), busy * std::exp(-1.0), 1e-12);
}

LoadPicture Load(double used, int running, int recent = 0, double known = 0.0) {
  LoadPicture load;
  load.used_cores = used;
  load.usable_cores = 2.0;
  load.running = running;
  load.recent = recent;
  load.known_per_stream = known;
  return load;
}

TEST(CapacityGuard, AdmitsWhileOneMoreFitsAndRefusesPastTheLimit) {
  CapacityGuardOptions options;
  options.max_cpu_load = 0.9;                                           // of 2 cores: 1.8
  EXPECT_TRUE(JudgeAdmission(Load(1.5, 8), options).ok());              // 1.5 + 0.1875 <= 1.8
  EXPECT_TRUE(JudgeAdmission(Load(0.0, 0), options).ok());              // nothing runs: always admitted
  EXPECT_TRUE(JudgeAdmission(Load(1.99, 0), options).ok());             // (load from elsewhere: not ours to judge)
  const absl::Status refused = JudgeAdmission(Load(1.65, 8), options);  // 1.65 + 0.21 > 1.8
  EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(std::string(refused.message()), HasSubstr("8 streams use 1.65 of its 2.00 cores"));
  EXPECT_THAT(std::string(refused.message()), HasSubstr("--max-cpu-load 0.90"));
  EXPECT_THAT(std::string(refused.message()), HasSubstr("try again in 3 s"));
  // Two of eight just admitted: the six settled ones cost 0.2 each, the two and the next one too.
  EXPECT_FALSE(JudgeAdmission(Load(1.3, 8, 2), options).ok());  // 1.3 + 3 x 0.217 > 1.8
  EXPECT_TRUE(JudgeAdmission(Load(1.0, 8, 2), options).ok());   // 1.0 + 3 x 0.1667 = 1.5
  // All just admitted: the cost seen earlier stands in, or what the average shows so far.
  EXPECT_FALSE(JudgeAdmission(Load(0.5, 4, 4, 0.4), options).ok());  // 0.5 + 5 x 0.4 > 1.8
  EXPECT_TRUE(JudgeAdmission(Load(0.5, 4, 4, 0.0), options).ok());   // 0.5 + 5 x 0.125 = 1.125
  EXPECT_FALSE(JudgeAdmission(Load(0.9, 4, 4, 0.0), options).ok());  // 0.9 + 5 x 0.225 > 1.8
  EXPECT_TRUE(JudgeAdmission(Load(0.0, 4, 4, 0.0), options).ok());   // nothing measured yet
  options.max_cpu_load = 0.0;                                        // off
  EXPECT_TRUE(JudgeAdmission(Load(100.0, 8), options).ok());
  options.max_cpu_load = 1.5;
  EXPECT_THAT(std::string(options.Check().message()), HasSubstr("--max-cpu-load"));
}

// A burst of opens within one window: the average has not caught up with the first ones, so
// each is charged a settled stream's cost; the burst stops where the projection passes the limit,
// and once the admissions are older than two windows they count as settled.
TEST(CapacityGuard, ABurstOfOpensIsChargedBeforeTheAverageCatchesUp) {
  double cpu = 0.0, now = 0.0;
  CapacityGuardOptions options;
  options.max_cpu_load = 0.9;
  options.meter.window_s = 1.0;
  options.meter.period_s = 0.0;  // sampled by hand below
  auto meter = std::make_unique<CpuLoadMeter>(
      options.meter, [&] { return cpu; }, [&] { return now; });
  CpuLoadMeter* sampled = meter.get();
  CapacityGuard guard(options, std::move(meter), [&] { return now; });
  const double limit = 0.9 * guard.usable_cores();
  const double per_stream = limit / 8.0;  // four streams settle at half the limit
  for (int i = 0; i < 200; ++i) {
    now += 0.05;
    cpu += 4 * per_stream * 0.05;
    sampled->Sample();
  }
  int running = 4, admitted = 0;
  while (guard.Admit(running).ok() && admitted < 100) {  // no time passes: the average stays
    ++running;
    ++admitted;
  }
  EXPECT_EQ(admitted, 4);  // 4 settled + 4 charged = 8 x c, the limit: a fifth would pass it
  now += 2.5;              // two windows later the three are settled (their cost not yet in the average here)
  EXPECT_TRUE(guard.Admit(running).ok());
}

using testing::SmallCameraOpen;

TEST(CapacityGuard, ARealServerRefusesAStreamPastItsLoadAndAdmitsItLater) {
  ServiceOptions options;
  options.capacity.max_cpu_load = 0.01;  // a sliver: one busy stream fills it
  options.capacity.meter.window_s = 0.5;
  options.capacity.meter.period_s = 0.05;
  testing::LoopbackService loopback(options);
  ASSERT_TRUE(loopback.ok());
  MarrtService& service = loopback.service();
  auto stub = loopback.NewStub();

  grpc::ClientContext first_context;
  auto first = stub->Track(&first_context);
  ASSERT_TRUE(first->Write(SmallCameraOpen()));
  v1::TrackResponse response;
  ASSERT_TRUE(first->Read(&response));
  ASSERT_TRUE(response.has_started());
  // This process keeps a core busy meanwhile (the meter reads the process's CPU time).
  std::atomic<bool> busy{true};
  std::thread burner([&] {
    volatile double x = 0.0;
    while (busy.load()) x = x + 1.0;
  });
  struct Join {  // an ASSERT below must not leave a joinable thread behind
    std::atomic<bool>* busy;
    std::thread* thread;
    ~Join() {
      *busy = false;
      if (thread->joinable()) thread->join();
    }
  } join{&busy, &burner};
  // The first stream counts as settled two windows after its admission.
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  const auto loaded_by = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (service.cpu_cores_used() < 0.5 && std::chrono::steady_clock::now() < loaded_by) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  grpc::ClientContext second_context;
  auto second = stub->Track(&second_context);
  ASSERT_TRUE(second->Write(SmallCameraOpen()));
  while (second->Read(&response)) {
  }
  const grpc::Status refused = second->Finish();
  busy = false;
  burner.join();
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << refused.error_message();
  EXPECT_THAT(refused.error_message(), HasSubstr("--max-cpu-load"));
  const auto& trailers = second_context.GetServerTrailingMetadata();
  const auto pushback = trailers.find("grpc-retry-pushback-ms");
  ASSERT_NE(pushback, trailers.end());
  EXPECT_EQ(std::string(pushback->second.data(), pushback->second.size()), "1000");

  first->WritesDone();
  while (first->Read(&response)) {
  }
  EXPECT_TRUE(first->Finish().ok());
  // Once the first stream has gone (and its load with it), a stream is admitted again; the
  // server frees the slot as the stream ends, so allow it a bounded moment.
  bool admitted = false;
  for (int attempt = 0; attempt < 50 && !admitted; ++attempt) {
    grpc::ClientContext third_context;
    auto third = stub->Track(&third_context);
    ASSERT_TRUE(third->Write(SmallCameraOpen()));
    admitted = third->Read(&response) && response.has_started();
    third->WritesDone();
    while (third->Read(&response)) {
    }
    const grpc::Status status = third->Finish();
    if (!admitted) {
      EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << status.error_message();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  EXPECT_TRUE(admitted);
}

}  // namespace
}  // namespace marrt
