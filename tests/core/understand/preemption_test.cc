// The preemption schedule reproduces the thesis' tables D.1–D.3 (appendix D) row by row: Nistér's
// function with B = 100 for N = 500, 1,000 and 2,000 (D.1), BRUMA with a resized fixed block
// (D.2) and with a block per step (D.3), and the printer lays them out as the thesis does.
#include "server/core/understand/preemption_schedule.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "server/core/understand/preemption_table.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

using Rows = std::vector<PreemptionStep>;

PreemptionSchedule Schedule(int n, int m, const PreemptionOptions& options) {
  absl::StatusOr<PreemptionSchedule> s = ComputePreemptionSchedule(n, m, options);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? *s : PreemptionSchedule{};
}

// Table D.1: M = 500, B = 100; the rows every N shares, step by step.
const Rows kTableD1 = {
    {1, 100, 100, 500, 50'000}, {2, 100, 200, 250, 25'000}, {3, 100, 300, 125, 12'500},
    {4, 100, 400, 62, 6'200},   {5, 100, 500, 31, 3'100},   {6, 100, 600, 15, 1'500},
    {7, 100, 700, 7, 700},      {8, 100, 800, 3, 300},      {9, 100, 900, 1, 100},
};

TEST(PreemptionSchedule, TableD1WithFiveHundredObservationsStopsAfterFiveStepsWith31Left) {
  const PreemptionSchedule s = Schedule(500, 500, NisterPreemption(100));
  EXPECT_EQ(s.steps, Rows(kTableD1.begin(), kTableD1.begin() + 5));
  EXPECT_EQ(s.untested_observations, 0);
  EXPECT_EQ(s.consumed_observations, 500);
  EXPECT_EQ(s.hypotheses_left, 31);
  EXPECT_EQ(s.total_tests, 96'800);
  EXPECT_EQ(s.end, PreemptionSchedule::End::kObservationsExhausted);
}

TEST(PreemptionSchedule, TableD1WithOneThousandObservationsLeaves100Untested) {
  const PreemptionSchedule s = Schedule(1000, 500, NisterPreemption(100));
  EXPECT_EQ(s.steps, kTableD1);
  EXPECT_EQ(s.untested_observations, 100);
  EXPECT_EQ(s.total_tests, 99'400);
  EXPECT_EQ(s.hypotheses_left, 1);
  EXPECT_EQ(s.end, PreemptionSchedule::End::kHypothesesExhausted);
}

TEST(PreemptionSchedule, TableD1WithTwoThousandObservationsLeaves1100Untested) {
  const PreemptionSchedule s = Schedule(2000, 500, NisterPreemption(100));
  EXPECT_EQ(s.steps, kTableD1);
  EXPECT_EQ(s.untested_observations, 1'100);
  EXPECT_EQ(s.total_tests, 99'400);
}

TEST(PreemptionSchedule, TableD2ResizedFixedBlockLeavesTwoUntested) {
  const PreemptionSchedule s = Schedule(2000, 500, NisterPreemption(222));
  const Rows expected = {
      {1, 222, 222, 500, 111'000}, {2, 222, 444, 250, 55'500}, {3, 222, 666, 125, 27'750},
      {4, 222, 888, 62, 13'764},   {5, 222, 1'110, 31, 6'882}, {6, 222, 1'332, 15, 3'330},
      {7, 222, 1'554, 7, 1'554},   {8, 222, 1'776, 3, 666},    {9, 222, 1'998, 1, 222},
  };
  EXPECT_EQ(s.steps, expected);
  EXPECT_EQ(s.untested_observations, 2);
  EXPECT_EQ(s.total_tests, 220'668);
}

TEST(PreemptionSchedule, TableD3BlockPerStepCoversAllObservations) {
  const PreemptionSchedule s = Schedule(2000, 500, BrumaPreemption({64, 70, 72, 80, 96, 192, 320, 1106}));
  // The thesis prints 474 and 794 as the consumed observations of steps 6 and 7; its own blocks
  // add up to 382 + 192 = 574 and 574 + 320 = 894 (and 2,000 − 894 = 1,106 is its last block), so
  // those two cells are typos: every block, hypothesis count and test of the table holds.
  const Rows expected = {
      {1, 64, 64, 500, 32'000}, {2, 70, 134, 250, 17'500}, {3, 72, 206, 125, 9'000}, {4, 80, 286, 62, 4'960},
      {5, 96, 382, 31, 2'976},  {6, 192, 574, 15, 2'880},  {7, 320, 894, 7, 2'240},  {8, 1'106, 2'000, 3, 3'318},
  };
  EXPECT_EQ(s.steps, expected);
  EXPECT_EQ(s.untested_observations, 0);
  EXPECT_EQ(s.total_tests, 74'874);
  EXPECT_EQ(s.hypotheses_left, 3);
}

TEST(PreemptionSchedule, RowTestsAreBlockTimesHypothesesAndSumToTheTotal) {
  for (const PreemptionOptions& options : {NisterPreemption(100), NisterPreemption(37),
                                           BrumaPreemption({5, 50, 500}, 0.3), BrumaCoverAllPreemption(0.7)}) {
    const PreemptionSchedule s = Schedule(1234, 321, options);
    int64_t sum = 0;
    int consumed = 0;
    for (const PreemptionStep& row : s.steps) {
      EXPECT_EQ(row.tests, static_cast<int64_t>(row.block_size) * row.hypotheses);
      consumed += row.block_size;
      EXPECT_EQ(row.consumed_observations, consumed);
      EXPECT_EQ(row.hypotheses, PreemptionHypotheses(321, options.rejection_factor, row.step));
      sum += row.tests;
    }
    EXPECT_EQ(sum, s.total_tests);
    EXPECT_EQ(s.consumed_observations + s.untested_observations, 1234);
  }
}

TEST(PreemptionSchedule, CoverAllDerivesBlocksThatConsumeEveryObservation) {
  // Nine steps have hypotheses for M = 500: eight blocks of ⌊2000 / 9⌋ = 222 and a last of 224.
  const PreemptionSchedule s = Schedule(2000, 500, BrumaCoverAllPreemption());
  ASSERT_EQ(s.steps.size(), 9u);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(s.steps[i].block_size, 222);
  EXPECT_EQ(s.steps[8].block_size, 224);
  EXPECT_EQ(s.untested_observations, 0);
  EXPECT_EQ(s.total_tests, 220'668 - 222 + 224);
  EXPECT_EQ(DescribeBlocks(s), "blocks derived to cover N: 222 x 8, 224");
  // Fewer observations than steps: one observation per step until they run out.
  const PreemptionSchedule small = Schedule(5, 500, BrumaCoverAllPreemption());
  EXPECT_EQ(small.steps.size(), 5u);
  EXPECT_EQ(small.untested_observations, 0);
}

TEST(PreemptionSchedule, BreadthFirstScoresEveryHypothesisOnEveryObservation) {
  const PreemptionSchedule s = Schedule(700, 300, BreadthFirstPreemption());
  EXPECT_EQ(s.steps, (Rows{{1, 700, 700, 300, 210'000}}));
  EXPECT_EQ(s.untested_observations, 0);
  EXPECT_EQ(s.hypotheses_left, 300);
}

TEST(PreemptionSchedule, RejectionFactorScalesTheSurvivors) {
  // p = 0.25: ⌊500·0.25^(s−1)⌋ = 500, 125, 31, 7, 1.
  const PreemptionSchedule s = Schedule(10'000, 500, BrumaPreemption({10}, 0.25));
  std::vector<int> hypotheses;
  for (const auto& row : s.steps) hypotheses.push_back(row.hypotheses);
  EXPECT_EQ(hypotheses, (std::vector<int>{500, 125, 31, 7, 1}));
  // The floor is guarded against rounding: 100·0.7² is 49, though 0.7² is 0.48999… in doubles.
  EXPECT_EQ(PreemptionHypotheses(100, 0.7, 3), 49);
  EXPECT_EQ(PreemptionHypotheses(90, 0.7, 2), 63);
}

TEST(PreemptionSchedule, TheLastListedBlockRepeats) {
  const PreemptionSchedule s = Schedule(1000, 64, BrumaPreemption({10, 20}));
  ASSERT_EQ(s.steps.size(), 7u);  // 64, 32, 16, 8, 4, 2, 1
  EXPECT_EQ(s.steps[0].block_size, 10);
  for (size_t i = 1; i < s.steps.size(); ++i) EXPECT_EQ(s.steps[i].block_size, 20);
  EXPECT_EQ(s.consumed_observations, 130);
}

TEST(PreemptionSchedule, AShortLastBlockTakesTheObservationsLeft) {
  const PreemptionSchedule s = Schedule(550, 500, NisterPreemption(100));
  ASSERT_EQ(s.steps.size(), 6u);
  EXPECT_EQ(s.steps[5], (PreemptionStep{6, 50, 550, 15, 750}));
  EXPECT_EQ(s.untested_observations, 0);
}

TEST(PreemptionSchedule, RefusesBadInputNamingTheField) {
  auto field = [](int n, int m, const PreemptionOptions& o) {
    return ErrorField(ComputePreemptionSchedule(n, m, o).status());
  };
  EXPECT_EQ(field(1000, 500, NisterPreemption(0)), "block_size");
  EXPECT_EQ(field(1000, 500, NisterPreemption(-3)), "block_size");
  EXPECT_EQ(field(1000, 0, NisterPreemption()), "num_hypotheses");
  EXPECT_EQ(field(0, 500, NisterPreemption()), "num_observations");
  EXPECT_EQ(field(1000, 500, BrumaPreemption({})), "blocks");
  EXPECT_EQ(field(1000, 500, BrumaPreemption({10, 20, 0})), "blocks[2]");
  for (double p :
       {0.0, 1.0, -0.5, 1.5, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    EXPECT_EQ(field(1000, 500, BrumaPreemption({100}, p)), "rejection_factor") << p;
  }
  EXPECT_EQ(ComputePreemptionSchedule(1000, 0, NisterPreemption()).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(PreemptionTable, PrintsTableD2InTheThesisLayout) {
  const std::string table = FormatPreemptionTable(Schedule(2000, 500, NisterPreemption(222)), "Table D.2");
  const std::string expected =
      "Table D.2: N = 2,000 observations, M = 500 hypotheses, fixed block 222, p = 0.5\n"
      "Step  Block size  Consumed observations  Remaining hypotheses  Total tests\n"
      "0            222              N = 2,000               M = 500            0\n"
      "1            222                    222                   500      111,000\n"
      "2            222                    444                   250       55,500\n"
      "3            222                    666                   125       27,750\n"
      "4            222                    888                    62       13,764\n"
      "5            222                  1,110                    31        6,882\n"
      "6            222                  1,332                    15        3,330\n"
      "7            222                  1,554                     7        1,554\n"
      "8            222                  1,776                     3          666\n"
      "9            222                  1,998                     1          222\n"
      "Untested observations                 2\n"
      "Sum of tests                                                       220,668\n";
  EXPECT_EQ(table, expected);
}

TEST(PreemptionTable, PrintsTableD1WithOneColumnPerObservationCount) {
  std::vector<PreemptionSchedule> d1;
  for (int n : {500, 1000, 2000}) d1.push_back(Schedule(n, 500, NisterPreemption(100)));
  absl::StatusOr<std::string> table = FormatPreemptionTableByObservations(d1, "Table D.1");
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_NE(table->find("Consumed, N = 500  Consumed, N = 1,000  Consumed, N = 2,000"), std::string::npos) << *table;
  EXPECT_NE(table->find("Untested observations  0                  100                1,100"), std::string::npos)
      << *table;
  EXPECT_NE(table->find("99,400"), std::string::npos);
  EXPECT_NE(table->find("96,800"), std::string::npos);
  // Schedules that do not share the blocks are refused.
  d1.push_back(Schedule(2000, 500, NisterPreemption(222)));
  EXPECT_EQ(ErrorField(FormatPreemptionTableByObservations(d1).status()), "schedules[3]");
}

TEST(PreemptionTable, ThousandsSeparators) {
  EXPECT_EQ(WithThousands(0), "0");
  EXPECT_EQ(WithThousands(999), "999");
  EXPECT_EQ(WithThousands(1000), "1,000");
  EXPECT_EQ(WithThousands(220668), "220,668");
  EXPECT_EQ(WithThousands(-1234567), "-1,234,567");
}

}  // namespace
}  // namespace marrt
