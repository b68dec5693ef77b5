// The threads that track (issue 17: sessions share the machine deliberately): a fixed pool, sized
// to the cores, runs every session's steps — a frame, or a control — instead of one thread per
// session. A session with work is queued once; a thread takes the oldest queued session, runs one
// step and, if the session has more, queues it again at the back, so N sessions on T threads take
// turns frame by frame (per-session fairness) and a session never runs on two threads at once.
// Background work stays where it was: each session's local bundle adjustment and depth estimation
// run on their own threads, nicer than these (util/thread_priority.h).
#pragma once

#include <deque>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace marrt {

// What the pool runs. RunStep does a bounded piece of work and returns; the task schedules itself
// again when more is waiting.
class ExecutorTask {
 public:
  virtual ~ExecutorTask() = default;
  virtual void RunStep() = 0;
};

class TrackingExecutor {
 public:
  // `threads` >= 1.
  explicit TrackingExecutor(int threads);
  // Stops the threads after the steps in progress. Every task must have finished by then (a
  // SessionWorker's Join); tasks still queued are not run.
  ~TrackingExecutor();
  TrackingExecutor(const TrackingExecutor&) = delete;
  TrackingExecutor& operator=(const TrackingExecutor&) = delete;

  // Queues `task` for one RunStep. The caller guarantees a task is queued at most once at a time
  // and outlives its step.
  void Schedule(ExecutorTask* task);

  int threads() const { return static_cast<int>(threads_.size()); }
  // Tasks waiting for a thread now (a gauge for the metrics).
  int queued() const;

 private:
  void Run();

  mutable absl::Mutex mu_;
  std::deque<ExecutorTask*> ready_ ABSL_GUARDED_BY(mu_);
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

// The pool size for `requested` threads: itself when positive, else the cores this process may
// use (cgroup quota and affinity), at least 1.
int TrackingThreads(int requested);

}  // namespace marrt
