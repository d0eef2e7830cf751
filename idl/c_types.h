#pragma once

// Helpers for idl/'s conversions between the C++ messages and the idlc-generated C types, and
// for its waits on matching. Internal to idl/ (dds.cc, ros2/ros2_topic.cc): it includes
// Cyclone's C header.

#include <dds/dds.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace tevir::dds::internal {

// Writing borrows the C++ buffers (`_release = false`): dds_write serialises synchronously.
inline char* Borrow(const std::string& s) { return const_cast<char*>(s.c_str()); }
inline std::string Own(const char* s) { return s == nullptr ? std::string() : std::string(s); }

template <typename Seq, typename T>
void BorrowSeq(Seq* seq, const std::vector<T>& v) {
  seq->_buffer = const_cast<T*>(v.data());
  seq->_length = static_cast<uint32_t>(v.size());
  seq->_maximum = static_cast<uint32_t>(v.size());
  seq->_release = false;
}

template <typename T, typename Seq>
std::vector<T> OwnSeq(const Seq& seq) {
  return std::vector<T>(seq._buffer, seq._buffer + seq._length);
}

// Owns a C sample of `desc` (zeroed; contents freed by Cyclone's sample free).
struct CSample {
  explicit CSample(const dds_topic_descriptor_t* d) : desc(d), data(dds_alloc(d->m_size)) {}
  ~CSample() { dds_sample_free(data, desc, DDS_FREE_ALL); }
  CSample(const CSample&) = delete;
  CSample& operator=(const CSample&) = delete;
  const dds_topic_descriptor_t* desc;
  void* data;
};

// Polls `matched` until it reaches `count` or the timeout passes.
template <typename F>
bool WaitUntil(F matched, int count, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (matched() < count) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

}  // namespace tevir::dds::internal
