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
