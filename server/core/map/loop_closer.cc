#include "server/core/map/loop_closer.h"

#include <utility>
#include <vector>

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"
#include "server/core/util/thread_priority.h"
#include "server/core/util/timing.h"

namespace marrt {

absl::Status LoopCloserOptions::Check() const {
  if (train_keyframes < 2) return InvalidField("loop_closer.train_keyframes", "must be at least 2");
  MARRT_RETURN_IF_ERROR(vocabulary.Check());
  MARRT_RETURN_IF_ERROR(detector.Check());
  MARRT_RETURN_IF_ERROR(closure.Check());
  if (apply_after_frames < 0 || apply_after_frames > 1000) {
    return InvalidField("loop_closer.apply_after_frames", "must lie in [0, 1000]");
  }
  MARRT_RETURN_IF_ERROR(global_bundle_adjustment.Check());
  if (global_ba_after_frames < 0 || global_ba_after_frames > 10000) {
    return InvalidField("loop_closer.global_ba_after_frames", "must lie in [0, 10000]");
  }
  if (keyframes_between_loops < 0) return InvalidField("loop_closer.keyframes_between_loops", "must be >= 0");
  if (thread_niceness < 0 || thread_niceness > 19)
    return InvalidField("loop_closer.thread_niceness", "must lie in [0, 19]");
  return absl::OkStatus();
}

LoopCloser::LoopCloser(const LoopCloserOptions& options) : options_(options) {
  CHECK(options_.Check().ok()) << options_.Check();
  thread_ = std::thread([this] { Run(); });
}

LoopCloser::~LoopCloser() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  thread_.join();
}

bool LoopCloser::Submit(LoopCloserJob job) {
  absl::MutexLock lock(&mu_);
  if (running_ || job_) return false;
  job_ = std::move(job);
  running_ = true;
  return true;
}

std::optional<LoopCloserResult> LoopCloser::Poll() {
  absl::MutexLock lock(&mu_);
  if (running_) return std::nullopt;
  return std::exchange(result_, std::nullopt);
}

std::optional<LoopCloserResult> LoopCloser::Collect() {
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(
      +[](LoopCloser* c) ABSL_EXCLUSIVE_LOCKS_REQUIRED(c->mu_) { return !c->running_; }, this));
  return std::exchange(result_, std::nullopt);
}

void LoopCloser::Reset() {
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(
      +[](LoopCloser* c) ABSL_EXCLUSIVE_LOCKS_REQUIRED(c->mu_) { return !c->running_; }, this));
  result_.reset();
  reset_ = true;
}

void LoopCloser::Run() {
  if (absl::Status st = LowerThisThreadPriority(options_.thread_niceness); !st.ok()) {
    LOG(WARNING) << "loop closing runs at tracking's priority: " << st.message();
  }
  for (;;) {
    LoopCloserJob job;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(
          +[](LoopCloser* c) ABSL_EXCLUSIVE_LOCKS_REQUIRED(c->mu_) { return c->stop_ || c->job_.has_value(); }, this));
      if (stop_) return;
      job = std::move(*job_);
      job_.reset();
      if (std::exchange(reset_, false)) {
        index_.reset();
        indexed_.clear();
        keyframes_since_loop_ = 1 << 20;
      }
    }
    LoopCloserResult result = Process(std::move(job));
    absl::MutexLock lock(&mu_);
    result_ = std::move(result);
    running_ = false;
  }
}

LoopCloserResult LoopCloser::Process(LoopCloserJob job) {
  const Stopwatch clock;
  LoopCloserResult result;
  const std::deque<Keyframe>& keyframes = job.map.keyframes();
  if (keyframes.empty()) return result;
  if (!index_) {
    if (static_cast<int>(keyframes.size()) < options_.train_keyframes) {
      result.note =
          absl::StrCat("learning the places: ", keyframes.size(), " of ", options_.train_keyframes, " keyframes");
      return result;
    }
    cv::Mat descriptors;
    for (const Keyframe& k : keyframes) {
      if (!k.descriptors.empty()) descriptors.push_back(k.descriptors);
    }
    if (descriptors.rows < options_.vocabulary.branching) {
      result.note = "too few descriptors to learn the places from";
      return result;
    }
    index_.emplace(PlaceVocabulary::Train(descriptors, options_.vocabulary));
  }
  std::unordered_set<uint64_t> present;
  for (const Keyframe& k : keyframes) {
    present.insert(k.id);
    if (indexed_.insert(k.id).second) index_->Add(k.id, k.descriptors);
  }
  for (auto it = indexed_.begin(); it != indexed_.end();) {
    if (present.count(*it)) {
      ++it;
    } else {
      index_->Remove(*it);
      it = indexed_.erase(it);
    }
  }
  result.indexed_keyframes = index_->size();
  if (++keyframes_since_loop_ <= options_.keyframes_between_loops) {
    result.note = "a loop was closed just now";
  } else if (std::optional<LoopCandidate> loop =
                 DetectLoop(job.map, *index_, keyframes.back().id, options_.detector, job.focal_px, &result.note)) {
    LoopClosure closure = CloseLoop(&job.map, *loop, options_.closure);
    if (closure.usable) {
      keyframes_since_loop_ = 0;
      result.closure = std::move(closure);
    } else {
      result.note = "the pose graph found no solution";
    }
  }
  result.micros = clock.ElapsedMicros();
  return result;
}

}  // namespace marrt
