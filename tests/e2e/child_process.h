// A child process for end-to-end tests: started with fork/exec, its stdout readable line by
// line (the server prints its port there), waited for with a deadline, and always reaped.
#pragma once

#include <signal.h>
#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace marrt::testing {

class ChildProcess {
 public:
  // Starts `argv[0]` with arguments; stdout is piped, stderr goes to `stderr_path` (or inherited).
  static std::optional<ChildProcess> Start(const std::vector<std::string>& argv, const std::string& stderr_path = "");

  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&&) = delete;
  ~ChildProcess();

  // Reads stdout until a line containing `needle` arrives or `timeout_s` passes.
  std::optional<std::string> WaitForLine(const std::string& needle, double timeout_s);
  void Signal(int sig) const;
  // Exit code, or nullopt if it did not exit within `timeout_s` (then it is killed) or was
  // killed by a signal.
  std::optional<int> Wait(double timeout_s);
  pid_t pid() const { return pid_; }

 private:
  ChildProcess(pid_t pid, int stdout_fd) : pid_(pid), stdout_fd_(stdout_fd) {}
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string buffer_;
  bool reaped_ = false;
};

}  // namespace marrt::testing
