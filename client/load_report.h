// marrt-load's report: a table a person reads (one row per step: sessions, posed frames a second
// per session, where the other frames went, latency, keyframes, accuracy, the server's cores and
// memory) and the same figures as JSON, with the capacity: the largest number of sessions whose
// step met the target.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "client/encoded_clip.h"
#include "client/load_run.h"

namespace marrt::client {

struct LoadRunInfo {
  std::string source;  // what the clip was made from
  std::string address;
  int clip_frames = 0;
  int width = 0, height = 0;
  double mean_frame_kib = 0.0;
};

// The largest step size that met the target; nullopt when none did.
std::optional<int> Capacity(const std::vector<LoadStep>& steps);

std::string LoadTable(const std::vector<LoadStep>& steps, const LoadOptions& options);

// The stages' median times per step, slowest first (those above 0.05 ms in some step).
std::string StageTable(const std::vector<LoadStep>& steps);

std::string LoadJson(const std::vector<LoadStep>& steps, const LoadOptions& options, const LoadRunInfo& info);

}  // namespace marrt::client
