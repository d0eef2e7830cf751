#pragma once

// Test support: runs a shell command as a user would and returns its exit status and stdout.

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace tevir::testing {

struct CommandResult {
  int exit_code = -1;  ///< -1 if it could not run or did not exit
  std::string out;     ///< its standard output (add 2>&1 to the command for stderr)
};

inline CommandResult RunCommand(const std::string& command) {
  CommandResult r;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.out.append(buffer.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace tevir::testing
