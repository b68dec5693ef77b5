// The tracking pool (server/service/tracking_executor.h): every queued step runs, a task that
// queues itself again goes to the back (sessions take turns step by step), steps spread over the
// pool's threads, and the pool's size follows the cores when not given.
#include "server/service/tracking_executor.h"

#include <atomic>
#include <chrono>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "absl/synchronization/mutex.h"
#include "server/service/cpu_load.h"

namespace marrt {
namespace {

// A task that wants `steps` steps, records each in a shared log and queues itself again while it
// has more; Wait() returns once it has run them all.
class CountingTask : public ExecutorTask {
 public:
  CountingTask(TrackingExecutor* executor, char name, int steps, std::string* log, absl::Mutex* log_mu,
               absl::Duration step_time = absl::ZeroDuration())
      : executor_(executor), name_(name), left_(steps), log_(log), log_mu_(log_mu), step_time_(step_time) {}

  void RunStep() override {
    const int running = ++running_;
    max_running_ = std::max(max_running_.load(), running);
    {
      absl::MutexLock lock(log_mu_);
      log_->push_back(name_);
      threads_.insert(std::this_thread::get_id());
    }
    if (step_time_ > absl::ZeroDuration()) absl::SleepFor(step_time_);
    --running_;
    absl::MutexLock lock(&mu_);
    if (--left_ > 0) executor_->Schedule(this);
  }

  void Wait() {
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(
        +[](CountingTask* t) ABSL_EXCLUSIVE_LOCKS_REQUIRED(t->mu_) { return t->left_ == 0; }, this));
  }

  int max_running() const { return max_running_; }
  std::set<std::thread::id> threads_seen() {
    absl::MutexLock lock(log_mu_);
    return threads_;
  }

 private:
  TrackingExecutor* const executor_;
  const char name_;
  absl::Mutex mu_;
  int left_ ABSL_GUARDED_BY(mu_);
  std::string* const log_;
  absl::Mutex* const log_mu_;
  const absl::Duration step_time_;
  std::atomic<int> running_{0}, max_running_{0};
  std::set<std::thread::id> threads_;  // guarded by *log_mu_
};

TEST(TrackingExecutor, SessionsTakeTurnsStepByStep) {
  TrackingExecutor executor(1);
  std::string log;
  absl::Mutex log_mu;
  CountingTask a(&executor, 'a', 4, &log, &log_mu), b(&executor, 'b', 4, &log, &log_mu),
      c(&executor, 'c', 4, &log, &log_mu);
  {
    // Queued together (under the log's lock, so that none runs before all three are queued).
    absl::MutexLock lock(&log_mu);
    executor.Schedule(&a);
    executor.Schedule(&b);
    executor.Schedule(&c);
  }
  a.Wait();
  b.Wait();
  c.Wait();
  absl::MutexLock lock(&log_mu);
  EXPECT_EQ(log, "abcabcabcabc");  // round robin: no session runs its next frame before the others
}

TEST(TrackingExecutor, StepsSpreadOverThePoolButATaskNeverRunsTwiceAtOnce) {
  TrackingExecutor executor(3);
  EXPECT_EQ(executor.threads(), 3);
  std::string log;
  absl::Mutex log_mu;
  std::vector<std::unique_ptr<CountingTask>> tasks;
  for (char name = 'a'; name < 'a' + 6; ++name) {
    tasks.push_back(std::make_unique<CountingTask>(&executor, name, 10, &log, &log_mu, absl::Milliseconds(1)));
  }
  for (auto& t : tasks) executor.Schedule(t.get());
  std::set<std::thread::id> threads;
  for (auto& t : tasks) {
    t->Wait();
    EXPECT_EQ(t->max_running(), 1) << "one task's steps overlapped";
    const std::set<std::thread::id> seen = t->threads_seen();
    threads.insert(seen.begin(), seen.end());
  }
  absl::MutexLock lock(&log_mu);
  EXPECT_EQ(log.size(), 60u);
  EXPECT_EQ(threads.size(), 3u) << "the steps ran on fewer threads than the pool has";
  EXPECT_EQ(executor.queued(), 0);
}

TEST(TrackingExecutor, SizeFollowsTheUsableCoresUnlessGiven) {
  EXPECT_EQ(TrackingThreads(5), 5);
  const int automatic = TrackingThreads(0);
  EXPECT_GE(automatic, 1);
  EXPECT_LE(automatic, static_cast<int>(std::thread::hardware_concurrency()));
  EXPECT_GE(automatic, static_cast<int>(UsableCores()));
}

}  // namespace
}  // namespace marrt
