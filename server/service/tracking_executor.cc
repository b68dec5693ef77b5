#include "server/service/tracking_executor.h"

#include <algorithm>
#include <cmath>

#include <glog/logging.h>

#include "server/service/cpu_load.h"

namespace marrt {

TrackingExecutor::TrackingExecutor(int threads) {
  CHECK_GE(threads, 1) << "a tracking pool needs a thread";
  threads_.reserve(threads);
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { Run(); });
}

TrackingExecutor::~TrackingExecutor() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  for (std::thread& t : threads_) t.join();
}

void TrackingExecutor::Schedule(ExecutorTask* task) {
  absl::MutexLock lock(&mu_);
  ready_.push_back(task);
}

int TrackingExecutor::queued() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(ready_.size());
}

void TrackingExecutor::Run() {
  for (;;) {
    ExecutorTask* task = nullptr;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(
          +[](TrackingExecutor* e) ABSL_EXCLUSIVE_LOCKS_REQUIRED(e->mu_) { return e->stop_ || !e->ready_.empty(); },
          this));
      if (stop_) return;
      task = ready_.front();
      ready_.pop_front();
    }
    task->RunStep();
  }
}

int TrackingThreads(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::ceil(UsableCores() - 1e-9)));
}

}  // namespace marrt
