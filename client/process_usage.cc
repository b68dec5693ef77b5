#include "client/process_usage.h"

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace marrt::client {
namespace {

// A "Vm…:   1234 kB" line of /proc/PID/status, in MiB.
bool ParseKbLine(const std::string& line, const std::string& key, double* mib) {
  if (line.rfind(key, 0) != 0) return false;
  std::istringstream in(line.substr(key.size()));
  double kb = 0.0;
  if (!(in >> kb)) return false;
  *mib = kb / 1024.0;
  return true;
}

}  // namespace

absl::StatusOr<ProcessUsage> SampleProcess(pid_t pid) {
  const std::string dir = absl::StrCat("/proc/", pid);
  std::ifstream stat_file(dir + "/stat");
  std::string stat;
  if (!stat_file || !std::getline(stat_file, stat)) {
    return absl::NotFoundError(absl::StrCat("no process ", pid, " (", dir, "/stat is not readable)"));
  }
  // The command name (field 2) is in parentheses and may hold spaces: count fields after it.
  const size_t close = stat.rfind(')');
  if (close == std::string::npos) return absl::InternalError(absl::StrCat(dir, "/stat: no ')' after the name"));
  const std::vector<std::string> fields = absl::StrSplit(stat.substr(close + 1), ' ', absl::SkipEmpty());
  // After the name: state is field 3, utime field 14 and stime field 15 (proc(5)).
  int64_t utime = 0, stime = 0;
  if (fields.size() < 13 || !absl::SimpleAtoi(fields[11], &utime) || !absl::SimpleAtoi(fields[12], &stime)) {
    return absl::InternalError(absl::StrCat(dir, "/stat: utime and stime are not where proc(5) puts them"));
  }
  ProcessUsage usage;
  usage.cpu_s = static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  std::ifstream status(dir + "/status");
  for (std::string line; std::getline(status, line);) {
    ParseKbLine(line, "VmRSS:", &usage.rss_mib);
    ParseKbLine(line, "VmHWM:", &usage.peak_rss_mib);
  }
  return usage;
}

}  // namespace marrt::client
