#pragma once

// What this process costs, for status reports and benchmarks (Linux).

#include <sys/resource.h>

#include <fstream>
#include <string>

namespace tevir {

/// CPU time this process has used so far, user + system, in seconds.
inline double ProcessCpuSeconds() {
  rusage u{};
  if (getrusage(RUSAGE_SELF, &u) != 0) return 0.0;
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

/// This process's resident memory (VmRSS) in MiB; 0 where /proc is not readable.
inline double ProcessResidentMb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

}  // namespace tevir
