// Runs a program with arguments (no shell) and captures its stdout, stderr and exit code.
#pragma once

#include <string>
#include <vector>

namespace ankle::test {

struct ProcessResult {
  int exit_code = -1;  ///< exit status, or 128 + signal number
  std::string out;
  std::string err;
};

/// Runs `program` with `args`, feeding `input` on stdin.
ProcessResult run_process(const std::string& program, const std::vector<std::string>& args,
                          const std::string& input = {});

}  // namespace ankle::test

namespace ankle::test {

/// A child process that runs in the background; terminated (SIGTERM, then SIGKILL) and
/// reaped when destroyed.
class ChildProcess {
 public:
  ChildProcess(const std::string& program, const std::vector<std::string>& args);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  [[nodiscard]] int pid() const noexcept { return pid_; }
  /// Sends SIGTERM and waits; returns the exit status as run_process reports it.
  int terminate();

 private:
  int pid_ = -1;
  int status_ = -1;
};

}  // namespace ankle::test
