// marrt-bench preemption: the preemption schedule of Preemptive RANSAC (thesis appendix D) for
// N observations, M hypotheses and a block schedule, printed in the layout of tables D.1–D.3 —
// pure accounting, no estimation — with its tests against Nistér's B = 100 for the same N and M
// (the baseline the thesis compares BRUMA with). `--thesis` prints the three thesis tables.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "server/core/understand/preemption_schedule.h"
#include "server/core/understand/preemption_table.h"
#include "tests/bench/bench_command.h"

namespace marrt::bench {
namespace {

constexpr char kUsage[] =
    "usage: marrt-bench preemption --observations N --hypotheses M\n"
    "                              (--block B | --blocks B1,B2,... | --cover-all | --breadth-first)\n"
    "                              [--rejection p]\n"
    "       marrt-bench preemption --thesis\n"
    "\n"
    "Prints the preemption schedule of Preemptive RANSAC (thesis appendix D) in the layout of\n"
    "tables D.1-D.3: per step the block size, the consumed observations, the hypotheses scored\n"
    "(f = floor(M * p^(step - 1))) and the tests, then the untested observations and the sum.\n"
    "\n"
    "  --observations N   observations available (N >= 1)\n"
    "  --hypotheses M     hypotheses generated up front (M >= 1)\n"
    "  --block B          a fixed block of B observations per step (Nister: 100)\n"
    "  --blocks B1,B2,..  BRUMA: one block per step, the last repeating\n"
    "  --cover-all        BRUMA: blocks derived to cover all N observations\n"
    "  --breadth-first    one block of all N observations\n"
    "  --rejection p      survivors are floor(M * p^step), 0 < p < 1 (default 0.5, Nister's halving)\n"
    "  --thesis           print tables D.1 (N = 500, 1,000, 2,000), D.2 and D.3\n"
    "  --help             this text\n";

int Fail(const std::string& message) {
  std::fprintf(stderr, "marrt-bench preemption: %s\n\n%s", message.c_str(), kUsage);
  return 2;
}

std::string Schedule(int n, int m, const PreemptionOptions& options, const std::string& title, std::string* error) {
  absl::StatusOr<PreemptionSchedule> s = ComputePreemptionSchedule(n, m, options);
  if (!s.ok()) {
    *error = std::string(s.status().message());
    return "";
  }
  std::string text = FormatPreemptionTable(*s, title);
  // The baseline: Nistér's function with his block of 100 for the same N and M.
  const absl::StatusOr<PreemptionSchedule> nister = ComputePreemptionSchedule(n, m, NisterPreemption(100));
  absl::StrAppend(&text,
                  absl::StrFormat("Against Nister's B = 100 (%s tests, %s untested): %.3fx the tests, %s untested\n",
                                  WithThousands(nister->total_tests), WithThousands(nister->untested_observations),
                                  static_cast<double>(s->total_tests) / nister->total_tests,
                                  WithThousands(s->untested_observations)));
  return text;
}

int PrintThesis() {
  std::vector<PreemptionSchedule> d1;
  for (int n : {500, 1000, 2000}) d1.push_back(*ComputePreemptionSchedule(n, 500, NisterPreemption(100)));
  std::printf("%s\n", FormatPreemptionTableByObservations(d1, "Table D.1")->c_str());
  std::string error;
  std::printf("%s\n", Schedule(2000, 500, NisterPreemption(222), "Table D.2", &error).c_str());
  std::printf("%s",
              Schedule(2000, 500, BrumaPreemption({64, 70, 72, 80, 96, 192, 320, 1106}), "Table D.3", &error).c_str());
  std::printf(
      "Note: the thesis prints 474 and 794 as the consumed observations of steps 6 and 7 of table D.3;\n"
      "its blocks add up to 574 and 894 (and 2,000 - 894 = 1,106 is its last block).\n");
  return 0;
}

int RunPreemption(int argc, char** argv) {
  int n = 0, m = 0;
  bool have_n = false, have_m = false, thesis = false;
  double p = 0.5;
  PreemptionOptions options;
  std::vector<std::string> schedule_flags;
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i], value;
    const size_t eq = flag.find('=');
    const bool inline_value = eq != std::string::npos;
    if (inline_value) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
    }
    auto next_value = [&]() -> bool {
      if (inline_value) return true;
      if (i + 1 >= argc) return false;
      value = argv[++i];
      return true;
    };
    auto positive_int = [&](int* out) -> bool { return absl::SimpleAtoi(value, out) && *out >= 1; };
    if (flag == "--help" || flag == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (flag == "--thesis") {
      thesis = true;
    } else if (flag == "--observations") {
      if (!next_value() || !positive_int(&n))
        return Fail(absl::StrCat("--observations: expected an integer >= 1, got '", value, "'"));
      have_n = true;
    } else if (flag == "--hypotheses") {
      if (!next_value() || !positive_int(&m))
        return Fail(absl::StrCat("--hypotheses: expected an integer >= 1, got '", value, "'"));
      have_m = true;
    } else if (flag == "--block") {
      if (!next_value() || !positive_int(&options.block_size)) {
        return Fail(absl::StrCat("--block: expected an integer >= 1, got '", value, "'"));
      }
      options.schedule = PreemptionOptions::BlockSchedule::kFixed;
      schedule_flags.push_back(flag);
    } else if (flag == "--blocks") {
      if (!next_value()) return Fail("--blocks: expected a list such as 64,70,72");
      options.blocks.clear();
      for (absl::string_view part : absl::StrSplit(value, ',')) {
        int b = 0;
        if (!absl::SimpleAtoi(part, &b) || b < 1) {
          return Fail(absl::StrCat("--blocks: expected integers >= 1 separated by commas, got '", value, "'"));
        }
        options.blocks.push_back(b);
      }
      options.schedule = PreemptionOptions::BlockSchedule::kPerStep;
      schedule_flags.push_back(flag);
    } else if (flag == "--cover-all") {
      options.schedule = PreemptionOptions::BlockSchedule::kCoverAll;
      schedule_flags.push_back(flag);
    } else if (flag == "--breadth-first") {
      options.schedule = PreemptionOptions::BlockSchedule::kBreadthFirst;
      schedule_flags.push_back(flag);
    } else if (flag == "--rejection") {
      if (!next_value() || !absl::SimpleAtod(value, &p) || !(p > 0.0 && p < 1.0)) {
        return Fail(absl::StrCat("--rejection: expected a number in (0, 1), got '", value, "'"));
      }
    } else {
      return Fail(absl::StrCat("unknown flag '", argv[i], "'"));
    }
  }
  if (thesis) {
    if (have_n || have_m || !schedule_flags.empty()) return Fail("--thesis: takes no other flag");
    return PrintThesis();
  }
  if (!have_n) return Fail("--observations: required");
  if (!have_m) return Fail("--hypotheses: required");
  if (schedule_flags.empty())
    return Fail("--block: one of --block, --blocks, --cover-all, --breadth-first is required");
  if (schedule_flags.size() > 1) {
    return Fail(absl::StrCat(schedule_flags[1], ": cannot be combined with ", schedule_flags[0]));
  }
  options.rejection_factor = p;
  std::string error;
  const std::string table = Schedule(n, m, options, "Preemption schedule", &error);
  if (!error.empty()) return Fail(error);
  std::fputs(table.c_str(), stdout);
  return 0;
}

}  // namespace

MARRT_BENCH_COMMAND(preemption, "prints the preemption schedule tables (thesis D.1-D.3)", RunPreemption);

}  // namespace marrt::bench
