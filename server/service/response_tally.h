// A stream's totals for the line logged when it closes: frames answered, and how (posed, lost,
// dropped, rejected). Counts frame responses only (not the start, nor control answers).
#pragma once

#include <cstdint>

#include "marrt/v1/marrt.pb.h"

namespace marrt {

struct ResponseTally {
  int64_t frames = 0, posed = 0, lost = 0, dropped = 0, rejected = 0;

  void Count(const v1::TrackResponse& r) {
    if (r.has_started() || r.has_control() || r.state() == v1::TRACKING_STATE_UNSPECIFIED) return;
    ++frames;
    posed += r.has_pose();
    lost += r.state() == v1::TRACKING_STATE_LOST;
    dropped += r.state() == v1::TRACKING_STATE_DROPPED;
    rejected += r.state() == v1::TRACKING_STATE_REJECTED;
  }
};

}  // namespace marrt
