// The loop closer: place recognition, loop detection and loop closing (place_index.h,
// loop_detector.h, loop_closure.h) on their own thread, so that tracking never waits for them.
// At each keyframe the pipeline submits a snapshot of what the keyframes describe (Map::Described:
// keyframes share their descriptors, so the copy is of ids and positions); the closer's thread
// indexes the keyframes it has not seen (learning the vocabulary from the first
// `train_keyframes` keyframes' descriptors, the session's own), looks for a loop that the
// newest one closes and, when one is found, closes it on the snapshot. The pipeline takes the
// result a fixed number of frames later (Collect, waiting if it is not done: runs repeat
// exactly) or as soon as it is done (Poll), and applies it to its live map.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <thread>
#include <unordered_set>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "server/core/map/local_bundle_adjuster.h"
#include "server/core/map/loop_closure.h"
#include "server/core/map/loop_detector.h"
#include "server/core/map/map.h"
#include "server/core/map/place_index.h"

namespace marrt {

struct LoopCloserOptions {
  bool enabled = true;
  int train_keyframes = 8;  // the vocabulary is learnt once the map has this many keyframes
  PlaceVocabularyOptions vocabulary;
  LoopDetectorOptions detector;
  LoopClosureOptions closure;
  // After a loop is closed, this many keyframes pass before the next is looked for (the same
  // place is recognised again on the next keyframes, already closed).
  int keyframes_between_loops = 5;
  // After a closure the pipeline adjusts the whole map (GlobalBundleWindow) on another thread,
  // applying the result global_ba_after_frames frames later (waiting for it, as above): the
  // closed loop's merged points tie its two ends together. Off: the pose graph's map stays.
  LocalBundleAdjusterOptions global_bundle_adjustment = [] {
    LocalBundleAdjusterOptions o;
    o.thread_niceness = 10;
    return o;
  }();
  int global_ba_after_frames = 30;
  // The pipeline applies a job's result exactly this many frames after it submitted the job,
  // waiting for it if the closer is slower than that, so that every run of the same frames
  // gives the same result (as local BA applies at the next keyframe). At a camera's pace the
  // closer has that long to run: 10 frames at 30 fps are 330 ms, more than a closure takes on
  // the maps of the rendered loop (docs/tracking.md). 0: at the first frame after it is done,
  // never waiting (not repeatable).
  int apply_after_frames = 10;
  int thread_niceness = 10;  // as LocalBundleAdjusterOptions::thread_niceness
  absl::Status Check() const;
};

struct LoopCloserJob {
  Map map;  // what the keyframes describe (Map::Described)
  double focal_px = 500.0;
};

struct LoopCloserResult {
  std::optional<LoopClosure> closure;  // a loop closed on the job's snapshot
  std::string note;                    // why none, when a search ran
  int indexed_keyframes = 0;
  int64_t micros = 0;
};

class LoopCloser {
 public:
  explicit LoopCloser(const LoopCloserOptions& options);
  ~LoopCloser();
  LoopCloser(const LoopCloser&) = delete;
  LoopCloser& operator=(const LoopCloser&) = delete;

  // Starts on `job` unless a job is running (false: dropped, try at the next keyframe).
  bool Submit(LoopCloserJob job);
  // The finished job's result, if one finished since the last Poll/Collect (never waits).
  std::optional<LoopCloserResult> Poll();
  // The running or finished job's result, waiting for it.
  std::optional<LoopCloserResult> Collect();
  // Drops the running job's result (the map moved under its snapshot); the index stays.
  void Cancel() { Collect(); }
  // Drops any job and forgets the index (a new map or a new unit: the old keyframes are gone).
  void Reset();

 private:
  void Run();
  LoopCloserResult Process(LoopCloserJob job);

  const LoopCloserOptions options_;
  absl::Mutex mu_;
  std::optional<LoopCloserJob> job_ ABSL_GUARDED_BY(mu_);
  std::optional<LoopCloserResult> result_ ABSL_GUARDED_BY(mu_);
  bool running_ ABSL_GUARDED_BY(mu_) = false;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  bool reset_ ABSL_GUARDED_BY(mu_) = false;
  // Used by the closer's thread only.
  std::optional<PlaceIndex> index_;
  std::unordered_set<uint64_t> indexed_;
  int keyframes_since_loop_ = 1 << 20;
  std::thread thread_;
};

}  // namespace marrt
