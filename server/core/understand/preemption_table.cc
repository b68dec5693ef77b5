#include "server/core/understand/preemption_table.h"

#include <algorithm>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

// Right-aligned columns as wide as their headers (or their widest cell); the first column is
// left-aligned. A footer's label ("Untested observations") may run over the blank cells after
// it, so it does not widen the step column.
class TextTable {
 public:
  explicit TextTable(std::vector<std::string> header) { rows_.push_back({std::move(header), false}); }
  void Add(std::vector<std::string> row) { rows_.push_back({std::move(row), false}); }
  void AddFooter(std::vector<std::string> row) { rows_.push_back({std::move(row), true}); }

  std::string Render() const {
    std::vector<size_t> width;
    for (const auto& [row, footer] : rows_) {
      for (size_t c = 0; c < row.size(); ++c) {
        if (c >= width.size()) width.push_back(0);
        if (!(footer && c == 0)) width[c] = std::max(width[c], row[c].size());
      }
    }
    // Widen the first column where a footer's label would not fit in the blanks after it.
    for (const auto& [row, footer] : rows_) {
      if (!footer) continue;
      size_t room = width[0];
      for (size_t c = 1; c < row.size(); ++c) {
        room += 2 + width[c] - row[c].size();
        if (!row[c].empty()) break;
      }
      if (row[0].size() + 2 > room) width[0] += row[0].size() + 2 - room;
    }
    std::string out;
    for (const auto& [row, footer] : rows_) {
      std::string line;
      for (size_t c = 0; c < row.size(); ++c) {
        const std::string cell = footer && c == 0 ? "" : row[c];
        if (c == 0) {
          absl::StrAppend(&line, cell, std::string(width[c] - cell.size(), ' '));
        } else {
          absl::StrAppend(&line, "  ", std::string(width[c] - cell.size(), ' '), cell);
        }
      }
      if (footer) {
        const std::string& label = row[0];
        const size_t first_text = line.find_first_not_of(' ');
        if (first_text == std::string::npos || first_text >= label.size() + 2) {
          if (line.size() < label.size()) line.resize(label.size(), ' ');
          line.replace(0, label.size(), label);
        } else {
          const std::string text = line.substr(first_text);
          line = label;
          line += "  ";
          line += text;
        }
      }
      while (!line.empty() && line.back() == ' ') line.pop_back();
      absl::StrAppend(&out, line, "\n");
    }
    return out;
  }

 private:
  struct Row {
    std::vector<std::string> cells;
    bool footer;
  };
  std::vector<Row> rows_;
};

std::string Title(const std::string& title, const PreemptionSchedule& s, bool with_n) {
  std::string text = title.empty() ? "Preemption schedule" : title;
  absl::StrAppend(&text, ": ");
  if (with_n) absl::StrAppend(&text, "N = ", WithThousands(s.num_observations), " observations, ");
  absl::StrAppend(&text, "M = ", WithThousands(s.num_hypotheses), " hypotheses, ", DescribeBlocks(s),
                  absl::StrFormat(", p = %g", s.options.rejection_factor), "\n");
  return text;
}

}  // namespace

std::string WithThousands(int64_t value) {
  const bool negative = value < 0;
  std::string digits = absl::StrCat(negative ? -static_cast<uint64_t>(value) : static_cast<uint64_t>(value));
  std::string out;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out.push_back(',');
    out.push_back(digits[i]);
  }
  return negative ? "-" + out : out;
}

std::string FormatPreemptionTable(const PreemptionSchedule& s, const std::string& title) {
  TextTable table({"Step", "Block size", "Consumed observations", "Remaining hypotheses", "Total tests"});
  table.Add({"0", WithThousands(s.steps.front().block_size), "N = " + WithThousands(s.num_observations),
             "M = " + WithThousands(s.num_hypotheses), "0"});
  for (const PreemptionStep& step : s.steps) {
    table.Add({absl::StrCat(step.step), WithThousands(step.block_size), WithThousands(step.consumed_observations),
               WithThousands(step.hypotheses), WithThousands(step.tests)});
  }
  table.AddFooter({"Untested observations", "", WithThousands(s.untested_observations), "", ""});
  table.AddFooter({"Sum of tests", "", "", "", WithThousands(s.total_tests)});
  return Title(title, s, /*with_n=*/true) + table.Render();
}

absl::StatusOr<std::string> FormatPreemptionTableByObservations(std::span<const PreemptionSchedule> schedules,
                                                                const std::string& title) {
  if (schedules.empty()) return InvalidField("schedules", "none to print");
  // The longest schedule gives the hypotheses and tests columns; the others must agree on them.
  const PreemptionSchedule* longest = &schedules.front();
  for (const PreemptionSchedule& s : schedules) {
    if (s.steps.size() > longest->steps.size()) longest = &s;
  }
  for (size_t k = 0; k < schedules.size(); ++k) {
    const PreemptionSchedule& s = schedules[k];
    bool same =
        s.num_hypotheses == longest->num_hypotheses && s.options.rejection_factor == longest->options.rejection_factor;
    for (size_t i = 0; same && i < s.steps.size(); ++i) {
      same = s.steps[i].block_size == longest->steps[i].block_size &&
             s.steps[i].hypotheses == longest->steps[i].hypotheses;
    }
    if (!same) {
      return InvalidField(absl::StrCat("schedules[", k, "]"), "does not share M, p and the blocks of the others");
    }
  }
  std::vector<std::string> header = {"Step"};
  for (const PreemptionSchedule& s : schedules) header.push_back("Consumed, N = " + WithThousands(s.num_observations));
  header.push_back("Remaining hypotheses");
  header.push_back("Total tests");
  TextTable table(header);

  std::vector<std::string> row = {"0"};
  for (const PreemptionSchedule& s : schedules) row.push_back("N = " + WithThousands(s.num_observations));
  row.push_back("M = " + WithThousands(longest->num_hypotheses));
  row.push_back("0");
  table.Add(row);
  for (size_t i = 0; i < longest->steps.size(); ++i) {
    row = {absl::StrCat(i + 1)};
    for (const PreemptionSchedule& s : schedules) {
      row.push_back(i < s.steps.size() ? WithThousands(s.steps[i].consumed_observations) : "");
    }
    row.push_back(WithThousands(longest->steps[i].hypotheses));
    row.push_back(WithThousands(longest->steps[i].tests));
    table.Add(row);
  }
  row = {"Untested observations"};
  for (const PreemptionSchedule& s : schedules) row.push_back(WithThousands(s.untested_observations));
  row.push_back("");
  row.push_back("");
  table.AddFooter(row);
  row = {"Sum of tests"};
  for (const PreemptionSchedule& s : schedules) row.push_back(WithThousands(s.total_tests));
  row.push_back("");
  row.push_back(WithThousands(longest->total_tests));
  table.AddFooter(row);
  return Title(title, *longest, /*with_n=*/false) + table.Render();
}

}  // namespace marrt
