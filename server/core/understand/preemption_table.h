// Prints preemption schedules in the layout of the thesis' tables D.1–D.3 (appendix D): columns
// Step | Block size | Consumed observations | Remaining hypotheses | Total tests, a step-0 row
// with N and M, then the untested observations and the sum of tests. Numbers carry thousands
// separators as in the thesis ("1,110", "111,000").
//
// Complexity: O(steps) per table.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "absl/status/statusor.h"
#include "server/core/understand/preemption_schedule.h"

namespace marrt {

// 220668 -> "220,668"; -5000 -> "-5,000".
std::string WithThousands(int64_t value);

// One schedule, as tables D.2 and D.3 lay it out.
std::string FormatPreemptionTable(const PreemptionSchedule& schedule, const std::string& title = "");

// Several N sharing M, p and the block sizes, side by side as table D.1 lays them out (one
// "Consumed observations" column per N, no block column). Refused when the schedules do not
// share M, p and their blocks.
absl::StatusOr<std::string> FormatPreemptionTableByObservations(std::span<const PreemptionSchedule> schedules,
                                                                const std::string& title = "");

}  // namespace marrt
