#pragma once

// Shared by the fuzz targets (docs/fuzzing.md): the input written to a file, for parsers that
// read files.

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

namespace tevir::fuzz {

/// Writes `data` to a file of this process (overwritten on each call) and returns its path.
inline std::string WriteInput(const uint8_t* data, size_t size, const char* suffix) {
  const std::string path =
      "/tmp/tevir-fuzz-" + std::to_string(::getpid()) + std::string(suffix);
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    if (size > 0) std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  return path;
}

}  // namespace tevir::fuzz
