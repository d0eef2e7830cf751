#pragma once

// CRC-32 as zlib, PNG and MCAP compute it (polynomial 0xEDB88320 reflected, initial value and
// final XOR 0xFFFFFFFF): "123456789" gives 0xCBF43926.

#include <cstddef>
#include <cstdint>

namespace tevir::bag::rosbag2 {

/// A running CRC-32 over bytes fed in pieces. Cheap to copy; not thread-safe.
class Crc32 {
 public:
  /// Feeds `size` more bytes.
  void Update(const void* data, size_t size);
  /// The CRC of everything fed so far (feeding may continue).
  uint32_t value() const { return ~state_; }

 private:
  uint32_t state_ = 0xFFFFFFFFu;
};

/// The CRC-32 of one buffer.
uint32_t ComputeCrc32(const void* data, size_t size);

}  // namespace tevir::bag::rosbag2
